#include "fibreflow/io/case_file.hpp"
#include "fibreflow/io/ranges.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/periodic_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/io/toml_reader.hpp"

namespace fibreflow {
namespace {

using detail::degree;
using detail::numeric_value;
using detail::pi;
using detail::TableReader;
using detail::type_name;

}  // namespace

std::vector<Vec2> read_rest_polyline(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(
        fmt::format("{}: the rest shape file is missing or not a regular file", path.string()));
  std::ifstream file(path);
  if (!file) throw InputError(fmt::format("{}: cannot open the rest shape file", path.string()));
  std::vector<Vec2> points;
  std::string line;
  int number = 0;
  bool header_seen = false;
  while (std::getline(file, line)) {
    ++number;
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    const bool numeric = line.find_first_of("0123456789-+.") == line.find_first_not_of(" \t");
    if (points.empty() && !header_seen && !numeric) {
      header_seen = true;  // a header line before the first point
      continue;
    }
    std::istringstream fields(line);
    double x = 0.0, y = 0.0;
    char comma = 0;
    if (!(fields >> x >> comma >> y) || comma != ',' || !std::isfinite(x) || !std::isfinite(y) ||
        !(fields >> std::ws).eof())
      throw InputError(fmt::format("{}:{}: expected 'x,y' (m), got '{}'", path.string(), number,
                                   line.substr(0, 60)));
    points.emplace_back(x, y);
    if (points.size() > 1000000)
      throw InputError(fmt::format("{}:{}: more than 1e6 points", path.string(), number));
  }
  if (points.size() < 2)
    throw InputError(fmt::format("{}: a rest shape needs at least 2 points, got {}", path.string(),
                                 points.size()));
  return points;
}

namespace {

void read_rod_shape(TableReader& in, FibreSpec& fibre, const std::filesystem::path& base) {
  RodFibreSpec& rod = fibre.model_spec.emplace<RodFibreSpec>();
  for (const char* key : {"modes", "quadrature_points", "quadrature_panels"})
    if (in.has(key)) in.fail(key, "is the modal model's; the rod model is resolved by `segments`");
  const long segments = in.integer_or("segments", 32);
  if (segments < 2 || segments > 4096 || segments % 2 != 0)
    in.fail("segments", fmt::format("must be even and lie in [2, 4096], got {}", segments));
  rod.segments = static_cast<int>(segments);
  RestShapeSpec& shape = rod.rest_shape;
  shape.length = fibre.length;
  shape.curvature = fibre.curvature;
  const auto arc_lengths = in.maybe_numbers("arc_lengths");
  const auto arc_curvatures = in.maybe_numbers("arc_curvatures");
  if (arc_lengths.has_value() != arc_curvatures.has_value())
    in.fail(arc_lengths ? "arc_lengths" : "arc_curvatures",
            "give arc_lengths and arc_curvatures together");
  const std::string file = in.string_or("rest_shape_file", "");
  if (arc_lengths) {
    if (in.has("radius_of_curvature") || in.has("arc_angle_deg") || !file.empty())
      in.fail("arc_lengths", "give one rest shape: arcs, a uniform curvature or a rest_shape_file");
    if (arc_lengths->size() > 4096)
      in.fail("arc_lengths", fmt::format("at most 4096 arcs, got {}", arc_lengths->size()));
    if (arc_lengths->size() != arc_curvatures->size() || arc_lengths->empty())
      in.fail("arc_curvatures",
              fmt::format("expected one curvature (1/m) per arc length, got {} and {}",
                          arc_curvatures->size(), arc_lengths->size()));
    double total = 0.0;
    for (std::size_t i = 0; i < arc_lengths->size(); ++i) {
      const double length = (*arc_lengths)[i], curvature = (*arc_curvatures)[i];
      if (!(length > 0.0) || !std::isfinite(length))
        in.fail("arc_lengths",
                fmt::format("arc {} has length {:g} m: must be positive", i + 1, length));
      if (!std::isfinite(curvature) || std::abs(curvature) * fibre.length > 1e6)
        in.fail("arc_curvatures", fmt::format("arc {} has curvature {:g} 1/m", i + 1, curvature));
      shape.arcs.push_back({length, curvature});
      total += length;
    }
    if (std::abs(total - fibre.length) > 1e-9 * fibre.length)
      in.fail("arc_lengths",
              fmt::format("the arcs add up to {:.9g} m, not the fibre length {:.9g} m", total,
                          fibre.length));
  }
  if (!file.empty()) {
    if (in.has("radius_of_curvature") || in.has("arc_angle_deg"))
      in.fail("rest_shape_file", "give either a rest_shape_file or a curvature, not both");
    rod.rest_shape_file = base / file;
    try {
      shape.polyline = read_rest_polyline(rod.rest_shape_file);
    } catch (const InputError& error) {
      in.fail("rest_shape_file", error.what());  // the case's line, then the file's
    }
  }
  const auto kink_positions = in.maybe_numbers("kink_positions");
  const auto kink_angles = in.maybe_numbers("kink_angles_deg");
  if (kink_positions.has_value() != kink_angles.has_value())
    in.fail(kink_positions ? "kink_positions" : "kink_angles_deg",
            "give kink_positions and kink_angles_deg together");
  if (kink_positions) {
    if (!file.empty()) in.fail("kink_positions", "a traced rest shape carries its own kinks");
    if (kink_positions->size() > static_cast<std::size_t>(rod.segments - 1))
      in.fail("kink_positions", fmt::format("at most one kink per joint ({}), got {}",
                                            rod.segments - 1, kink_positions->size()));
    if (kink_positions->size() != kink_angles->size())
      in.fail("kink_angles_deg", fmt::format("expected one angle per kink position, got {} and {}",
                                             kink_angles->size(), kink_positions->size()));
    const double h = fibre.length / rod.segments;
    for (std::size_t i = 0; i < kink_positions->size(); ++i) {
      const double s = (*kink_positions)[i], angle = (*kink_angles)[i];
      if (!(std::abs(s) < 0.5 * fibre.length - 0.5 * h))
        in.fail("kink_positions",
                fmt::format("kink {} at s = {:g} m must lie inside the fibre, more than half a "
                            "segment ({:g} m) from its ends (s is measured from the middle)",
                            i + 1, s, 0.5 * h));
      if (!(std::abs(angle) < 180.0))
        in.fail(
            "kink_angles_deg",
            fmt::format("kink {} turns by {:g} degrees: must lie in (-180, 180)", i + 1, angle));
      shape.kinks.push_back({s, angle * degree});
    }
  }
  try {
    segment_rest_angles(shape, rod.segments);
  } catch (const InputError& error) {
    if (!shape.polyline.empty()) in.fail("rest_shape_file", error.what());
    in.fail_table(error.what());
  }
}

FibreSpec read_fibre(TableReader& in, const std::filesystem::path& base) {
  FibreSpec fibre;
  const FibreModelKind model = in.choice("model", fibre_model_names, FibreModelKind::modal);
  fibre.length = in.positive("length", "fibre length L in m");
  if (!(fibre.length >= ranges::min_length && fibre.length <= ranges::max_length))
    in.fail("length", fmt::format("must lie in [{:g}, {:g}] m (a fibre, from a micrometre to a "
                                  "metre), got {:g} m",
                                  ranges::min_length, ranges::max_length, fibre.length));
  fibre.diameter = in.positive("diameter", "fibre diameter d in m");
  if (!(fibre.diameter >= ranges::min_diameter && fibre.diameter <= ranges::max_diameter))
    in.fail("diameter", fmt::format("must lie in [{:g}, {:g}] m, got {:g} m", ranges::min_diameter,
                                    ranges::max_diameter, fibre.diameter));
  if (!(fibre.diameter < fibre.length))
    in.fail("diameter", fmt::format("must be smaller than the length {:g} m (a slender fibre), got "
                                    "{:g} m",
                                    fibre.length, fibre.diameter));
  if (fibre.length < ranges::slender_aspect_ratio * fibre.diameter)
    warn(fmt::format(
        "{}: L/d = {:.3g} is below {:g}: the slender-body drag is only "
        "roughly right for so stubby a fibre",
        in.where("length"), fibre.length / fibre.diameter, ranges::slender_aspect_ratio));
  fibre.bending_stiffness = in.positive("bending_stiffness", "EI in N m^2");
  {
    const double modulus = ranges::youngs_modulus(fibre.bending_stiffness, fibre.diameter);
    if (!(modulus >= ranges::min_modulus && modulus <= ranges::max_modulus))
      in.fail("bending_stiffness",
              fmt::format("{:g} N m^2 at d = {:g} m means a Young's modulus E = 64 EI / (pi d^4) "
                          "= {:.3g} Pa, outside [{:g}, {:g}] Pa (softer than any gel or stiffer "
                          "than any solid)",
                          fibre.bending_stiffness, fibre.diameter, modulus, ranges::min_modulus,
                          ranges::max_modulus));
  }
  const bool by_radius = in.has("radius_of_curvature");
  const bool by_angle = in.has("arc_angle_deg");
  if (by_radius && by_angle)
    in.fail("arc_angle_deg", "give either radius_of_curvature or arc_angle_deg, not both");
  if (by_radius) {
    const double radius = in.positive("radius_of_curvature", "radius of curvature r in m");
    fibre.curvature = 1.0 / radius;
    if (fibre.length / radius > pi * (1.0 + 1e-12))
      in.fail("radius_of_curvature",
              fmt::format("arc angle L/r = {:g} deg exceeds 180 deg (need r >= L/pi = {:g} m)",
                          fibre.length / radius / degree, fibre.length / pi));
  } else if (by_angle) {
    const double angle = in.number("arc_angle_deg", "arc angle alpha0 in degrees");
    if (!(angle >= 0.0 && angle <= 180.0))
      in.fail("arc_angle_deg", fmt::format("must lie in [0, 180] degrees, got {:g}", angle));
    fibre.curvature = angle * degree / fibre.length;
  }
  in.echo("curvature", fibre.curvature);
  if (in.has("density") && in.has("mass_per_length"))
    in.fail("mass_per_length", "give either density or mass_per_length, not both");
  // 0 is the inertialess model (what a sweep over density may start from).
  // A mass is refused where it means a density outside [1, 1e5] kg/m^3: no
  // fibre is lighter than air or denser than any metal.
  const double area = pi * fibre.diameter * fibre.diameter / 4.0;
  if (in.has("density")) {
    fibre.density = in.number("density", "fibre density in kg/m^3");
    if (!(fibre.density == 0.0 || (fibre.density >= 1.0 && fibre.density <= 1e5)))
      in.fail("density", fmt::format("must be 0 (no mass) or lie in [1, 1e5] kg/m^3, got {:g}",
                                     fibre.density));
    fibre.mass_per_length = fibre.density * area;
    in.echo("mass_per_length", fibre.mass_per_length);
  } else if (in.has("mass_per_length")) {
    fibre.mass_per_length = in.number("mass_per_length", "mass per length in kg/m");
    const double density = fibre.mass_per_length / area;
    if (!(fibre.mass_per_length == 0.0 || (density >= 1.0 && density <= 1e5)))
      in.fail("mass_per_length",
              fmt::format("must be 0 (no mass) or mean a density in [1, 1e5] kg/m^3 at d = {:g} m, "
                          "got {:g} kg/m ({:g} kg/m^3)",
                          fibre.diameter, fibre.mass_per_length, density));
  }
  fibre.mass_given = in.has("density") || in.has("mass_per_length");
  if (model == FibreModelKind::rod) {
    read_rod_shape(in, fibre, base);
    in.finish();
    return fibre;
  }
  for (const char* key : {"segments", "kink_positions", "kink_angles_deg", "arc_lengths",
                          "arc_curvatures", "rest_shape_file"})
    if (in.has(key))
      in.fail(key,
              "the modal model holds only a circular arc: set model = \"rod\" for "
              "kinks, piecewise arcs or a traced shape");
  const long modes = in.integer_or("modes", 3);
  if (modes < 0) in.fail("modes", fmt::format("must be >= 0, got {}", modes));
  if (modes > 64) in.fail("modes", fmt::format("at most 64 modes are supported, got {}", modes));
  ModalFibreSpec& modal = fibre.model_spec.emplace<ModalFibreSpec>();
  modal.modes = static_cast<int>(modes);
  const QuadratureSpec fallback = ModalArcModel::default_quadrature(modal.modes);
  const long panels = in.integer_or("quadrature_panels", fallback.panels);
  if (panels < 1 || panels > 64)
    in.fail("quadrature_panels", fmt::format("must lie in [1, 64], got {}", panels));
  const long points = in.integer_or("quadrature_points", fallback.points);
  if (points < modal.modes + 3 || points > 4096)
    in.fail("quadrature_points",
            fmt::format("must lie in [m + 3, 4096] = [{}, 4096], got {}", modal.modes + 3, points));
  if (points % panels != 0)
    in.fail("quadrature_points",
            fmt::format("must be a multiple of quadrature_panels = {}, got {}", panels, points));
  modal.quadrature = {static_cast<int>(points), static_cast<int>(panels)};
  in.finish();
  return fibre;
}

FluidSpec read_fluid(TableReader& in, const FibreSpec& fibre) {
  FluidSpec fluid;
  fluid.viscosity = in.positive_or("viscosity", 1.0e-3);
  if (!(fluid.viscosity >= ranges::min_viscosity && fluid.viscosity <= ranges::max_viscosity))
    in.fail("viscosity",
            fmt::format("must lie in [{:g}, {:g}] Pa s (a liquid), got {:g}", ranges::min_viscosity,
                        ranges::max_viscosity, fluid.viscosity));
  fluid.resistance = in.choice("resistance", {"cox", "local-sbt", "given"}, "cox");
  if (fluid.resistance == "given") {
    fluid.coefficients.normal = in.positive("normal_resistance", "k_n in N s/m^2");
    fluid.coefficients.tangential = in.positive("tangential_resistance", "k_t in N s/m^2");
  } else {
    for (const char* key : {"normal_resistance", "tangential_resistance"})
      if (in.has(key)) in.fail(key, "only used with resistance = \"given\"");
    if (!(2.0 * fibre.length / fibre.diameter > std::exp(0.5)))
      in.fail("resistance", "slender-body coefficients need ln(2L/d) > 1/2 (L/d > 0.83)");
    fluid.coefficients =
        fluid.resistance == "cox"
            ? cox_coefficients(fluid.viscosity, fibre.length, fibre.diameter)
            : local_sbt_coefficients(fluid.viscosity, fibre.length, fibre.diameter);
  }
  for (const double k : {fluid.coefficients.normal, fluid.coefficients.tangential})
    if (!(std::isfinite(k) && k > 0.0))
      in.fail_table(fmt::format(
          "the resistance coefficients k_n = {:g}, k_t = {:g} N s/m^2 are not finite and positive",
          fluid.coefficients.normal, fluid.coefficients.tangential));
  fluid.density = in.number_or("density", 1000.0);
  if (!(fluid.density >= 0.0 && fluid.density <= 1e5))
    in.fail("density", fmt::format("must lie in [0, 1e5] kg/m^3, got {:g}", fluid.density));
  fluid.added_mass_coefficient = in.number_or("added_mass_coefficient", 1.0);
  if (!(fluid.added_mass_coefficient >= 0.0 && fluid.added_mass_coefficient <= 10.0))
    in.fail("added_mass_coefficient",
            fmt::format("must lie in [0, 10], got {:g}", fluid.added_mass_coefficient));
  in.echo("normal_resistance", fluid.coefficients.normal);
  in.echo("tangential_resistance", fluid.coefficients.tangential);
  in.finish();
  return fluid;
}

/// Refuses a flow speed beyond ranges::max_speed (the liquid would not be
/// incompressible), naming the key.
void speed_in_range(TableReader& in, const std::string& key, double speed) {
  if (!(std::abs(speed) <= ranges::max_speed))
    in.fail(key, fmt::format("a flow speed of {:g} m/s: at most {:g} m/s (beyond it the liquid is "
                             "not incompressible)",
                             speed, ranges::max_speed));
}

// A position (or offset) within ranges::max_position of the origin.
double position_in_range(TableReader& in, const std::string& key, double value) {
  if (!(std::abs(value) <= ranges::max_position))
    in.fail(key, fmt::format("{:g} m: positions must lie within {:g} m of the origin", value,
                             ranges::max_position));
  return value;
}
Vec2 position_in_range(TableReader& in, const std::string& key, Vec2 value) {
  position_in_range(in, key, value.x());
  position_in_range(in, key, value.y());
  return value;
}

void rate_in_range(TableReader& in, const std::string& key, double rate) {
  if (!(std::abs(rate) <= ranges::max_rate))
    in.fail(key, fmt::format("{:g} 1/s: at most {:g} 1/s", rate, ranges::max_rate));
}

// [flow.pulse] of a slot-channel flow (docs/pulsation.md).
SlotPulse read_pulse(TableReader& flow_in, const SlotChannelSpec& slot,
                     UnsteadySlotSettings& unsteady) {
  SlotPulse pulse;
  nlohmann::ordered_json echo;
  auto in = flow_in.table("pulse", false, echo);
  if (!in) return pulse;
  const std::string kind =
      in->choice("kind", {"steady", "sinusoid", "foil", "table"}, std::nullopt);
  if (kind == "steady") {
    in->finish();
    flow_in.echo("pulse", echo);
    return pulse;
  }
  // At Re > 0 the pulse's flow is solved in time (docs/pulsation.md#unsteady).
  for (const char* key : {"steps_per_period", "convection", "max_periods", "periodicity"})
    if (!(slot.reynolds > 0.0) && in->has(key))
      in->fail(key,
               "is a setting of the unsteady pulse, solved in time at [flow] reynolds > 0; at "
               "reynolds = 0 the pulse is the Stokes superposition of two steady fields");
  if (slot.reynolds > 0.0) {
    const long steps = in->integer_or("steps_per_period", unsteady.steps_per_period);
    if (steps < 8 || steps > 1024)
      in->fail("steps_per_period", fmt::format("must lie in [8, 1024], got {}", steps));
    unsteady.steps_per_period = static_cast<int>(steps);
    unsteady.convection = in->boolean_or("convection", unsteady.convection);
    const long periods = in->integer_or("max_periods", unsteady.max_periods);
    if (periods < 2 || periods > 1000)
      in->fail("max_periods", fmt::format("must lie in [2, 1000], got {}", periods));
    unsteady.max_periods = static_cast<int>(periods);
    unsteady.periodicity = in->number_or("periodicity", unsteady.periodicity);
    if (!(unsteady.periodicity > 0.0 && unsteady.periodicity <= 0.1))
      in->fail("periodicity", fmt::format("must lie in (0, 0.1], got {:g}", unsteady.periodicity));
  }
  if (!(slot.slot_velocity_ratio > 0.0))
    in->fail_table(
        "a pulse scales the mean flow through the slot: [flow] slot_velocity_ratio "
        "must be > 0");
  if (kind == "sinusoid" || kind == "foil") {
    pulse.period = in->positive("period", "the pulse's period in s");
    const double phase_deg = in->number_or("phase_deg", 0.0);
    angle_in_range(*in, "phase_deg", phase_deg);
    pulse.phase = phase_deg * std::numbers::pi / 180.0;
  }
  if (kind == "sinusoid") {
    pulse.kind = SlotPulse::Kind::sinusoid;
    pulse.amplitude = in->number("amplitude", "of the slot velocity, over its mean");
  } else if (kind == "foil") {
    pulse.kind = SlotPulse::Kind::foil;
    pulse.pulse_width = in->positive("pulse_width", "the pulse's duration in s");
    pulse.peak_suction = in->number("peak_suction", "the highest slot velocity over its mean");
    pulse.backflush_fraction = in->number_or("backflush_fraction", 0.0);
  } else {
    pulse.kind = SlotPulse::Kind::table;
    auto row_values = [&](const char* key, const char* what) {
      return in->numbers(key, in->require(key, what));
    };
    pulse.times = row_values("times", "the rows' times in s, one period");
    pulse.ratios = row_values("slot_velocity_ratios", "U_s / U_c at each time");
    pulse.channel_velocities = row_values("mean_velocities", "U_c in m/s at each time");
  }
  try {
    validate(pulse);
  } catch (const InputError& error) {
    in->fail_table(error.what());
  }
  in->finish();
  flow_in.echo("pulse", echo);
  return pulse;
}

FlowSpec read_flow(TableReader& in, const FibreSpec& fibre, const FluidSpec& fluid,
                   const std::filesystem::path& base, const std::string& stem) {
  FlowSpec spec;
  const FlowKind type =
      *value_named(flow_kind_names, in.choice("type", names_of(flow_kind_names), std::nullopt));
  auto interpolation = [&in]() {
    return in.choice("interpolation", {"bicubic", "bilinear"}, "bicubic") == "bicubic"
               ? GridInterpolation::bicubic
               : GridInterpolation::bilinear;
  };
  if (type == FlowKind::uniform) {
    UniformFlowSpec flow;
    flow.velocity = in.vector2("velocity", "[Ux, Uy] in m/s");
    speed_in_range(in, "velocity", flow.velocity.norm());
    spec.kind = flow;
  } else if (type == FlowKind::simple_shear) {
    SimpleShearFlowSpec flow;
    flow.shear_rate = in.number("shear_rate", "G in 1/s");
    rate_in_range(in, "shear_rate", flow.shear_rate);
    flow.reference_height =
        position_in_range(in, "reference_height", in.number_or("reference_height", 0.0));
    spec.kind = flow;
  } else if (type == FlowKind::planar_extension) {
    PlanarExtensionFlowSpec flow;
    flow.strain_rate = in.number("strain_rate", "E in 1/s");
    rate_in_range(in, "strain_rate", flow.strain_rate);
    flow.stagnation_point =
        position_in_range(in, "stagnation_point", in.vector2_or("stagnation_point", Vec2::Zero()));
    spec.kind = flow;
  } else if (type == FlowKind::poiseuille) {
    PoiseuilleFlowSpec flow;
    flow.centreline_velocity = in.number("centreline_velocity", "Umax in m/s");
    speed_in_range(in, "centreline_velocity", flow.centreline_velocity);
    flow.half_height = in.positive("half_height", "h in m");
    flow.centre_height = position_in_range(in, "centre_height", in.number_or("centre_height", 0.0));
    spec.kind = flow;
  } else if (type == FlowKind::slot_channel) {
    SlotChannelFlowSpec flow;
    SlotChannelSpec& slot = flow.slot;
    slot.channel_height = in.positive_or("channel_height", slot.channel_height);
    slot.slot_width = in.positive_or("slot_width", slot.slot_width);
    slot.slot_depth = in.positive_or("slot_depth", slot.slot_depth);
    slot.upstream_length = in.positive_or("upstream_length", slot.upstream_length);
    slot.downstream_length = in.positive_or("downstream_length", slot.downstream_length);
    slot.mean_velocity = in.positive_or("mean_velocity", slot.mean_velocity);
    speed_in_range(in, "mean_velocity", slot.mean_velocity);
    slot.slot_velocity_ratio = in.number_or("slot_velocity_ratio", slot.slot_velocity_ratio);
    slot.reynolds = in.number_or("reynolds", slot.reynolds);
    if (slot.reynolds > 2000.0 && slot.reynolds <= 1e4)
      warn(
          fmt::format("{}: reynolds {:g} is beyond the laminar range of a plane channel "
                      "(about 2000): the steady flow computed may not be the one a screen has",
                      in.where("reynolds"), slot.reynolds));
    slot.inflow = in.choice("inflow", {"developed", "plug"}, slot.inflow);
    slot.fine_spacing = in.positive_or("fine_spacing", slot.fine_spacing);
    slot.coarse_spacing = in.positive_or("coarse_spacing", slot.coarse_spacing);
    slot.grading = in.number_or("grading", slot.grading);
    if (!(slot.grading >= 1.0 && slot.grading <= 2.0))
      in.fail("grading",
              fmt::format("must lie in [1, 2] (spacing growth from cell to cell), got {:g}",
                          slot.grading));
    const long steps = in.integer_or("reynolds_steps", 0);
    if (steps < 0 || steps > 1000)
      in.fail("reynolds_steps", fmt::format("must lie in [0, 1000] (0: automatic), got {}", steps));
    slot.reynolds_steps = static_cast<int>(steps);
    flow.interpolation = interpolation();
    // The accept chamber below the slot: deep enough for the fibre to lie
    // wholly in the slot, entry_depth below its entrance (docs/passage.md).
    slot.chamber_depth_given = in.has("chamber_depth");
    slot.chamber_depth = in.positive_or("chamber_depth", fibre.length + slot.slot_width);
    if (!(slot.chamber_depth <= 1.0))
      in.fail("chamber_depth", fmt::format("must lie in (0, 1] m, got {:g}", slot.chamber_depth));
    try {
      validate(slot);
    } catch (const InputError& error) {
      in.fail_table(error.what());
    }
    const std::string cache = in.string_or("cache_file", stem + ".flow.vtk");
    flow.cache_file = cache.empty() ? std::filesystem::path{} : base / cache;
    std::error_code ec;
    if (!cache.empty() && std::filesystem::is_directory(flow.cache_file, ec))
      in.fail("cache_file",
              fmt::format("{} is a folder; give the path of a file", flow.cache_file.string()));
    if (!cache.empty() && std::filesystem::exists(flow.cache_file, ec)) {
      if (!std::filesystem::is_regular_file(flow.cache_file, ec))
        in.fail("cache_file", fmt::format("{} is not a regular file", flow.cache_file.string()));
      if (!is_replaceable_flow_cache(flow.cache_file))
        in.fail("cache_file",
                fmt::format("{} is not a fibreflow flow cache (its title line does not start "
                            "with \"fibreflow slot-channel \"); refusing to replace it: name "
                            "another file",
                            flow.cache_file.string()));
    }
    flow.pulse = read_pulse(in, slot, flow.unsteady);
    if (flow.pulse.kind != SlotPulse::Kind::steady && !cache.empty()) {
      const std::filesystem::path closed = closed_slot_cache(flow.cache_file);
      std::error_code closed_ec;
      if (std::filesystem::exists(closed, closed_ec) && !is_replaceable_flow_cache(closed))
        in.fail("cache_file",
                fmt::format("{} (the closed-slot field of the pulse) is not a fibreflow flow "
                            "cache; refusing to replace it: name another cache_file",
                            closed.string()));
    }
    spec.kind = flow;
  } else if (type == FlowKind::gridded) {
    GriddedFlowSpec flow;
    auto regular_file = [&](const std::string& key, const std::filesystem::path& path) {
      std::error_code ec;
      if (path.empty() || path.filename().empty())
        in.fail(key, "is empty: give the flow field file's path");
      if (!std::filesystem::exists(path, ec))
        in.fail(key, fmt::format("{}: no such file", path.string()));
      if (!std::filesystem::is_regular_file(path, ec))
        in.fail(key, fmt::format("{} is not a regular file", path.string()));
    };
    if (in.has("file") == in.has("files"))
      in.fail_table(
          "give exactly one of 'file' (a steady field) or 'files' (a time series over one "
          "period, with 'period')");
    if (in.has("file")) {
      const toml::node& node = in.require("file", "path of the flow field file");
      if (!node.is_string()) in.fail("file", "expected a string (a path)");
      flow.field_file = base / node.as_string()->get();
      regular_file("file", flow.field_file);
      in.echo("file", flow.field_file.string());
      for (const char* key : {"period", "period_start"})
        if (in.has(key))
          in.fail(key, "belongs to a time series ('files'); a steady 'file' has no period");
    } else {
      const toml::node& node = in.require("files", "the time series' field files");
      const toml::array* array = node.as_array();
      if (!array)
        in.fail("files", fmt::format("expected an array of paths, got a {}", type_name(node)));
      if (array->size() < 4 || array->size() > 4096)
        in.fail("files", fmt::format("a time series needs 4 to 4096 fields over its period, got {}",
                                     array->size()));
      nlohmann::ordered_json echoed = nlohmann::ordered_json::array();
      for (std::size_t k = 0; k < array->size(); ++k) {
        const toml::node& element = (*array)[k];
        if (!element.is_string())
          in.fail("files", fmt::format("element {} is a {}, not a string (a path)", k + 1,
                                       type_name(element)));
        flow.series_files.push_back(base / element.as_string()->get());
        regular_file("files", flow.series_files.back());
        echoed.push_back(flow.series_files.back().string());
      }
      in.echo("files", echoed);
      flow.period = in.positive("period", "the series' period in s");
      // As a pulse's: below a microsecond the series would change faster
      // than any step resolves, beyond 100 s it is no rotor's pulsation.
      if (!(flow.period >= 1e-6 && flow.period <= 100.0))
        in.fail("period", fmt::format("must lie in [1e-6, 100] s, got {:g}", flow.period));
      flow.period_start = in.number_or("period_start", 0.0);
      // Within a thousand periods of 0: farther, the phase of a time keeps
      // too few digits and the series would stand still.
      if (!(std::abs(flow.period_start) <= 1e3 * flow.period))
        in.fail("period_start", fmt::format("{:g} s: must lie within 1000 periods ({:g} s) of 0",
                                            flow.period_start, 1e3 * flow.period));
    }
    const std::filesystem::path& first =
        flow.series_files.empty() ? flow.field_file : flow.series_files.front();
    const std::string extension = first.extension().string();
    flow.format = in.choice("format", {"vtk", "csv"}, extension == ".csv" ? "csv" : "vtk");
    // One format for a series: taken from the first file's name unless
    // given, so the names must agree.
    if (!in.has("format"))
      for (const std::filesystem::path& file : flow.series_files)
        if ((file.extension() == ".csv") != (extension == ".csv"))
          in.fail("files", fmt::format("{} and {} are of different formats (by their names); "
                                       "give one format, or set [flow] format",
                                       first.filename().string(), file.filename().string()));
    flow.vector_name = in.string_or("vector", "");
    if (flow.format == "csv" && in.has("vector"))
      in.fail("vector", "is for a VTK file's VECTORS; a CSV file's velocity is its columns u, v");
    flow.mask_given = in.has("mask");
    flow.mask_name = in.string_or("mask", "solid");
    // Units from a nanometre (or nm/s) to a kilometre: any other factor is
    // a slip, and would overflow or underflow the field.
    flow.length_unit = in.positive_or("length_unit", 1.0);
    if (!(flow.length_unit >= 1e-9 && flow.length_unit <= 1e3))
      in.fail("length_unit",
              fmt::format("must lie in [1e-9, 1e3] (m per file unit), got {:g}", flow.length_unit));
    flow.velocity_unit = in.positive_or("velocity_unit", 1.0);
    if (!(flow.velocity_unit >= 1e-9 && flow.velocity_unit <= 1e3))
      in.fail("velocity_unit", fmt::format("must lie in [1e-9, 1e3] (m/s per file unit), got {:g}",
                                           flow.velocity_unit));
    flow.interpolation = interpolation();
    spec.kind = flow;
  } else {  // validation
    ValidationFlowSpec flow;
    flow.centre_height = position_in_range(in, "centre_height", in.number_or("centre_height", 0.0));
    flow.reference_length = in.positive_or("reference_length", fibre.length);
    const bool by_velocity = in.has("peak_velocity");
    const bool by_load = in.has("peak_normal_load");
    if (by_velocity == by_load)
      in.fail_table(
          "give exactly one of peak_velocity (U* in m/s) or peak_normal_load "
          "(F_max = k_n U* in N/m)");
    if (by_velocity) {
      flow.peak_velocity = in.number("peak_velocity", "U* in m/s");
      speed_in_range(in, "peak_velocity", flow.peak_velocity);
    } else {
      flow.peak_velocity =
          in.number("peak_normal_load", "F_max in N/m") / fluid.coefficients.normal;
      speed_in_range(in, "peak_normal_load", flow.peak_velocity);
      in.echo("peak_velocity", flow.peak_velocity);
    }
    spec.kind = flow;
  }
  spec.rotation = angle_in_range(in, "rotation_deg", in.number_or("rotation_deg", 0.0));
  spec.translation =
      position_in_range(in, "translation", in.vector2_or("translation", Vec2::Zero()));
  // The transform moves the field alone. A slot channel's walls and
  // screen, and a gridded field's grid, solid mask and [walls], stay where
  // they are, so the fibre would be judged against walls the moved flow
  // does not have: refused, rather than answered wrongly.
  if ((spec.rotation != 0.0 || spec.translation != Vec2::Zero()) &&
      (spec.as<SlotChannelFlowSpec>() || spec.as<GriddedFlowSpec>()))
    in.fail(spec.rotation != 0.0 ? "rotation_deg" : "translation",
            fmt::format("a {} flow cannot be moved: its walls{} would not move with it; "
                        "place the fibre in the flow's own frame instead",
                        spec.as<SlotChannelFlowSpec>() ? "slot-channel" : "gridded",
                        spec.as<SlotChannelFlowSpec>() ? " and screen" : ", grid and solid mask"));
  in.finish();
  return spec;
}

InitialSpec read_initial(TableReader* in, const FibreSpec& fibre) {
  InitialSpec initial;
  initial.modal_amplitudes.assign(fibre.modes(), 0.0);
  if (!in) return initial;
  const bool centre_form = in->has("centre_of_curvature") || in->has("theta_deg");
  const bool midpoint_form = in->has("midpoint") || in->has("orientation_deg");
  if (centre_form && midpoint_form)
    in->fail_table(
        "give either midpoint/orientation_deg or centre_of_curvature/theta_deg, "
        "not both");
  if (centre_form) {
    const bool other_shape = fibre.shaped_rod();
    if (other_shape)
      in->fail_table(
          "centre_of_curvature/theta_deg place a circular arc: use midpoint and "
          "orientation_deg for this rest shape");
    if (fibre.curvature == 0.0)
      in->fail(in->has("centre_of_curvature") ? "centre_of_curvature" : "theta_deg",
               "a straight fibre has no centre of curvature: use midpoint and orientation_deg");
    const Vec2 centre = in->vector2("centre_of_curvature", "[X0, Y0] in m");
    const double theta =
        angle_in_range(*in, "theta_deg", in->number("theta_deg", "theta in degrees"));
    initial.placement = placement_from_centre_of_curvature(
        CircularArc(fibre.length, fibre.curvature), centre, theta);
  } else {
    // Read before the comma initializer: a throw inside one would leave it
    // unfinished (found by fuzz/fuzz_case_file).
    const Vec2 midpoint = in->vector2_or("midpoint", Vec2::Zero());
    const double orientation =
        angle_in_range(*in, "orientation_deg", in->number_or("orientation_deg", 0.0));
    initial.placement = Eigen::Vector3d(midpoint.x(), midpoint.y(), orientation);
  }
  for (int k = 0; k < 2; ++k)
    if (!(std::abs(initial.placement(k)) <= ranges::max_position))
      in->fail(centre_form ? "centre_of_curvature" : "midpoint",
               fmt::format("a fibre {:g} m from the origin: positions must lie within {:g} m",
                           std::abs(initial.placement(k)), ranges::max_position));
  if (fibre.rod() && in->has("modal_amplitudes"))
    in->fail("modal_amplitudes", "are the modal model's; a rod starts in its rest shape");
  if (centre_form && fibre.shaped_rod())
    in->fail_table(
        "centre_of_curvature/theta_deg place a circular arc: use midpoint and "
        "orientation_deg for this rest shape");
  if (auto amplitudes = in->maybe_numbers("modal_amplitudes")) {
    if (static_cast<int>(amplitudes->size()) != fibre.modes())
      in->fail("modal_amplitudes", fmt::format("expected {} amplitudes (one per mode), got {}",
                                               fibre.modes(), amplitudes->size()));
    initial.modal_amplitudes = *amplitudes;
    // A deflection as large as the fibre is beyond any model of it.
    for (double a : initial.modal_amplitudes)
      if (!(std::abs(a) <= 0.5 * fibre.length))
        in->fail("modal_amplitudes",
                 fmt::format("an amplitude of {:g} m on a fibre {:g} m long: at most half its "
                             "length",
                             a, fibre.length));
  }
  // A massless fibre's start has no velocity to give; a fibre whose mass is
  // set to 0 (a sweep over density) ignores it.
  if (const toml::node* velocity = in->find("velocity")) {
    if (!fibre.mass_given)
      in->fail("velocity", "is for a fibre with mass: set [fibre] density or mass_per_length");
    if (velocity->is_string()) {
      initial.velocity = in->choice("velocity", {"inertialess", "rest"}, "inertialess") == "rest"
                             ? StartVelocity::rest
                             : StartVelocity::inertialess;
    } else if (velocity->is_array()) {
      initial.velocity = StartVelocity::given;
      initial.centroid_velocity = in->vector2("velocity", "[u, v] of the centroid in m/s");
      if (!(initial.centroid_velocity.norm() <= 1e3))
        in->fail("velocity", fmt::format("|[u, v]| = {:g} m/s: at most 1000 m/s",
                                         initial.centroid_velocity.norm()));
    } else {
      in->fail("velocity", "expected \"inertialess\", \"rest\" or the centroid's [u, v] in m/s");
    }
  }
  if (in->has("angular_velocity")) {
    if (initial.velocity != StartVelocity::given)
      in->fail("angular_velocity", "goes with a given velocity = [u, v]");
    initial.angular_velocity = in->number("angular_velocity", "rad/s");
    if (!(std::abs(initial.angular_velocity) <= 1e7))
      in->fail("angular_velocity",
               fmt::format("{:g} rad/s: at most 1e7 rad/s in size", initial.angular_velocity));
  }
  in->echo("placement", {initial.placement(0), initial.placement(1), initial.placement(2)});
  in->finish();
  return initial;
}

void read_integrator(TableReader& in, CaseDescription& c) {
  // A fibre with mass defaults to cvode-bdf: the Rosenbrock methods take
  // a differenced Jacobian there (docs/inertia.md#numerics).
  const char* default_method = c.fibre.mass_per_length > 0.0 ? "cvode-bdf" : "rodas4";
  c.integrator.method = integration_method_from_string(
      in.choice("method", {"rodas4", "ros4", "cvode-bdf", "rosenbrock4", "cash-karp54", "dopri5"},
                default_method));
  c.start_time = in.number_or("start_time", 0.0);
  c.end_time = in.number("end_time", "end of the run in s");
  if (!(c.end_time > c.start_time))
    in.fail("end_time",
            fmt::format("must be after start_time = {:g} s, got {:g} s", c.start_time, c.end_time));
  if (!std::isfinite(c.end_time - c.start_time))
    in.fail("end_time", fmt::format("the run from {:g} s to {:g} s is too long to represent",
                                    c.start_time, c.end_time));
  // Output times are fractions of the run: its length must be a normal
  // number after division, and resolvable against the start time.
  if (!std::isnormal((c.end_time - c.start_time) * 1e-7) ||
      c.end_time - c.start_time < 1e-12 * std::abs(c.start_time))
    in.fail("end_time", fmt::format("the run from {:g} s to {:g} s is too short to resolve",
                                    c.start_time, c.end_time));
  c.integrator.relative_tolerance =
      in.positive_or("relative_tolerance", default_relative_tolerance);
  c.integrator.absolute_tolerance =
      in.positive_or("absolute_tolerance", default_absolute_tolerance);
  c.integrator.initial_step = in.number_or("initial_step", 0.0);
  if (c.integrator.initial_step < 0.0) in.fail("initial_step", "must be >= 0 (0: automatic)");
  c.integrator.max_step = in.number_or("max_step", 0.0);
  if (c.integrator.max_step < 0.0) in.fail("max_step", "must be >= 0 (0: unlimited)");
  const long max_steps = in.integer_or("max_steps", 1'000'000);
  if (max_steps < 1) in.fail("max_steps", "must be at least 1");
  c.integrator.max_steps = max_steps;
  // Steps the run cannot take: a largest step so small that the run needs
  // more steps than allowed, a first step beyond the run or below its
  // resolution.
  const double run = c.end_time - c.start_time;
  if (c.integrator.max_step > 0.0 &&
      !(run / c.integrator.max_step <= static_cast<double>(max_steps)))
    in.fail("max_step",
            fmt::format("{:g} s would need {:.3g} steps for the {:g} s run, more than "
                        "max_steps = {}",
                        c.integrator.max_step, run / c.integrator.max_step, run, max_steps));
  if (c.integrator.initial_step > 0.0 &&
      !(c.integrator.initial_step >= 1e-12 * run && c.integrator.initial_step <= run))
    in.fail("initial_step", fmt::format("must be 0 (automatic) or lie in [1e-12, 1] times the run "
                                        "({:g} s), got {:g} s",
                                        run, c.integrator.initial_step));
  in.finish();
}

std::vector<double> time_grid(TableReader& in, const std::string& list_key,
                              const std::string& interval_key, double start, double end,
                              int default_intervals) {
  if (in.has(list_key) && in.has(interval_key))
    in.fail(interval_key, fmt::format("give either {} or {}, not both", list_key, interval_key));
  if (!std::isfinite(end - start))
    in.fail_table(
        fmt::format("the run from {:g} s to {:g} s is too long to represent", start, end));
  std::vector<double> times;
  if (auto listed = in.maybe_numbers(list_key)) {
    times = *listed;
    if (times.empty()) in.fail(list_key, "must not be empty");
    if (!std::is_sorted(times.begin(), times.end()))
      in.fail(list_key, "times must be in increasing order");
    if (times.front() < start || times.back() > end)
      in.fail(list_key, fmt::format("times must lie within [start_time, end_time] = [{:g}, {:g}] s",
                                    start, end));
    times.erase(std::unique(times.begin(), times.end()), times.end());
    return times;
  }
  double interval = (end - start) / default_intervals;
  if (auto given = in.maybe_number(interval_key)) {
    interval = *given;
    if (!(interval > 0.0))
      in.fail(interval_key, fmt::format("must be positive, got {:g}", interval));
    if ((end - start) / interval > 1e7) in.fail(interval_key, "would write more than 10^7 rows");
  }
  const long count = std::lround(std::floor((end - start) / interval * (1.0 + 1e-12)));
  times.reserve(static_cast<std::size_t>(count) + 2);
  times.resize(static_cast<std::size_t>(count) + 1);
  for (std::size_t k = 0; k < times.size(); ++k)
    times[k] = start + static_cast<double>(k) * interval;
  if (end - times.back() > 1e-12 * (end - start)) {
    times.push_back(end);
  } else {
    times.back() = end;
  }
  return times;
}

void read_output(TableReader* in, CaseDescription& c) {
  static const toml::table empty;
  nlohmann::ordered_json scratch;
  const std::string source = c.source.string();  // outlives the reader, which keeps a reference
  TableReader fallback(empty, "output", source, scratch);
  TableReader& reader = in ? *in : fallback;
  c.output.times = time_grid(reader, "times", "interval", c.start_time, c.end_time, 200);
  c.output.shape_times =
      time_grid(reader, "shape_times", "shape_interval", c.start_time, c.end_time, 10);
  if (c.output.shape_times.size() > 100000)
    reader.fail(reader.has("shape_times") ? "shape_times" : "shape_interval",
                fmt::format("would write {} shapes (at most 10^5)", c.output.shape_times.size()));
  const long points = reader.integer_or("shape_points", 65);
  if (points < 2 || points > 100000)
    reader.fail("shape_points", fmt::format("must lie in [2, 100000], got {}", points));
  c.output.shape_points = static_cast<int>(points);
  c.output.every_step = reader.boolean_or("every_step", false);
  reader.finish();
}

WallsSpec read_walls(TableReader& in, const std::string& file) {
  WallsSpec walls;
  walls.outlet_x = in.number_or("outlet_x", std::numeric_limits<double>::infinity());
  if (std::isinf(walls.outlet_x)) in.echo("outlet_x", nullptr);
  const toml::node& node = in.require("segments", "an array of {start, end, role} tables");
  const toml::array* array = node.as_array();
  if (!array || array->empty())
    in.fail("segments",
            "expected a non-empty array of {start = [x, y], end = [x, y], role} tables");
  nlohmann::ordered_json segments_echo = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < array->size(); ++k) {
    const toml::table* table = (*array)[k].as_table();
    if (!table)
      in.fail("segments", fmt::format("element {} is a {}, not a table {{start, end, role}}", k + 1,
                                      type_name((*array)[k])));
    nlohmann::ordered_json segment_echo;
    TableReader segment(*table, fmt::format("walls.segments[{}]", k + 1), file, segment_echo);
    WallSegment wall;
    wall.start = segment.vector2("start", "[x, y] in m");
    wall.end = segment.vector2("end", "[x, y] in m");
    const std::string role =
        segment.choice("role",
                       {"slot-downstream", "slot-upstream", "channel-downstream",
                        "channel-upstream", "channel-upper", "other"},
                       "other");
    wall.role = *wall_role_from_name(role);
    if ((wall.end - wall.start).norm() == 0.0)
      segment.fail_table("the wall has zero length (start and end coincide)");
    segment.finish();
    walls.segments.push_back(wall);
    walls.lines.push_back(static_cast<int>(table->source().begin.line));
    segments_echo.push_back(segment_echo);
  }
  in.echo("segments", segments_echo);
  in.finish();
  return walls;
}

// A massive fibre's normal relaxation time tau_n = (m + C_a rho A) / zeta_n.
double normal_relaxation_time(const CaseDescription& c) {
  const double area = pi * c.fibre.diameter * c.fibre.diameter / 4.0;
  return (c.fibre.mass_per_length + c.fluid.added_mass_coefficient * c.fluid.density * area) /
         c.fluid.coefficients.normal;
}

// The fibre's fastest relaxation against the run's smallest step (the
// integrators' floor, 1e-13 of the run): much faster, its transient cannot
// be followed and the run ends in a step-size underflow. Valid input, so a
// warning naming both times and what helps.
void warn_of_fast_relaxation(const CaseDescription& c, const std::string& where) {
  const double drag = c.fluid.coefficients.normal;  // N s / m^2
  const double EI = c.fibre.bending_stiffness;
  double tau = HUGE_VAL;
  std::string what;
  if (const RodFibreSpec* rod = c.fibre.rod()) {
    // The discrete rod's stiffest bending mode: 16 EI / (zeta_n h^4).
    const double h = c.fibre.length / rod->segments;
    tau = drag * h * h * h * h / (16.0 * EI);
    what = fmt::format("the rod's segment bending, {} segments", rod->segments);
  } else if (c.fibre.modes() > 0) {
    // Mode m: EI (k_m^2 - kappa^2)^2 / zeta_n, k_m = m pi / L.
    const double k = c.fibre.modes() * pi / c.fibre.length;
    const double factor = k * k - c.fibre.curvature * c.fibre.curvature;
    tau = drag / (EI * factor * factor);
    what = fmt::format("bending mode {}", c.fibre.modes());
  }
  if (c.fibre.mass_given && c.fibre.mass_per_length > 0.0) {
    const double inertial = normal_relaxation_time(c);
    if (inertial < tau) {
      tau = inertial;
      what = "the fibre's inertia, tau_n = m / zeta_n";
    }
  }
  const double floor = minimum_step(c.start_time, c.end_time);
  if (tau < 100.0 * floor)
    warn(fmt::format(
        "{}: the fibre relaxes in {:.3g} s ({}), within 100 of the run's smallest steps "
        "({:.3g} s, 1e-13 of the run): the run may end in a step-size underflow; "
        "shorten the run (end_time), or use fewer modes or segments",
        where, tau, what, floor));
}

FibreProperties modal_properties(const CaseDescription& c) {
  return {CircularArc(c.fibre.length, c.fibre.curvature), c.fibre.diameter,
          c.fibre.bending_stiffness, c.fibre.modes()};
}

// The model's own checks, without building the modal model's tables.
void check_fibre_model(const CaseDescription& c) {
  if (c.fibre.rod()) {
    make_fibre_model(c);
  } else {
    ModalArcModel::check(modal_properties(c), c.fluid.coefficients, c.fibre.modal()->quadrature);
  }
}

}  // namespace

