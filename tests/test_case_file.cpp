// Case-file reading: every bad-input class gives one clear message naming
// the key and the file line (issue: bad input), and good input round-trips.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/io/case_file.hpp"

namespace fibreflow {
namespace {

const std::string valid_case = R"([fibre]
length = 3.0e-3
diameter = 3.0e-5
bending_stiffness = 1.0e-11
arc_angle_deg = 30.0
modes = 3

[flow]
type = "simple-shear"
shear_rate = 100.0

[initial]
midpoint = [0.0, 1.0e-3]
orientation_deg = 90.0

[integrator]
end_time = 0.01
)";

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test text lacks: " + from);
  return text.replace(at, from.size(), to);
}

// The message of the InputError that reading `text` raises.
std::string error_of(const std::string& text) {
  try {
    read_case_text(text, "case.toml");
  } catch (const InputError& error) {
    EXPECT_EQ(error.status(), ExitStatus::input_error);
    return error.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return {};
}

TEST(CaseFile, ValidCaseIsReadWithDefaults) {
  const CaseDescription c = read_case_text(valid_case, "case.toml");
  EXPECT_DOUBLE_EQ(c.fibre.length, 3e-3);
  EXPECT_NEAR(c.fibre.curvature, (30.0 * std::numbers::pi / 180.0) / 3e-3, 1e-12);
  EXPECT_EQ(c.fibre.modes(), 3);
  EXPECT_EQ(c.fibre.modal()->quadrature.points, 32);
  EXPECT_EQ(c.fluid.resistance, "cox");
  EXPECT_DOUBLE_EQ(c.fluid.viscosity, 1e-3);
  EXPECT_EQ(c.integrator.method, IntegrationMethod::rodas4);
  EXPECT_DOUBLE_EQ(c.initial.placement(2), std::numbers::pi / 2);
  EXPECT_EQ(c.output.times.size(), 201u);  // default: 200 intervals
  EXPECT_DOUBLE_EQ(c.output.times.back(), 0.01);
  EXPECT_EQ(c.output.shape_times.size(), 11u);
  EXPECT_EQ(c.echo["fibre"]["modes"], 3);
  EXPECT_EQ(c.name, "case");
}

TEST(CaseFile, CentreOfCurvatureFormGivesTheMidpointFormPlacement) {
  // Thesis set-up of 7.1.2: centre at (-r, 0), theta = -alpha0/2 puts the
  // arc's midpoint at the origin with its tangent along +y.
  const std::string text =
      replace(replace(valid_case, "midpoint = [0.0, 1.0e-3]",
                      "centre_of_curvature = [-5.729577951308232e-3, 0.0]"),  // r = L / (pi/6)
              "orientation_deg = 90.0", "theta_deg = -15.0");
  const CaseDescription c = read_case_text(text, "case.toml");
  EXPECT_NEAR(c.initial.placement(0), 0.0, 1e-9);
  EXPECT_NEAR(c.initial.placement(1), 0.0, 1e-12);
  EXPECT_NEAR(c.initial.placement(2), std::numbers::pi / 2, 1e-12);
}

struct BadInput {
  std::string label;
  std::string from;
  std::string to;
  std::string expected;  // substring of the message
};

class BadInputs : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputs, NameTheKeyAndLine) {
  const BadInput& bad = GetParam();
  const std::string message = error_of(replace(valid_case, bad.from, bad.to));
  EXPECT_NE(message.find(bad.expected), std::string::npos)
      << "message: " << message << "\nexpected to contain: " << bad.expected;
  EXPECT_EQ(message.rfind("case.toml:", 0), 0u) << message;  // file:line first
}

