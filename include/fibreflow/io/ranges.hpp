// The plausible range of every physical input (docs/case-file.md#ranges):
// outside it a value is refused, not simulated. The bounds are where the
// model (slender-body, Stokes-drag fibres in an incompressible liquid)
// stops describing any real fibre, generous enough for every pulp, polymer
// and glass fibre and every laboratory flow.
#pragma once

#include <cmath>
#include <numbers>

namespace fibreflow::ranges {

// Fibre length: a micrometre (smaller is a colloid, not a fibre) to a metre.
inline constexpr double min_length = 1e-6, max_length = 1.0;  // m
// Diameter: 10 nm (a nanofibre) to 1 cm.
inline constexpr double min_diameter = 1e-8, max_diameter = 1e-2;  // m
// Below this aspect ratio L/d the slender-body drag is off by more than its
// own leading correction: a warning, not a refusal.
inline constexpr double slender_aspect_ratio = 10.0;
// Young's modulus implied by EI = E pi d^4 / 64: softer than any hydrogel
// (1e2 Pa) to a hundred times stiffer than diamond (1e14 Pa).
inline constexpr double min_modulus = 1e2, max_modulus = 1e14;  // Pa
// Viscosity: below water vapour's, above molten glass's working range.
inline constexpr double min_viscosity = 1e-6, max_viscosity = 1e4;  // Pa s
// Flow speeds: a fraction of the speed of sound in water (1500 m/s),
// beyond which the liquid is no longer incompressible.
inline constexpr double max_speed = 1e3;  // m/s
// Shear and strain rates: a fibre of a micrometre at max_speed.
inline constexpr double max_rate = 1e9;  // 1/s
// Positions: nothing is simulated more than a kilometre from the origin.
inline constexpr double max_position = 1e3;  // m
// Angles: a hundred turns either way. Beyond, an angle in radians keeps
// too few digits below the turn for a fibre to turn by rounding.
inline constexpr double max_angle_deg = 36000.0;  // deg

/// E = 64 EI / (pi d^4) (Pa).
inline double youngs_modulus(double bending_stiffness, double diameter) {
  return 64.0 * bending_stiffness / (std::numbers::pi * std::pow(diameter, 4));
}

}  // namespace fibreflow::ranges
