// The typed scenario (screen/scenario.hpp): a changed fibre is the case
// that describes it, and a population draws fibres of any rest shape by
// changing the scenario's fibre.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"

namespace fibreflow {
namespace {

// A coarse Stokes slot channel, cached nowhere; FIBRE is replaced.
std::string slot_case(const std::string& fibre, const std::string& more = "") {
  return "[fibre]\n" + fibre +
         R"([flow]
type = "slot-channel"
fine_spacing = 0.05e-3
coarse_spacing = 0.2e-3
cache_file = ""
[initial]
midpoint = [-6.0e-3, 0.4e-3]
[integrator]
end_time = 0.05
)" + more;
}

TEST(Scenario, AChangedFibreIsTheCaseThatDescribesIt) {
  // set_fibre derives what the reader derives from [fibre]: the case with
  // fibre A changed to fibre B must equal the case read with fibre B, to
  // the last bit (the same formulas on the same numbers), and so must a
  // trial of it.
  const std::string a =
      "length = 2.0e-3\ndiameter = 3.0e-5\nbending_stiffness = 4.4e-12\n"
      "arc_angle_deg = 20\ndensity = 1500\n";
  const std::string b =
      "length = 1.2e-3\ndiameter = 2.0e-5\nbending_stiffness = 1.0e-12\n"
      "arc_angle_deg = 45\ndensity = 1500\n";
  const CaseDescription case_a = read_case_text(slot_case(a), "a.toml");
  const CaseDescription case_b = read_case_text(slot_case(b), "b.toml");
  const Scenario scenario_a(case_a);
  const Scenario changed = scenario_a.with_fibre(case_b.fibre);
  const CaseDescription& c = changed.description();
  EXPECT_EQ(c.fluid.coefficients.normal, case_b.fluid.coefficients.normal);
  EXPECT_EQ(c.fluid.coefficients.tangential, case_b.fluid.coefficients.tangential);
  EXPECT_EQ(c.fibre.curvature, case_b.fibre.curvature);
  EXPECT_EQ(c.fibre.mass_per_length, case_b.fibre.mass_per_length);
  EXPECT_EQ(changed.inertia().mass_per_length, fibre_inertia(case_b).mass_per_length);
  EXPECT_EQ(changed.model()->length(), 1.2e-3);
  // The flow is shared, not made again.
  EXPECT_EQ(changed.flow().get(), scenario_a.flow().get());
  const Scenario scenario_b(case_b, scenario_a.flow());
  const TrialResult t1 = run_screening_trial(changed), t2 = run_screening_trial(scenario_b);
  EXPECT_EQ(to_string(t1.outcome), to_string(t2.outcome));
  EXPECT_EQ(t1.time, t2.time);
  EXPECT_EQ(t1.rhs_evaluations, t2.rhs_evaluations);
}

TEST(Scenario, AnUnusableFibreIsAnInputErrorNamingTheQuantity) {
  const Scenario scenario(read_case_text(slot_case("length = 2.0e-3\ndiameter = 3.0e-5\n"
                                                   "bending_stiffness = 4.4e-12\n"),
                                         "a.toml"));
  FibreSpec fibre = scenario.description().fibre;
  fibre.diameter = 3.0e-3;  // thicker than long
  try {
    (void)scenario.with_fibre(fibre);
    FAIL() << "a fibre thicker than long was taken";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("[fibre] diameter"), std::string::npos)
        << error.what();
  }
  fibre = scenario.description().fibre;
  fibre.curvature = 4.0 / fibre.length;  // 229 degrees of arc
  EXPECT_THROW((void)scenario.with_fibre(fibre), InputError);
  // A mass per length given and a thinner fibre drawn: the density it
  // implies is in the reader's range or refused (found by a probe: 3.8e5
  // kg/m^3 ran). 1e-6 kg/m at d = 30 um is 1415 kg/m^3; at 1.8 um, 3.9e5.
  fibre = scenario.description().fibre;
  fibre.mass_per_length = 1e-6;
  EXPECT_NO_THROW((void)scenario.with_fibre(fibre));
  fibre.diameter = 1.8e-6;
  fibre.bending_stiffness = 1e-18;  // a modulus in range at this diameter
  try {
    (void)scenario.with_fibre(fibre);
    FAIL() << "a density of 3.9e5 kg/m^3 was taken";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what())
                  .find("[fibre] mass_per_length = 1e-06: at d = 1.8e-06 m "
                        "means a density of 3.93e+05 kg/m^3"),
              std::string::npos)
        << error.what();
  }
}

TEST(Scenario, APopulationOfKinkedRodsKeepsTheKinkAtEveryLength) {
  // A rod with one 60-degree kink at its middle joint: two straight halves,
  // end to end L cos(30 deg) apart, curl index 1 / cos(30 deg) - 1 at any
  // length (exact: the kink lies on a joint). Drawn lengths keep the kink;
  // with arc_angle_deg given the fibres are arcs instead.
  const std::string rod =
      "model = \"rod\"\nsegments = 16\nlength = 2.0e-3\ndiameter = 3.0e-5\n"
      "bending_stiffness = 4.4e-12\nkink_positions = [0.0]\n"
      "kink_angles_deg = [60.0]\n";
  const std::string lengths =
      "[population]\ncount = 20\nlength = { distribution = \"uniform\", min = 1.0e-3, "
      "max = 2.5e-3 }\n";
  const CaseDescription kinked = read_case_text(slot_case(rod, lengths), "kinked.toml");
  const Population population(kinked, read_population_spec(kinked));
  const double expected = 1.0 / std::cos(std::numbers::pi / 6.0) - 1.0;
  for (long i = 0; i < 20; ++i) {
    FibreDraw draw;
    const Scenario fibre = population.fibre_case(i, draw);
    EXPECT_EQ(fibre.description().fibre.rod()->rest_shape.kinks.size(), 1u);
    EXPECT_NEAR(fibre.model()->length(), draw.length, 1e-18);
    EXPECT_NEAR(draw.curl_index, expected, 1e-12) << "fibre " << i;
  }
  // A fibre of it runs to a decision.
  EXPECT_EQ(population.run_fibre(0).find("invalid-draw"), std::string::npos);

  const CaseDescription as_arcs =
      read_case_text(slot_case(rod, lengths + "arc_angle_deg = { value = 40.0 }\n"), "arcs.toml");
  const Population arcs(as_arcs, read_population_spec(as_arcs));
  FibreDraw draw;
  const Scenario fibre = arcs.fibre_case(3, draw);
  EXPECT_TRUE(fibre.description().fibre.rod()->rest_shape.kinks.empty());
  EXPECT_NEAR(draw.curl_index, curl_index_of_arc(40.0 * std::numbers::pi / 180.0), 1e-12);
}

}  // namespace
}  // namespace fibreflow