INSTANTIATE_TEST_SUITE_P(
    Classes, BadInputs,
    ::testing::Values(
        BadInput{"missing_key", "length = 3.0e-3\n", "",
                 "case.toml:1: [fibre] missing required key 'length'"},
        BadInput{"missing_table", "[integrator]\nend_time = 0.01\n", "",
                 "missing required key 'integrator'"},
        BadInput{"unknown_key", "modes = 3", "modes = 3\nbendng_stiffness = 2.0",
                 "case.toml:7: [fibre] bendng_stiffness: unknown key"},
        BadInput{"unknown_table", "[integrator]", "[integrater]\nx=1\n[integrator]",
                 "[top level] integrater: unknown key"},
        BadInput{"wrong_type_string", "length = 3.0e-3", "length = \"3 mm\"",
                 "case.toml:2: [fibre] length: expected a number, got a string"},
        BadInput{"wrong_type_float_for_integer", "modes = 3", "modes = 3.5",
                 "case.toml:6: [fibre] modes: expected an integer, got a float"},
        BadInput{"wrong_type_array", "midpoint = [0.0, 1.0e-3]", "midpoint = [0.0]",
                 "[initial] midpoint: expected 2 numbers"},
        BadInput{"length_not_positive", "length = 3.0e-3", "length = -3.0e-3",
                 "case.toml:2: [fibre] length: must be positive, got -0.003"},
        BadInput{"diameter_zero", "diameter = 3.0e-5", "diameter = 0.0",
                 "[fibre] diameter: must be positive"},
        BadInput{"stiffness_negative", "bending_stiffness = 1.0e-11", "bending_stiffness = -1.0",
                 "[fibre] bending_stiffness: must be positive"},
        BadInput{"viscosity_zero", "[flow]", "[fluid]\nviscosity = 0.0\n[flow]",
                 "[fluid] viscosity: must be positive"},
        BadInput{"arc_angle_too_large", "arc_angle_deg = 30.0", "arc_angle_deg = 190.0",
                 "case.toml:5: [fibre] arc_angle_deg: must lie in [0, 180] degrees, got 190"},
        BadInput{"arc_angle_negative", "arc_angle_deg = 30.0", "arc_angle_deg = -1.0",
                 "[fibre] arc_angle_deg: must lie in [0, 180]"},
        // A semicircle's first mode is the radial part of a rigid
        // translation: no restoring force in the modal model.
        BadInput{"semicircle_with_modes", "arc_angle_deg = 30.0", "arc_angle_deg = 180.0",
                 "case.toml:5: [fibre] arc_angle_deg: a 180 deg arc leaves the modal model's "
                 "first bending mode without a restoring force"},
        BadInput{"semicircle_by_radius", "arc_angle_deg = 30.0",
                 "radius_of_curvature = 0.954929658551372e-3",
                 "[fibre] radius_of_curvature: a 180 deg arc leaves the modal model's"},
        BadInput{"radius_too_small", "arc_angle_deg = 30.0", "radius_of_curvature = 0.5e-3",
                 "[fibre] radius_of_curvature: arc angle L/r"},
        BadInput{"modes_negative", "modes = 3", "modes = -1",
                 "case.toml:6: [fibre] modes: must be >= 0, got -1"},
        BadInput{"tolerance_zero", "end_time = 0.01", "end_time = 0.01\nrelative_tolerance = 0.0",
                 "[integrator] relative_tolerance: must be positive"},
        BadInput{"abs_tolerance_negative", "end_time = 0.01",
                 "end_time = 0.01\nabsolute_tolerance = -1e-9",
                 "[integrator] absolute_tolerance: must be positive"},
        BadInput{"end_before_start", "end_time = 0.01", "end_time = -1.0",
                 "[integrator] end_time: must be after start_time"},
        BadInput{"unknown_method", "end_time = 0.01", "end_time = 0.01\nmethod = \"euler\"",
                 "[integrator] method: unknown value 'euler'"},
        BadInput{"unknown_flow", "type = \"simple-shear\"", "type = \"vortex\"",
                 "case.toml:9: [flow] type: unknown value 'vortex'"},
        BadInput{"both_curvature_keys", "arc_angle_deg = 30.0",
                 "arc_angle_deg = 30.0\nradius_of_curvature = 1.0",
                 "give either radius_of_curvature or arc_angle_deg"},
        BadInput{"nan_value", "shear_rate = 100.0", "shear_rate = nan",
                 "[flow] shear_rate: must be a finite number"},
        BadInput{"syntax_error", "modes = 3", "modes = = 3", "case.toml:6:"},
        BadInput{"output_times_outside", "end_time = 0.01",
                 "end_time = 0.01\n[output]\ntimes = [0.0, 0.5]",
                 "[output] times: times must lie within"},
        BadInput{"too_few_quadrature_points", "modes = 3", "modes = 3\nquadrature_points = 4",
                 "[fibre] quadrature_points: must lie in [m + 3, 4096]"},
        BadInput{"modal_amplitudes_count", "orientation_deg = 90.0",
                 "orientation_deg = 90.0\nmodal_amplitudes = [1e-5]",
                 "[initial] modal_amplitudes: expected 3 amplitudes"},
        // Found by fuzz/fuzz_case_file (fuzz/regressions): integers beyond
        // 2^53, a run too long for a double, an infinite resistance.
        BadInput{"run_too_long", "end_time = 0.01", "start_time = -1e308\nend_time = 1e308",
                 "[integrator] end_time: the run from -1e+308 s to 1e+308 s is too long"},
        BadInput{"orientation_not_a_number", "orientation_deg = 90.0", "orientation_deg = true",
                 "[initial] orientation_deg: expected a number, got a boolean"},
        BadInput{"absurd_viscosity", "[flow]", "[fluid]\nviscosity = 1e308\n[flow]",
                 "[fluid] viscosity: must lie in [1e-06, 10000] Pa s"},
        BadInput{"walls_with_slot_flow", "type = \"simple-shear\"\nshear_rate = 100.0",
                 "type = \"slot-channel\"\n[walls]\nsegments = []",
                 "[walls] the slot-channel flow makes its own walls"},
        // The transform moves the field, not a slot channel's walls and
        // screen or a grid's mask: refused where the flow has geometry.
        BadInput{"slot_flow_translated", "type = \"simple-shear\"\nshear_rate = 100.0",
                 "type = \"slot-channel\"\ntranslation = [0.0, 1e-4]",
                 "case.toml:10: [flow] translation: a slot-channel flow cannot be moved: its "
                 "walls and screen would not move with it"},
        BadInput{"slot_flow_rotated", "type = \"simple-shear\"\nshear_rate = 100.0",
                 "type = \"slot-channel\"\nrotation_deg = 30.0",
                 "case.toml:10: [flow] rotation_deg: a slot-channel flow cannot be moved"},
        // Found by a probe: an angle of 1e300 deg froze the fibre (phi
        // kept no digits below the turn); a far reference height or
        // stagnation point made a 1e8 m/s flow of a slow shear.
        BadInput{"orientation_absurd", "orientation_deg = 90.0", "orientation_deg = 1e300",
                 "case.toml:14: [initial] orientation_deg: 1e+300 deg: angles must lie within "
                 "36000 deg"},
        BadInput{
            "reference_height_absurd", "shear_rate = 100.0",
            "shear_rate = 100.0\nreference_height = 1e6",
            "case.toml:11: [flow] reference_height: 1e+06 m: positions must lie within 1000 m"},
        BadInput{"flow_too_fast_at_the_fibre", "shear_rate = 100.0",
                 "shear_rate = 100.0\nreference_height = -900.0",
                 "case.toml:8: [flow] the flow's speed at the fibre's start"},
        BadInput{"walls_empty", "[initial]", "[walls]\nsegments = []\n[initial]",
                 "[walls] segments: expected a non-empty array"},
        BadInput{"wall_unknown_role", "[initial]",
                 "[walls]\nsegments = [{start = [0, 0], end = [1, 0], role = \"floor\"}]\n"
                 "[initial]",
                 "[walls.segments[1]] role: unknown value 'floor'"},
        BadInput{"wall_zero_length", "[initial]",
                 "[walls]\nsegments = [{start = [0, 0], end = [0, 0]}]\n[initial]",
                 "[walls.segments[1]] the wall has zero length"},
        BadInput{"contact_without_screen", "[initial]",
                 "[contact]\nrule = \"continued\"\n[initial]",
                 "[contact] contact settings need a screen"}),
    [](const auto& test_info) { return test_info.param.label; });

