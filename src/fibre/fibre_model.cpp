#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/base/errors.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fibreflow {
namespace {

void require_slender_log(double length, double diameter) {
  if (!(diameter > 0.0) || !(length > 0.0))
    throw InputError("resistance coefficients need L > 0 and d > 0");
  if (!(2.0 * length / diameter > std::exp(0.5)))
    throw InputError("fibre is not slender: need ln(2L/d) > 1/2");
}

}  // namespace

ResistanceCoefficients cox_coefficients(double viscosity, double length, double diameter) {
  require_slender_log(length, diameter);
  const double eps = 1.0 / std::log(2.0 * length / diameter);
  return {4.0 * std::numbers::pi * viscosity * eps, 2.0 * std::numbers::pi * viscosity * eps};
}

ResistanceCoefficients local_sbt_coefficients(double viscosity, double length, double diameter) {
  require_slender_log(length, diameter);
  const double log_aspect = std::log(2.0 * length / diameter);
  return {4.0 * std::numbers::pi * viscosity / (log_aspect + 0.5),
          2.0 * std::numbers::pi * viscosity / (log_aspect - 0.5)};
}

std::string small_deflection_warning(double deflection_over_length, double time) {
  return fmt::format(
      "the fibre's deflection reached {:.3g} L at t = {:.6g} s, past the modal model's small "
      "deflection ({:g} L): its results are doubtful there; run the case with [fibre] model = "
      "\"rod\" (geometrically exact)",
      deflection_over_length, time, small_deflection_limit);
}

void require_fibre_material(double bending_stiffness, double diameter,
                            const ResistanceCoefficients& resistance) {
  if (!(bending_stiffness > 0.0) || !std::isfinite(bending_stiffness))
    throw InputError("bending stiffness must be positive");
  if (!(diameter > 0.0) || !std::isfinite(diameter)) throw InputError("diameter must be positive");
  if (!(resistance.normal > 0.0) || !(resistance.tangential > 0.0) ||
      !std::isfinite(resistance.normal) || !std::isfinite(resistance.tangential))
    throw InputError("resistance coefficients must be positive");
}

double FibreModel::chord_angle(const Eigen::VectorXd& q) const {
  const Vec2 chord = point(q, 0.5 * length()) - point(q, -0.5 * length());
  return std::atan2(chord.y(), chord.x());
}

// The rest shape is laid on the current chord: rotated by the angle between
// the two chords and moved so that the chords' midpoints coincide.
double FibreModel::deflection(const Eigen::VectorXd& q, double s) const {
  const double half = 0.5 * length();
  const Vec2 a = point(q, -half), b = point(q, half);
  const Vec2 ra = rest_point(-half), rb = rest_point(half);
  const double turn =
      std::atan2((b - a).y(), (b - a).x()) - std::atan2((rb - ra).y(), (rb - ra).x());
  const double c = std::cos(turn), sn = std::sin(turn);
  auto rotate = [&](const Vec2& v) { return Vec2(c * v.x() - sn * v.y(), sn * v.x() + c * v.y()); };
  const Vec2 rest = 0.5 * (a + b) + rotate(rest_point(s) - 0.5 * (ra + rb));
  const Vec2 tangent = rotate(rest_tangent(s));
  const Vec2 normal(tangent.y(), -tangent.x());  // nu = -perp(tau)
  return (point(q, s) - rest).dot(normal);
}

double FibreModel::deflection_over_length(const Eigen::VectorXd& q, int samples) const {
  double largest = 0.0;
  for (int k = 0; k < samples; ++k) {
    const double s = length() * (k / (samples - 1.0) - 0.5);
    largest = std::max(largest, std::abs(deflection(q, s)));
  }
  return largest / length();
}

FibreSamples::FibreSamples(const FibreModel& model, Eigen::VectorXd arc_lengths)
    : arc_lengths_(std::move(arc_lengths)), sampler_(model.make_sampler(arc_lengths_)) {}

FibreSamples::FibreSamples(const FibreModel& model, int count)
    : FibreSamples(
          model, Eigen::VectorXd::LinSpaced(count, -0.5 * model.length(), 0.5 * model.length())) {}

}  // namespace fibreflow