namespace detail {

toml::table parse_case_text(const std::string& text, const std::string& source_name) {
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& error) {
    const auto& where = error.source().begin;
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, where.line,
                                 where.column, error.description()));
  }
}

}  // namespace detail

CaseDescription read_case_text(const std::string& text, const std::string& source_name) {
  CaseDescription c =
      detail::read_case_table(detail::parse_case_text(text, source_name), source_name);
  c.text = text;
  return c;
}

CaseDescription detail::read_case_table(const toml::table& root, const std::string& source_name) {
  CaseDescription c;
  c.source = source_name;
  nlohmann::ordered_json& echo = c.echo;
  TableReader top(root, "top level", source_name, echo);

  nlohmann::ordered_json case_echo;
  if (auto table = top.table("case", false, case_echo)) {
    c.name = table->string_or("name", std::filesystem::path(source_name).stem().string());
    table->string_or("description", "");
    table->finish();
  } else {
    c.name = std::filesystem::path(source_name).stem().string();
  }
  echo["case"] = case_echo;
  echo["case"]["name"] = c.name;

  // Each table echoes into its own object, attached once read: references
  // into `echo` would not survive its growth.
  nlohmann::ordered_json fibre_echo;
  auto fibre_in = top.table("fibre", true, fibre_echo);
  c.fibre = read_fibre(*fibre_in, std::filesystem::path(source_name).parent_path());
  echo["fibre"] = fibre_echo;
  nlohmann::ordered_json fluid_echo;
  auto fluid_in = top.table("fluid", false, fluid_echo);
  if (fluid_in) {
    c.fluid = read_fluid(*fluid_in, c.fibre);
  } else {
    static const toml::table empty;
    TableReader defaults(empty, "fluid", source_name, fluid_echo);
    c.fluid = read_fluid(defaults, c.fibre);
  }
  echo["fluid"] = fluid_echo;
  if (!c.fibre.rod()) {
    try {
      ModalArcModel::check_rest_shape(modal_properties(c));
    } catch (const InputError& error) {
      fibre_in->fail(fibre_in->has("radius_of_curvature") ? "radius_of_curvature" : "arc_angle_deg",
                     error.what());
    }
  }
  try {
    // The model's own checks (for the modal model: that the quadrature
    // resolves the modes).
    check_fibre_model(c);
  } catch (const InputError& error) {
    if (c.fibre.rod()) fibre_in->fail_table(error.what());
    fibre_in->fail("quadrature_points",
                   fmt::format("{} ({} points in {} panels for {} modes): add points or panels",
                               error.what(), c.fibre.modal()->quadrature.points,
                               c.fibre.modal()->quadrature.panels, c.fibre.modes()));
  }
  nlohmann::ordered_json flow_echo;
  auto flow_in = top.table("flow", true, flow_echo);
  const std::filesystem::path source_path(source_name);
  c.flow =
      read_flow(*flow_in, c.fibre, c.fluid, source_path.parent_path(), source_path.stem().string());
  echo["flow"] = flow_echo;
  nlohmann::ordered_json initial_echo;
  auto initial_in = top.table("initial", false, initial_echo);
  c.initial = read_initial(initial_in ? &*initial_in : nullptr, c.fibre);
  // An analytic flow's speed where the fibre starts (an imported or
  // computed field's speeds are checked where it is read): a reference
  // height or a stagnation point far from the fibre makes a fast flow of a
  // slow rate.
  if (c.flow.type() != FlowKind::slot_channel && c.flow.type() != FlowKind::gridded) {
    const FlowPtr flow = make_flow(c.flow);
    const Vec2 middle = c.initial.placement.head<2>();
    const Vec2 half = 0.5 * c.fibre.length *
                      Vec2(std::cos(c.initial.placement(2)), std::sin(c.initial.placement(2)));
    for (const Vec2& point : {Vec2(middle - half), middle, Vec2(middle + half)}) {
      const double speed = flow->velocity(point, 0.0).norm();
      if (!(speed <= ranges::max_speed))
        flow_in->fail_table(fmt::format(
            "the flow's speed at the fibre's start, ({:g}, {:g}) m, is {:g} m/s: at most {:g} "
            "m/s (beyond it the liquid is not incompressible; check reference_height, "
            "stagnation_point, centre_height or translation against [initial] midpoint)",
            point.x(), point.y(), speed, ranges::max_speed));
    }
  }
  if (!initial_in) {
    initial_echo["placement"] = {0.0, 0.0, 0.0};
    initial_echo["modal_amplitudes"] = c.initial.modal_amplitudes;
  }
  echo["initial"] = initial_echo;
  nlohmann::ordered_json integrator_echo;
  auto integrator_in = top.table("integrator", true, integrator_echo);
  read_integrator(*integrator_in, c);
  echo["integrator"] = integrator_echo;
  nlohmann::ordered_json walls_echo;
  if (auto walls_in = top.table("walls", false, walls_echo)) {
    if (c.flow.type() == FlowKind::slot_channel)
      walls_in->fail_table("the slot-channel flow makes its own walls: remove [walls]");
    c.walls = read_walls(*walls_in, source_name);
    echo["walls"] = walls_echo;
  }
  const bool has_screen =
      c.flow.type() == FlowKind::slot_channel ||
      std::any_of(c.walls.segments.begin(), c.walls.segments.end(),
                  [](const WallSegment& w) { return w.role == WallRole::slot_downstream; });
  nlohmann::ordered_json contact_echo;
  auto contact_in = top.table("contact", false, contact_echo);
  {
    static const toml::table empty;
    TableReader defaults(empty, "contact", source_name, contact_echo);
    TableReader& in = contact_in ? *contact_in : defaults;
    c.contact.rule = in.choice("rule", contact_rule_names, ContactRule::first_contact);
    c.contact.height_reference =
        in.choice("height_reference", height_reference_names, HeightReference::midpoint);
    if (c.flow.type() == FlowKind::slot_channel) {
      // The fibre must fit wholly below the entry depth, inside the slot
      // and its accept chamber.
      const SlotChannelSpec& slot = c.flow.slot();
      c.contact.entry_depth = in.positive_or("entry_depth", slot.slot_width);
      const double room = slot.slot_depth + slot.chamber_depth - c.fibre.length;
      if (!(c.contact.entry_depth < room))
        in.fail("entry_depth",
                fmt::format("{:g} m leaves no room for the fibre: the slot and its accept "
                            "chamber are {:g} m deep and the fibre {:g} m long (deepen "
                            "[flow] chamber_depth)",
                            c.contact.entry_depth, slot.slot_depth + slot.chamber_depth,
                            c.fibre.length));
    } else if (in.has("entry_depth")) {
      c.contact.entry_depth = in.positive_or("entry_depth", 0.0);
    }
    // Kept 0 unless given: the default follows the fibre (its length) and
    // the flow (screen_decision), whichever fibre a study puts in
    // (set_fibre); the summary's contact section gives the distance used.
    if (in.has("pass_distance")) c.contact.pass_distance = in.positive_or("pass_distance", 0.0);
    if (in.has("staple_time")) {
      c.contact.staple_time = in.positive_or("staple_time", 0.0);
    }
    c.contact.approach_rate = in.positive_or("approach_rate", 2.0e4);
    if (in.has("impact_time")) {
      c.contact.impact_time = in.number("impact_time", "s");
      if (!c.fibre.mass_given)
        in.fail("impact_time", "is for a fibre with mass: set [fibre] density or mass_per_length");
      if (c.contact.rule != ContactRule::continued)
        in.fail("impact_time", "is for the continued-contact rule (rule = \"continued\")");
      // An impact must be short against the fibre's own relaxation: at
      // most tau_n / 10 (a fibre meeting the wall at v_n travels v_n t_c
      // while it stops).
      const double tau = normal_relaxation_time(c);
      // ... and long against 1e-4 tau_n: shorter, the impact's rate would
      // swamp the fibre's own relaxation in double precision.
      if (!(c.contact.impact_time >= 0.0 &&
            (c.contact.impact_time == 0.0 || c.fibre.mass_per_length == 0.0 ||
             (c.contact.impact_time >= 1e-4 * tau && c.contact.impact_time <= 0.1 * tau))))
        in.fail("impact_time",
                fmt::format("must be 0 (tau_n / 100) or lie in [tau_n / 10^4, tau_n / 10] = "
                            "[{:.3g}, {:.3g}] s, got {:g}",
                            1e-4 * tau, 0.1 * tau, c.contact.impact_time));
    }
    if (contact_in && !has_screen)
      in.fail_table(
          "contact settings need a screen: a slot-channel flow, or [walls] with a "
          "slot-downstream wall");
    in.finish();
  }
  echo["contact"] = contact_echo;
  nlohmann::ordered_json output_echo;
  auto output_in = top.table("output", false, output_echo);
  read_output(output_in ? &*output_in : nullptr, c);
  output_echo["time_rows"] = c.output.times.size();
  output_echo["shape_count"] = c.output.shape_times.size();
  echo["output"] = output_echo;
  warn_of_fast_relaxation(c, fibre_in->where("bending_stiffness"));
  // Read by their own modules (population.hpp, sweep.hpp) from c.text.
  c.has_population = top.has("population");
  c.has_sweep = top.has("sweep");
  top.accept("population");
  top.accept("sweep");
  top.finish();
  return c;
}