TEST(CaseFile, AGriddedFlowIsNotMovedWithoutItsGridAndMask) {
  // As a slot channel's (BadInputs slot_flow_*): the transform would move
  // the imported field but not its grid's edges, solid mask or walls.
  const std::string source = std::string(FIBREFLOW_TEST_DATA_DIR) + "/case.toml";
  const std::string text = replace(valid_case, "type = \"simple-shear\"\nshear_rate = 100.0",
                                   "type = \"gridded\"\nfile = \"uniform_grid.csv\"");
  EXPECT_NO_THROW(read_case_text(text, source));
  try {
    read_case_text(replace(text, "uniform_grid.csv\"", "uniform_grid.csv\"\nrotation_deg = 30.0"),
                   source);
    ADD_FAILURE() << "a rotated gridded flow was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what())
                  .find("case.toml:11: [flow] rotation_deg: a gridded flow cannot be moved: its "
                        "walls, grid and solid mask would not move with it"),
              std::string::npos)
        << error.what();
  }
}

TEST(CaseFile, ACsvFlowFileHasNoVectorToChoose) {
  const std::string source = std::string(FIBREFLOW_TEST_DATA_DIR) + "/case.toml";
  const std::string text =
      replace(valid_case, "type = \"simple-shear\"\nshear_rate = 100.0",
              "type = \"gridded\"\nfile = \"uniform_grid.csv\"\nvector = \"U\"");
  try {
    read_case_text(text, source);
    ADD_FAILURE() << "a CSV flow's vector was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("case.toml:11: [flow] vector: is for a VTK file's"),
              std::string::npos)
        << error.what();
  }
}

TEST(CaseFile, IntegersBeyondTwoToThe53AreNumbers) {
  // Found by fuzz/fuzz_case_file: toml++ will not give such an integer as a
  // double, and the reader used to throw std::bad_optional_access (exit 70).
  // Read as the nearest double, they are then refused by the physical
  // ranges (docs/case-file.md#ranges), naming the key.
  EXPECT_NE(error_of(replace(valid_case, "shear_rate = 100.0", "shear_rate = 9007199254740993"))
                .find("[flow] shear_rate: 9.0072e+15 1/s: at most"),
            std::string::npos);
  EXPECT_NE(error_of(replace(valid_case, "midpoint = [0.0, 1.0e-3]",
                             "midpoint = [9223372036854775807, 0]"))
                .find("[initial] midpoint: a fibre 9.22337e+18 m from the origin"),
            std::string::npos);
  const CaseDescription c =
      read_case_text(replace(valid_case, "shear_rate = 100.0", "shear_rate = 90071"), "case.toml");
  EXPECT_EQ(c.flow.as<SimpleShearFlowSpec>()->shear_rate, 90071.0);
}

TEST(CaseFile, AbsurdButFinitePhysicsIsRefusedNamingTheKey) {
  // Each physical input has a plausible range (docs/case-file.md#ranges):
  // finite values outside it are refused with the key's line, not run.
  struct Absurd {
    std::string from, to, expected;
  };
  const std::vector<Absurd> cases = {
      {"length = 3.0e-3", "length = 1.0e3",
       "case.toml:2: [fibre] length: must lie in [1e-06, 1] m"},
      {"length = 3.0e-3\ndiameter = 3.0e-5", "length = 1.0e-9\ndiameter = 1.0e-10",
       "[fibre] length: must lie in"},
      {"diameter = 3.0e-5", "diameter = 1.0e-20", "[fibre] diameter: must lie in [1e-08, 0.01] m"},
      {"bending_stiffness = 1.0e-11", "bending_stiffness = 1.0e-300",
       "[fibre] bending_stiffness: 1e-300 N m^2 at d = 3e-05 m means a Young's modulus"},
      {"bending_stiffness = 1.0e-11", "bending_stiffness = 1.0e300",
       "[fibre] bending_stiffness: 1e+300 N m^2"},
      {"[flow]", "[fluid]\nviscosity = 1e-30\n[flow]", "[fluid] viscosity: must lie in"},
      {"shear_rate = 100.0", "shear_rate = 1e300", "[flow] shear_rate: 1e+300 1/s: at most"},
      {"midpoint = [0.0, 1.0e-3]", "midpoint = [1e300, 1.0e-3]",
       "[initial] midpoint: a fibre 1e+300 m from the origin"},
      {"orientation_deg = 90.0", "orientation_deg = 90.0\nmodal_amplitudes = [1.0, 0.0, 0.0]",
       "[initial] modal_amplitudes: an amplitude of 1 m on a fibre 0.003 m long"},
      {"type = \"simple-shear\"\nshear_rate = 100.0",
       "type = \"slot-channel\"\nmean_velocity = 1e10\ncache_file = \"\"",
       "[flow] mean_velocity: a flow speed of 1e+10 m/s: at most 1000 m/s"},
      {"type = \"simple-shear\"\nshear_rate = 100.0",
       "type = \"slot-channel\"\nslot_velocity_ratio = 1e300\ncache_file = \"\"",
       "slot_velocity_ratio 1e+300 makes the slot take"},
      {"type = \"simple-shear\"\nshear_rate = 100.0",
       "type = \"slot-channel\"\nreynolds = 1e300\ncache_file = \"\"",
       "slot channel: reynolds 1e+300: at most 10^4"},
      {"end_time = 0.01", "end_time = 0.01\nmax_step = 1e-300",
       "[integrator] max_step: 1e-300 s would need 1e+298 steps"},
      {"end_time = 0.01", "end_time = 0.01\ninitial_step = 1e-300",
       "[integrator] initial_step: must be 0 (automatic) or lie in"},
      {"type = \"simple-shear\"\nshear_rate = 100.0",
       "type = \"slot-channel\"\ncache_file = \"\"\n[contact]\nrule = \"continued\"\n"
       "impact_time = 1e-300",
       "[contact] impact_time: must be 0 (tau_n / 100) or lie in [tau_n / 10^4"},
  };
  for (const Absurd& a : cases) {
    // The impact time is a massive fibre's: give this one a density.
    std::string text = replace(valid_case, a.from, a.to);
    if (a.to.find("impact_time") != std::string::npos)
      text = replace(replace(text, "modes = 3", "modes = 3\ndensity = 1500.0"),
                     "midpoint = [0.0, 1.0e-3]", "midpoint = [-10.25e-3, 1.0e-3]");
    const std::string message = error_of(text);
    EXPECT_NE(message.find(a.expected), std::string::npos)
        << message << "\nexpected: " << a.expected;
  }
}