CaseDescription read_case_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError(fmt::format("{}: case file not found", path.string()));
  if (std::filesystem::is_directory(path, ec))
    throw InputError(fmt::format("{}: is a folder, not a case file", path.string()));
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(fmt::format("{}: not a regular file", path.string()));
  if (std::filesystem::file_size(path, ec) > 16u * 1024 * 1024)
    throw InputError(fmt::format("{}: larger than 16 MiB: not a case file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(fmt::format("{}: cannot open the case file for reading", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(fmt::format("{}: read error", path.string()));
  return read_case_text(text.str(), path.string());
}

void set_fibre(CaseDescription& c, FibreSpec fibre) {
  const auto fail = [](const char* key, double value, const std::string& what) {
    throw InputError(fmt::format("[fibre] {} = {:g}: {}", key, value, what));
  };
  if (!(fibre.length >= ranges::min_length && fibre.length <= ranges::max_length))
    fail("length", fibre.length,
         fmt::format("must lie in [{:g}, {:g}] m", ranges::min_length, ranges::max_length));
  if (!(fibre.diameter >= ranges::min_diameter && fibre.diameter <= ranges::max_diameter))
    fail("diameter", fibre.diameter,
         fmt::format("must lie in [{:g}, {:g}] m", ranges::min_diameter, ranges::max_diameter));
  if (!(fibre.diameter < fibre.length))
    fail("diameter", fibre.diameter,
         fmt::format("must be smaller than the length {:g} m (a slender fibre)", fibre.length));
  const double modulus = ranges::youngs_modulus(fibre.bending_stiffness, fibre.diameter);
  if (!(fibre.bending_stiffness > 0.0) ||
      !(modulus >= ranges::min_modulus && modulus <= ranges::max_modulus))
    fail("bending_stiffness", fibre.bending_stiffness,
         fmt::format("means a Young's modulus of {:.3g} Pa at d = {:g} m, outside [{:g}, {:g}] Pa",
                     modulus, fibre.diameter, ranges::min_modulus, ranges::max_modulus));
  if (!(fibre.curvature >= 0.0 && fibre.curvature * fibre.length <= pi * (1.0 + 1e-12)))
    fail("curvature", fibre.curvature,
         fmt::format("an arc angle of {:g} deg, outside [0, 180] deg",
                     fibre.curvature * fibre.length / degree));
  // What the reader derives from the fibre: the mass of a given density,
  // the local drag law's coefficients, the rod's segment angles.
  const double area = pi * fibre.diameter * fibre.diameter / 4.0;
  if (fibre.density > 0.0) fibre.mass_per_length = fibre.density * area;
  // A mass per length given, the diameter drawn: the density it implies,
  // in the reader's range.
  if (fibre.mass_per_length > 0.0 && !(fibre.density > 0.0)) {
    const double density = fibre.mass_per_length / area;
    if (!(density >= 1.0 && density <= 1e5))
      fail("mass_per_length", fibre.mass_per_length,
           fmt::format("at d = {:g} m means a density of {:.3g} kg/m^3, outside [1, 1e5] kg/m^3",
                       fibre.diameter, density));
  }
  if (c.fluid.resistance != "given") {
    if (!(2.0 * fibre.length / fibre.diameter > std::exp(0.5)))
      fail("length", fibre.length, "slender-body coefficients need ln(2L/d) > 1/2 (L/d > 0.83)");
    c.fluid.coefficients =
        c.fluid.resistance == "cox"
            ? cox_coefficients(c.fluid.viscosity, fibre.length, fibre.diameter)
            : local_sbt_coefficients(c.fluid.viscosity, fibre.length, fibre.diameter);
  }
  if (RodFibreSpec* rod = fibre.rod()) {
    rod->rest_shape.length = fibre.length;
    rod->rest_shape.curvature = fibre.curvature;
    segment_rest_angles(rod->rest_shape, rod->segments);  // throws for an unusable shape
  }
  c.fibre = std::move(fibre);
  check_fibre_model(c);
}

FibreSpec scaled_fibre(const FibreSpec& fibre, double length) {
  FibreSpec scaled = fibre;
  const double scale = length / fibre.length;
  scaled.length = length;
  scaled.curvature = fibre.curvature / scale;
  if (RodFibreSpec* rod = scaled.rod()) {
    RestShapeSpec& shape = rod->rest_shape;
    shape.length = length;
    shape.curvature = scaled.curvature;
    for (RestShapeSpec::Arc& arc : shape.arcs) {
      arc.length *= scale;
      arc.curvature /= scale;
    }
    for (RestShapeSpec::Kink& kink : shape.kinks) kink.arc_length *= scale;
    // A polyline is scaled to the fibre's length wherever it is used.
  }
  return scaled;
}

std::shared_ptr<FibreModel> make_fibre_model(const FibreSpec& fibre,
                                             const ResistanceCoefficients& coefficients) {
  if (const RodFibreSpec* rod = fibre.rod()) {
    RodProperties properties{rod->rest_shape, fibre.diameter, fibre.bending_stiffness,
                             rod->segments};
    properties.rest_shape.length = fibre.length;
    if (properties.rest_shape.arcs.empty() && properties.rest_shape.polyline.empty())
      properties.rest_shape.curvature = fibre.curvature;
    return std::make_shared<RodModel>(properties, coefficients);
  }
  const ModalFibreSpec& modal = *fibre.modal();
  return std::make_shared<ModalArcModel>(
      FibreProperties{CircularArc(fibre.length, fibre.curvature), fibre.diameter,
                      fibre.bending_stiffness, modal.modes},
      coefficients, modal.quadrature);
}

std::shared_ptr<FibreModel> make_fibre_model(const CaseDescription& c) {
  return make_fibre_model(c.fibre, c.fluid.coefficients);
}

std::filesystem::path closed_slot_cache(const std::filesystem::path& cache) {
  const std::string name = cache.filename().string(), suffix = ".flow.vtk";
  std::filesystem::path closed = cache;
  if (name.size() > suffix.size() && name.ends_with(suffix)) {
    closed.replace_filename(name.substr(0, name.size() - suffix.size()) + ".closed-slot" + suffix);
  } else {
    closed.replace_filename(cache.stem().string() + ".closed-slot" + cache.extension().string());
  }
  return closed;
}

namespace {

FlowPtr make_field(const UniformFlowSpec& f) {
  return std::make_shared<UniformFlow>(f.velocity);
}
FlowPtr make_field(const SimpleShearFlowSpec& f) {
  return std::make_shared<SimpleShearFlow>(f.shear_rate, f.reference_height);
}
FlowPtr make_field(const PlanarExtensionFlowSpec& f) {
  return std::make_shared<PlanarExtensionFlow>(f.strain_rate, f.stagnation_point);
}
FlowPtr make_field(const PoiseuilleFlowSpec& f) {
  return std::make_shared<PoiseuilleChannelFlow>(f.centreline_velocity, f.half_height,
                                                 f.centre_height);
}
FlowPtr make_field(const ValidationFlowSpec& f) {
  return std::make_shared<ValidationFlow>(f.peak_velocity, f.centre_height, f.reference_length);
}
FlowPtr make_field(const SlotChannelFlowSpec& f) {
  if (f.slot.reynolds > 0.0 && f.pulse.kind != SlotPulse::Kind::steady) {
    // Solved in time (not cached): snapshots over a period, each with the
    // accept chamber below the slot. The steady field of the means, for
    // the grid and the exit layer's steady value, is the steady solution
    // of the same equations: Stokes flow without convection.
    SlotChannelSpec steady_spec = f.slot;
    if (!f.unsteady.convection) steady_spec.reynolds = 0.0;
    GriddedFlowField steady = slot_channel_field(steady_spec, f.cache_file, f.interpolation);
    UnsteadySlotFlow unsteady = solve_slot_channel_pulse(f.slot, f.pulse, f.unsteady);
    for (NodalField& snapshot : unsteady.snapshots)
      snapshot = with_accept_chamber(snapshot, f.slot);
    const std::string description = fmt::format(
        "time-periodic slot flow ({}, Re = {:g}{}, {} snapshots a period; periodic to {:.2g} "
        "after {} periods)",
        to_string(f.pulse.kind), f.slot.reynolds, f.unsteady.convection ? "" : ", unsteady Stokes",
        f.unsteady.steps_per_period, unsteady.periodicity, unsteady.periods);
    return std::make_shared<SnapshotFlowField>(std::move(unsteady.snapshots), unsteady.period,
                                               unsteady.period_start, std::move(steady),
                                               description, f.interpolation);
  }
  GriddedFlowField steady = slot_channel_field(f.slot, f.cache_file, f.interpolation);
  if (f.pulse.kind == SlotPulse::Kind::steady)
    return std::make_shared<GriddedFlowField>(std::move(steady));
  // The same channel with the slot closed to through-flow: the second
  // field of the superposition (docs/pulsation.md).
  SlotChannelSpec closed = f.slot;
  closed.slot_velocity_ratio = 0.0;
  GriddedFlowField no_slot = slot_channel_field(
      closed, f.cache_file.empty() ? f.cache_file : closed_slot_cache(f.cache_file),
      f.interpolation);
  return std::make_shared<PulsedSlotFlow>(
      std::move(steady), std::move(no_slot), f.slot.mean_velocity,
      f.slot.slot_velocity_ratio * f.slot.mean_velocity, f.pulse);
}
// One imported field in SI units, its speeds checked.
NodalField read_imported_field(const GriddedFlowSpec& f, const std::filesystem::path& file) {
  NodalField field = f.format == "csv"
                         ? read_csv_field(file, f.mask_name, f.mask_given)
                         : read_vtk_legacy(file, f.vector_name, f.mask_name, f.mask_given);
  for (double& x : field.x) x *= f.length_unit;
  for (double& y : field.y) y *= f.length_unit;
  for (const std::vector<double>* axis : {&field.x, &field.y})
    for (double c : {axis->front(), axis->back()})
      if (!(std::abs(c) <= ranges::max_position))
        throw InputError(fmt::format(
            "{}: a grid node at {:g} m: positions must lie within {:g} m of the origin (check "
            "[flow] length_unit)",
            file.string(), c, ranges::max_position));
  field.u *= f.velocity_unit;
  field.v *= f.velocity_unit;
  const double fastest = std::sqrt((field.u.square() + field.v.square()).maxCoeff());
  if (!(fastest <= ranges::max_speed))
    throw InputError(fmt::format(
        "{}: [flow] the field's largest speed is {:g} m/s (velocity_unit {:g}): at most {:g} "
        "m/s (beyond it the liquid is not incompressible); check velocity_unit",
        file.string(), fastest, f.velocity_unit, ranges::max_speed));
  return field;
}

FlowPtr make_field(const GriddedFlowSpec& f) {
  if (f.series_files.empty())
    return std::make_shared<GriddedFlowField>(read_imported_field(f, f.field_file),
                                              "imported field " + f.field_file.string(),
                                              f.interpolation);
  // A time series: one grid and mask for all, the period's mean the steady field.
  std::vector<NodalField> snapshots;
  snapshots.reserve(f.series_files.size());
  for (const std::filesystem::path& file : f.series_files) {
    snapshots.push_back(read_imported_field(f, file));
    const NodalField& first = snapshots.front();
    const NodalField& last = snapshots.back();
    if (last.x != first.x || last.y != first.y)
      throw InputError(fmt::format(
          "{}: [flow] files: not on the grid of {} (a time series' fields share one grid)",
          file.string(), f.series_files.front().string()));
    if (!(last.solid == first.solid).all())
      throw InputError(fmt::format(
          "{}: [flow] files: its solid mask differs from that of {} (a time series' walls do "
          "not move)",
          file.string(), f.series_files.front().string()));
  }
  NodalField mean = snapshots_mean(snapshots);
  const std::string description =
      fmt::format("imported time series of {} fields over {:g} s ({} ...)", snapshots.size(),
                  f.period, f.series_files.front().string());
  GriddedFlowField steady(std::move(mean), "the series' period mean", f.interpolation);
  return std::make_shared<SnapshotFlowField>(std::move(snapshots), f.period, f.period_start,
                                             std::move(steady), description, f.interpolation);
}

}  // namespace

FlowPtr make_flow(const FlowSpec& spec) {
  const bool moved = spec.rotation != 0.0 || spec.translation != Vec2::Zero();
  // As read_flow refuses it: the walls would not move with the field.
  if (moved && (spec.as<SlotChannelFlowSpec>() || spec.as<GriddedFlowSpec>()))
    throw InputError(
        "[flow] rotation_deg, translation: a slot-channel or gridded flow cannot be moved; "
        "place the fibre in the flow's own frame instead");
  FlowPtr flow = std::visit([](const auto& f) { return make_field(f); }, spec.kind);
  if (moved) flow = std::make_shared<TransformedFlow>(flow, spec.rotation, spec.translation);
  return flow;
}

Walls make_walls(const CaseDescription& c, const FlowField& flow) {
  if (const auto* slot = c.flow.as<SlotChannelFlowSpec>()) return slot->walls();
  const GriddedFlowField* gridded = gridded_geometry(flow);
  if (c.walls.segments.empty()) {
    // No walls: an imported grid's edges still bound the domain.
    Walls box;
    if (gridded) {
      const NodalField& grid = gridded->field();
      box.inlet_x = grid.x.front();
      box.outlet_x = grid.x.back();
      box.bottom_y = grid.y.front();
      box.top_y = grid.y.back();
    }
    return box;
  }
  Walls walls = walls_from_segments(c.walls.segments, c.walls.outlet_x);
  if (gridded) {
    if (std::isinf(walls.outlet_x)) walls.outlet_x = gridded->field().x.back();
    // The grid's edges bound the domain: a fibre reaching one has left it.
    // An edge along which a wall runs is that wall's (the first-contact
    // rule may let a fibre graze it), not an edge a fibre leaves through.
    const NodalField& grid = gridded->field();
    auto walled = [&](double level, bool horizontal) {
      const double tolerance =
          1e-9 * (grid.x.back() - grid.x.front() + grid.y.back() - grid.y.front());
      return std::any_of(walls.segments.begin(), walls.segments.end(), [&](const WallSegment& w) {
        return horizontal ? std::abs(w.start.y() - level) <= tolerance &&
                                std::abs(w.end.y() - level) <= tolerance
                          : std::abs(w.start.x() - level) <= tolerance &&
                                std::abs(w.end.x() - level) <= tolerance;
      });
    };
    if (!walled(grid.x.front(), false)) walls.inlet_x = grid.x.front();
    if (!walled(grid.y.front(), true)) walls.bottom_y = grid.y.front();
    if (!walled(grid.y.back(), true)) walls.top_y = grid.y.back();
    const std::string problem = walls_closure_problem(walls, gridded->field());
    if (!problem.empty())
      throw InputError(fmt::format("{}: [walls] {}", c.source.string(), problem));
  }
  return walls;
}

Eigen::VectorXd initial_state(const CaseDescription& c) {
  return initial_state(c, *make_fibre_model(c));
}

Eigen::VectorXd initial_state(const CaseDescription& c, const FibreModel& model) {
  if (const auto* modal = dynamic_cast<const ModalArcModel*>(&model))
    return modal->state(c.initial.placement, c.initial.modal_amplitudes);
  return model.rest_state(c.initial.placement);
}

}  // namespace fibreflow