TEST(CaseFile, AFibreRelaxingFasterThanTheRunCanStepIsWarnedOf) {
  // The integrators' smallest step is 1e-13 of the run. Mode 3 of a 10 um
  // fibre of EI 4.9e-16 N m^2 in a liquid of 1e-6 Pa s relaxes in
  // zeta_n / (EI k_3^4) = 6.2e-15 s (docs/case-file.md#ranges): valid, but
  // likely to end in a step-size underflow, so said with the key's line.
  // A kraft fibre (tau_3 of a few microseconds in a 0.01 s run) is not.
  auto warnings_of = [](const std::string& text) {
    std::vector<std::string> warnings;
    const auto previous =
        set_warning_handler([&](const std::string& message) { warnings.push_back(message); });
    (void)read_case_text(text, "case.toml");
    set_warning_handler(previous);
    return warnings;
  };
  EXPECT_TRUE(warnings_of(valid_case).empty());
  const std::string fast =
      replace(replace(replace(valid_case, "length = 3.0e-3\ndiameter = 3.0e-5",
                              "length = 1.0e-5\ndiameter = 1.0e-7"),
                      "bending_stiffness = 1.0e-11", "bending_stiffness = 4.9e-16"),
              "[flow]", "[fluid]\nviscosity = 1.0e-6\n[flow]");
  const std::vector<std::string> warnings =
      warnings_of(replace(fast, "end_time = 0.01", "end_time = 1.0"));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("[fibre] bending_stiffness: the fibre relaxes in 6."),
            std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[0].find("(bending mode 3)"), std::string::npos) << warnings[0];
  // A run short enough to step through the relaxation is not warned of.
  EXPECT_TRUE(warnings_of(replace(fast, "end_time = 0.01", "end_time = 1.0e-5")).empty());
}

TEST(CaseFile, CentreOfCurvatureNeedsACurvedFibre) {
  std::string text = replace(valid_case, "arc_angle_deg = 30.0\n", "");
  text = replace(text, "midpoint = [0.0, 1.0e-3]", "centre_of_curvature = [0.0, 0.0]");
  text = replace(text, "orientation_deg = 90.0", "theta_deg = 0.0");
  EXPECT_NE(error_of(text).find("a straight fibre has no centre of curvature"), std::string::npos);
}

TEST(CaseFile, UnreadableFileIsAnInputError) {
  try {
    read_case_file("no/such/case.toml");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no/such/case.toml: case file not found"),
              std::string::npos);
  }
  EXPECT_THROW(read_case_file("."), InputError);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

class LastStates final : public IntegrationObserver {
 public:
  void at_output(double, const std::vector<double>& y, double) override { states.push_back(y); }
  std::vector<std::vector<double>> states;
};

std::vector<std::vector<double>> run_positions(const CaseDescription& c) {
  auto model = make_fibre_model(c);
  FibreDynamics dynamics(model, make_flow(c.flow));
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(initial_state(c));
  LastStates states;
  integrate(system, y, c.start_time, c.output.times, c.integrator, states);
  std::vector<std::vector<double>> positions;
  for (const auto& state : states.states) {
    const Eigen::VectorXd q = system.to_physical(state);
    std::vector<double> row;
    for (double s : {-1.5e-3, 0.0, 1.5e-3}) {
      const Vec2 r = model->point(q, s);
      row.push_back(r.x());
      row.push_back(r.y());
    }
    positions.push_back(row);
  }
  return positions;
}

TEST(CaseFile, CentreAndMidpointFormsOfOneCaseGiveTheSameTrajectory) {
  // The same 30 deg arc placed by centre of curvature (-r, 0), theta = -15
  // deg, and by midpoint (0, 0), orientation 90 deg, sheared for 10 ms: the
  // fibre's points agree to 1e-12 m all along (the placements differ only
  // by rounding in r cos(0)).
  std::string centre = replace(replace(valid_case, "midpoint = [0.0, 1.0e-3]",
                                       "centre_of_curvature = [-5.729577951308232e-3, 0.0]"),
                               "orientation_deg = 90.0", "theta_deg = -15.0");
  std::string midpoint = replace(valid_case, "midpoint = [0.0, 1.0e-3]", "midpoint = [0.0, 0.0]");
  const auto a = run_positions(read_case_text(centre, "centre.toml"));
  const auto b = run_positions(read_case_text(midpoint, "midpoint.toml"));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k)
    for (std::size_t j = 0; j < a[k].size(); ++j) EXPECT_NEAR(a[k][j], b[k][j], 1e-12);
  EXPECT_GT(std::abs(a.back()[0] - a.front()[0]), 1e-4);  // the fibre did move
}

}  // namespace
}  // namespace fibreflow
