// The rotor's pulse (docs/pulsation.md): the pulsating slot flow as the
// Stokes superposition of two steady fields, checked against what is known
// without it: a constant pulse is the steady field, the superposition at
// another slot velocity is the direct solve there, dU/dt is the time
// derivative of U, the foil pulse has the mean and peak it was given, and a
// tracer-like fibre moves by the integral of the local velocity.
#include <gtest/gtest.h>

#include <utility>

#include <cmath>
#include <fstream>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"
#include "fibreflow/screen/sweep.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

constexpr double pi = std::numbers::pi;

SlotChannelSpec coarse_spec(double ratio) {
  SlotChannelSpec spec;
  spec.fine_spacing = 0.05e-3;
  spec.coarse_spacing = 0.2e-3;
  spec.slot_velocity_ratio = ratio;
  spec.chamber_depth = spec.slot_width;
  return spec;
}

GriddedFlowField field_at(double ratio) {
  return slot_channel_field(coarse_spec(ratio), {}, GridInterpolation::bicubic);
}

// The two steady fields, solved once for all the tests.
struct Fields {
  GriddedFlowField steady = field_at(0.67);
  GriddedFlowField closed = field_at(0.0);
};
const Fields& fields() {
  static const Fields f;
  return f;
}

PulsedSlotFlow pulsed(const SlotPulse& pulse) {
  const SlotChannelSpec spec = coarse_spec(0.67);
  return PulsedSlotFlow(fields().steady, fields().closed, spec.mean_velocity,
                        spec.slot_velocity_ratio * spec.mean_velocity, pulse);
}

// Points over the fluid near the slot (channel and slot).
std::vector<Vec2> fluid_points(int count) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> x(-2e-3, 2e-3), y(-1.2e-3, 1.9e-3);
  std::vector<Vec2> points;
  while (static_cast<int>(points.size()) < count) {
    const Vec2 p(x(random), y(random));
    if (fields().steady.in_fluid(p)) points.push_back(p);
  }
  return points;
}

SlotPulse sinusoid(double period, double amplitude) {
  SlotPulse p;
  p.kind = SlotPulse::Kind::sinusoid;
  p.period = period;
  p.amplitude = amplitude;
  return p;
}

SlotPulse foil() {
  SlotPulse p;
  p.kind = SlotPulse::Kind::foil;
  p.period = 0.02;
  p.pulse_width = 0.004;
  p.peak_suction = 3.0;
  p.backflush_fraction = 0.6;
  p.phase = 0.3;
  return p;
}

SlotPulse table() {
  SlotPulse p;
  p.kind = SlotPulse::Kind::table;
  p.times = {0.0, 0.002, 0.005, 0.007, 0.01};
  p.ratios = {0.67, 1.2, -0.3, 0.5, 0.67};
  p.channel_velocities = {1.0, 1.1, 0.9, 1.0, 1.0};
  return p;
}

TEST(Pulse, AConstantPulseIsTheSteadyField) {
  // Amplitude 0: U = 0 F_0 + 1 F_1, the steady field itself, bitwise, and
  // so is its acceleration DU/Dt (dU/dt = 0, the convective term the
  // steady field's own).
  const PulsedSlotFlow flow = pulsed(sinusoid(0.01, 0.0));
  const std::vector<Vec2> points = fluid_points(500);
  Eigen::Matrix2Xd at(2, static_cast<Eigen::Index>(points.size()));
  for (std::size_t k = 0; k < points.size(); ++k) at.col(static_cast<Eigen::Index>(k)) = points[k];
  for (const double t : {0.0, 0.0037}) {
    for (const Vec2& p : points) {
      EXPECT_EQ(flow.velocity(p, t), fields().steady.velocity(p, t));
      const FlowSample a = flow.sample(p, t), b = fields().steady.sample(p, t);
      EXPECT_EQ(a.gradient, b.gradient);
    }
    Eigen::Matrix2Xd u1, a1, u2, a2;
    flow.accelerations(at, t, u1, a1);
    fields().steady.accelerations(at, t, u2, a2);
    EXPECT_EQ(u1, u2);
    EXPECT_EQ(a1, a2);
  }
}

TEST(Pulse, TheSuperpositionIsTheDirectSolveAtAnotherSlotVelocity) {
  // Stokes flow is linear in its boundary data: at the moment the
  // sinusoid's slot velocity is 1.3 U_c (amplitude 0.3 / 0.67 at a quarter
  // period) the superposed field is the steady field solved at U_s / U_c =
  // 1.3, to the solver's tolerance (its residual is 1e-10 of U_c's scale;
  // a linear solve, so in practice to rounding).
  const double amplitude = 1.3 / 0.67 - 1.0, period = 0.01;
  const PulsedSlotFlow flow = pulsed(sinusoid(period, amplitude));
  const GriddedFlowField direct = field_at(1.3);
  double worst = 0.0;
  for (const Vec2& p : fluid_points(2000))
    worst = std::max(worst, (flow.velocity(p, 0.25 * period) - direct.velocity(p, 0.0)).norm());
  EXPECT_LT(worst, 1e-11) << "m/s, with U_c = 1 m/s (measured 5.6e-14)";
  // And the closed slot at three quarters of a period of amplitude 1.
  const PulsedSlotFlow closing = pulsed(sinusoid(period, 1.0));
  worst = 0.0;
  for (const Vec2& p : fluid_points(2000))
    worst = std::max(
        worst, (closing.velocity(p, 0.75 * period) - fields().closed.velocity(p, 0.0)).norm());
  EXPECT_LT(worst, 1e-12);
}

TEST(Pulse, TheTimeDerivativeIsThatOfTheVelocity) {
  // dU/dt from the pulse's rates against central differences of U in t
  // (step 1e-7 of the period: truncation ~1e-14 relative, rounding ~1e-9).
  for (const SlotPulse& pulse : {sinusoid(0.01, 0.8), foil(), table()}) {
    const PulsedSlotFlow flow = pulsed(pulse);
    const double period = pulse.kind == SlotPulse::Kind::table ? 0.01 : pulse.period;
    const double h = 1e-7 * period;
    for (const Vec2& p : fluid_points(50)) {
      for (int k = 0; k < 40; ++k) {
        const double t = period * (k + 0.37) / 40.0;
        const Vec2 analytic = flow.time_derivative(p, t);
        const Vec2 differenced = (flow.velocity(p, t + h) - flow.velocity(p, t - h)) / (2 * h);
        const double scale = 1.0 / period;  // m/s^2: U_c = 1 m/s changes over a period
        EXPECT_LT((analytic - differenced).norm(), 1e-5 * scale)
            << to_string(pulse.kind) << " at t = " << t;
      }
    }
    // DU/Dt = dU/dt + (U . grad) U at a batch of points: the convective
    // term is that of the steady gridded field whose nodes hold U(t) =
    // a F_0 + b F_1 (the nodal differences are linear, so the quadratic
    // superposition of the nodal terms is that field's own, to rounding).
    const std::vector<Vec2> points = fluid_points(30);
    Eigen::Matrix2Xd at(2, static_cast<Eigen::Index>(points.size())), u, a, u_direct, a_direct;
    for (std::size_t k = 0; k < points.size(); ++k)
      at.col(static_cast<Eigen::Index>(k)) = points[k];
    const double t = 0.41 * period;
    flow.accelerations(at, t, u, a);
    const SlotPulse::State w = flow.weights(t);
    NodalField nodes = fields().steady.field();
    const NodalField& closed = fields().closed.field();
    nodes.u = (w.channel - w.slot) * closed.u + w.slot * nodes.u;
    nodes.v = (w.channel - w.slot) * closed.v + w.slot * nodes.v;
    const GriddedFlowField direct(nodes, "U(t)", GridInterpolation::bicubic);
    direct.accelerations(at, t, u_direct, a_direct);
    for (std::size_t k = 0; k < points.size(); ++k) {
      const auto column = static_cast<Eigen::Index>(k);
      const Vec2 expected = flow.time_derivative(points[k], t) + a_direct.col(column);
      EXPECT_LT((a.col(column) - expected).norm(), 1e-10 * (1.0 + expected.norm()));
      EXPECT_LT((u.col(column) - u_direct.col(column)).norm(), 1e-12);
    }
  }
}

TEST(Pulse, TheFoilPulseHasItsMeanPeakAndBackflush) {
  const SlotPulse p = foil();
  EXPECT_NEAR(p.mean_slot_factor(1.0, 0.67), 1.0, 1e-6);  // 4096-point sum of a C1 pulse
  double highest = -1e300, lowest = 1e300;
  for (int k = 0; k < 20000; ++k) {
    const double factor = p.at(p.period * k / 20000.0, 1.0, 0.67).slot / 0.67;
    highest = std::max(highest, factor);
    lowest = std::min(lowest, factor);
  }
  EXPECT_NEAR(highest, p.peak_suction, 1e-6);
  const double base = p.base_level(), height = p.peak_suction - base;
  EXPECT_NEAR(lowest, base - p.backflush_fraction * height, 1e-6);
  EXPECT_LT(lowest, 0.0) << "this pulse reverses the slot's flow";
  // The sinusoid's mean is its mean.
  EXPECT_NEAR(sinusoid(0.01, 0.8).mean_slot_factor(1.0, 0.67), 1.0, 1e-12);
}

TEST(Pulse, ATracerLikeFibreMovesByTheIntegralOfTheLocalVelocity) {
  // A short rigid fibre (2 um thick) 0.9 mm above the slotted wall, carried
  // over the slot for one period of a strong sinusoid: its centroid's
  // displacement against the tracer path dx/dt = U(x, t) from the same
  // point (RK4, 4000 steps a period). A rigid rod's centroid moves at the
  // mean of U over its length, U + O(L^2 grad^2 U): measured 2.4e-5 of the
  // 3.5 mm displacement at L = 40 um (1e-4 allowed), 4.0 times less at 20
  // um (more than 3 asked). Paths that pass closer to the slot (0.6 mm and
  // below) go by the dividing streamline, where a difference grows faster
  // than the displacement; the check stays above them.
  const double period = 0.004;
  auto flow = std::make_shared<PulsedSlotFlow>(pulsed(sinusoid(period, 0.9)));
  const testing::TracerCheck check = testing::tracer_like_fibres(flow, {-0.6e-3, 0.9e-3}, period);
  ASSERT_GT(check.tracer_move, 1e-3) << "the tracer moves over the period";
  const std::vector<double>& differences = check.differences;
  EXPECT_LT(differences[0], 1e-4);
  EXPECT_LT(differences[1], differences[0] / 3.0)
      << "L = 40 um: " << differences[0] << ", L = 20 um: " << differences[1];
}

std::string pulse_case(const std::string& pulse_table, double reynolds = 0.0) {
  return "[fibre]\nlength = 1e-3\ndiameter = 3e-5\nbending_stiffness = 1e-10\n"
         "[flow]\ntype = \"slot-channel\"\ncache_file = \"\"\nreynolds = " +
         std::to_string(reynolds) + "\n" + pulse_table +
         "[initial]\nmidpoint = [-5e-3, 0.5e-3]\n[integrator]\nend_time = 0.02\n";
}

TEST(Pulse, TheCaseFileRefusesAnUnusablePulse) {
  auto refused = [](const std::string& text, const std::string& words) {
    try {
      read_case_text(text, "pulse.toml");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find("pulse.toml:"), std::string::npos) << message;
      EXPECT_NE(message.find(words), std::string::npos) << message;
    }
  };
  refused(pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = -1\namplitude = 0.5\n"),
          "period");
  refused(pulse_case("[flow.pulse]\nkind = \"foil\"\nperiod = 0.01\npulse_width = 0.02\n"
                     "peak_suction = 2\n"),
          "pulse_width");
  refused(pulse_case("[flow.pulse]\nkind = \"table\"\ntimes = [0, 0.001, 0.002]\n"
                     "slot_velocity_ratios = [0.5, 0.8, 0.6]\nmean_velocities = [1, 1, 1]\n"),
          "repeat the first");
  // The settings of the pulse solved in time: only at reynolds > 0, in range.
  refused(pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitude = 0.5\n"
                     "steps_per_period = 32\n"),
          "reynolds > 0");
  refused(pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitude = 0.5\n"
                     "steps_per_period = 4\n",
                     10.0),
          "steps_per_period");
  refused(pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitude = 0.5\n"
                     "periodicity = 0.5\n",
                     10.0),
          "periodicity");
  const CaseDescription unsteady = read_case_text(
      pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitude = 0.5\n"
                 "convection = false\nsteps_per_period = 40\n",
                 10.0),
      "pulse.toml");
  EXPECT_FALSE(unsteady.flow.as<SlotChannelFlowSpec>()->unsteady.convection);
  EXPECT_EQ(unsteady.flow.as<SlotChannelFlowSpec>()->unsteady.steps_per_period, 40);
  refused(pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitud = 0.5\n"),
          "amplitude");
  // Accepted, with the pulse in the description.
  const CaseDescription c = read_case_text(
      pulse_case("[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\namplitude = 0.5\n"),
      "pulse.toml");
  EXPECT_EQ(c.flow.as<SlotChannelFlowSpec>()->pulse.kind, SlotPulse::Kind::sinusoid);
  EXPECT_DOUBLE_EQ(c.flow.as<SlotChannelFlowSpec>()->pulse.amplitude, 0.5);
  // In a pulse the heights that enter need not form one interval:
  // H_fcrit's search scans 48 heights unless told otherwise, 12 in steady
  // flow (docs/pulsation.md).
  EXPECT_EQ(default_scan_points(c), 48);
  EXPECT_EQ(default_scan_points(read_case_text(pulse_case(""), "steady.toml")), 12);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

// The kraft fibre (3.6 mm, straight) under the continued rule: in steady
// flow it slides over the downstream edge and passes; in the foil pulse
// the suction lobe (3 times the mean slot velocity) pulls it onto the edge,
// where it is held across it (measured 19.5 ms, over the 7.2 ms, a tenth
// of staple_time, that counts as stapling) until the backflush lifts it
// off and the channel carries it on: cleared at 77 ms, not entered (in
// steady flow it passes at 61 ms).
TEST(Pulse, AFibreStapledByTheSuctionIsClearedByTheBackflush) {
  const std::string fibre_and_flow =
      "[fibre]\nlength = 3.6e-3\ndiameter = 3e-5\nbending_stiffness = 4.4e-12\nmodes = 3\n"
      "[flow]\ntype = \"slot-channel\"\ncache_file = \"\"\nfine_spacing = 0.05e-3\n"
      "coarse_spacing = 0.2e-3\n";
  const std::string rest =
      "[initial]\nmidpoint = [-4e-3, 0.4e-3]\n[integrator]\nend_time = 0.1\n"
      "[contact]\nrule = \"continued\"\n";
  const std::string pulse =
      "[flow.pulse]\nkind = \"foil\"\nperiod = 0.02\npulse_width = 0.004\npeak_suction = 3.0\n"
      "backflush_fraction = 0.6\nphase_deg = 90\n";
  const TrialResult in_steady =
      run_screening_trial(make_scenario(read_case_text(fibre_and_flow + rest, "steady.toml")));
  EXPECT_EQ(to_string(in_steady.outcome), "passes");
  const TrialResult in_pulse = run_screening_trial(
      make_scenario(read_case_text(fibre_and_flow + pulse + rest, "stapled.toml")));
  EXPECT_EQ(to_string(in_pulse.outcome), "cleared");
  EXPECT_FALSE(enters_slot(in_pulse.outcome));
  EXPECT_GE(in_pulse.backflush_releases, 1);
  EXPECT_GE(in_pulse.released_hold_time, 7.2e-3);  // 2 L / U_c at least
  EXPECT_EQ(in_steady.backflush_releases, 0);
  EXPECT_GT(in_pulse.time, in_steady.time);
}

TEST(Pulse, BothModelsBothRulesAndInertiaRunInAPulseAsInSteadyFlow) {
  // The same trial in the steady field and in a pulse of amplitude 0 (the
  // steady field to rounding, dU/dt = 0) must decide alike at the same time
  // for each model, rule and inertia: every path that reads the flow (the
  // drag, the contact forces, the inertial terms' DU/Dt) takes the pulsed
  // field as it takes the steady one. Then in the foil pulse every one of
  // them runs to a decision (none fails or runs out of time).
  struct Combination {
    const char* fibre;
    ContactRule rule;
  };
  const std::string common = "diameter = 3e-5\nbending_stiffness = 1e-11\nlength = 0.4e-3\n";
  const Combination combinations[] = {
      {"", ContactRule::first_contact},
      {"model = \"rod\"\nsegments = 8\n", ContactRule::continued},
      {"density = 1500\n", ContactRule::continued},
      {"model = \"rod\"\nsegments = 8\ndensity = 1500\n", ContactRule::first_contact},
  };
  const FlowPtr steady = std::make_shared<GriddedFlowField>(fields().steady);
  const FlowPtr constant = std::make_shared<PulsedSlotFlow>(pulsed(sinusoid(0.01, 0.0)));
  const FlowPtr foil_pulse = std::make_shared<PulsedSlotFlow>(pulsed(foil()));
  for (const Combination& k : combinations) {
    const std::string text = "[fibre]\n" + common + k.fibre +
                             "[flow]\ntype = \"slot-channel\"\ncache_file = \"\"\n"
                             "fine_spacing = 0.05e-3\ncoarse_spacing = 0.2e-3\n"
                             "chamber_depth = 0.5e-3\n"
                             "[initial]\nmidpoint = [-3e-3, 0.15e-3]\n[integrator]\nend_time = "
                             "0.05\n";
    const CaseDescription c = read_case_text(text, "combination.toml");
    SCOPED_TRACE(to_string(c.fibre.model()) + " " + to_string(k.rule) +
                 (c.fibre.mass_per_length > 0.0 ? " with inertia" : ""));
    const TrialResult a = run_screening_trial(Scenario(c, steady), k.rule);
    const TrialResult b = run_screening_trial(Scenario(c, constant), k.rule);
    EXPECT_EQ(to_string(a.outcome), to_string(b.outcome));
    EXPECT_NE(a.outcome, ContactOutcome::out_of_time);
    EXPECT_NEAR(a.time, b.time, 1e-9 * a.time);
    const TrialResult f = run_screening_trial(Scenario(c, foil_pulse), k.rule);
    EXPECT_NE(f.outcome, ContactOutcome::out_of_time) << to_string(f.outcome);
    EXPECT_NE(f.outcome, ContactOutcome::stalled);
  }
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

// The developed inflow u = 6 U_c eta (1 - eta) carries U_c H (3 eta^2 -
// 2 eta^3) below eta = y / H: the exit layer of an intake q is the root.
double developed_exit_layer(double intake_over_channel_flux) {
  if (!(intake_over_channel_flux > 0.0)) return 0.0;
  double low = 0.0, high = 1.0;
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (low + high);
    (3 * mid * mid - 2 * mid * mid * mid < intake_over_channel_flux ? low : high) = mid;
  }
  return 0.5 * (low + high);
}

TEST(Pulse, TheExitLayerFollowsTheSlotsIntakeThroughThePeriod) {
  // Both fields carry the developed inflow at the inlet, scaled by U_c(t);
  // the slot takes in U_s(t) W. So H_EL(t) is the developed profile's
  // exit layer of U_s(t) W / (U_c(t) H), and 0 during a backflush.
  const SlotChannelSpec spec = coarse_spec(0.67);
  const double H = spec.channel_height, W = spec.slot_width;
  const double steady = exit_layer_height(fields().steady, spec, 0.0);
  // The steady field against the prescribed intake 0.67 W U_c: within 1 %
  // of H, the interpolated nodal field's intake across the entrance being
  // 4 % below the solver's flux on this 0.05 mm grid (its edge cells).
  EXPECT_NEAR(steady, H * developed_exit_layer(0.67 * W / H), 1e-2 * H);
  // Through the period against the same scaling of the field's own steady
  // intake q1 (so that only the pulse is tested): to 5e-3 H, the inlet
  // column's trapezoid sums on its 0.2 mm cells (h = H / 10: the parabola's
  // cumulative flux off by up to (h/H)^2 eta / 2 of U_c H, 3e-3 H in
  // height at eta = 0.45).
  const double eta = steady / H, q1 = 3 * eta * eta - 2 * eta * eta * eta;
  for (const SlotPulse& pulse : {sinusoid(0.01, 0.8), foil()}) {
    const PulsedSlotFlow flow = pulsed(pulse);
    double analytic_mean = 0.0;
    int backflush = 0;
    const int phases = 64;
    for (int k = 0; k < phases; ++k) {
      const double t = flow.period() * (k + 0.5) / phases;
      const SlotPulse::State w = pulse.at(t, spec.mean_velocity, 0.67 * spec.mean_velocity);
      const double ratio =
          (w.slot / (0.67 * spec.mean_velocity)) / (w.channel / spec.mean_velocity);
      const double expected = H * developed_exit_layer(q1 * ratio);
      if (w.slot < 0.0) ++backflush;
      EXPECT_NEAR(exit_layer_height(flow, spec, t), expected, 5e-3 * H)
          << to_string(pulse.kind) << " at t = " << t;
      analytic_mean += expected / phases;
    }
    if (pulse.kind == SlotPulse::Kind::foil) {
      EXPECT_GT(backflush, 0);
    }
    const ExitLayer layer = pulse_exit_layer(flow, spec, phases);
    EXPECT_NEAR(layer.mean, analytic_mean, 5e-3 * H) << to_string(pulse.kind);
    EXPECT_EQ(layer.steady, steady);
    EXPECT_LE(layer.least, layer.mean);
    EXPECT_GE(layer.largest, layer.mean);
    RecordProperty(to_string(pulse.kind) + "_mean_over_steady",
                   std::to_string(layer.mean / layer.steady));
  }
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(Pulse, ASweepVariesThePulsesKeys) {
  // [sweep.values] reaches keys at any depth: flow.pulse.period and
  // flow.pulse.amplitude make 2 x 2 points, each read as a case (a bad
  // value refused with its line before any work), sweep.csv naming them.
  const std::string base =
      "[fibre]\nlength = 1e-3\ndiameter = 3e-5\nbending_stiffness = 1e-10\n"
      "[flow]\ntype = \"slot-channel\"\ncache_file = \"\"\nfine_spacing = 0.05e-3\n"
      "coarse_spacing = 0.2e-3\n[flow.pulse]\nkind = \"sinusoid\"\nperiod = 0.01\n"
      "amplitude = 0.5\n[initial]\nmidpoint = [-4e-3, 0.3e-3]\n[integrator]\nend_time = 0.02\n"
      "[sweep]\n[sweep.values]\n";
  const CaseDescription c =
      read_case_text(base + "flow.pulse.period = [0.01, 0.02]\nflow.pulse.amplitude = [0.2, 0.8]\n",
                     "pulse_sweep.toml");
  EXPECT_EQ(check_sweep(c), 4);
  const CaseDescription bad =
      read_case_text(base + "flow.pulse.period = [0.01, -0.02]\n", "bad_sweep.toml");
  try {
    check_sweep(bad);
    FAIL() << "a negative period was swept";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("period"), std::string::npos) << error.what();
  }
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / "fibreflow-pulse-sweep";
  std::filesystem::remove_all(folder);
  SweepOptions options;
  options.threads = 2;
  const SweepReport report = run_sweep(c, folder, options, nullptr);
  EXPECT_EQ(report.status, "completed");
  std::ifstream csv(folder / "sweep.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("index,flow.pulse.amplitude,flow.pulse.period,", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) rows += !line.empty();
  EXPECT_EQ(rows, 4);
  std::filesystem::remove_all(folder);
}

TEST(Sweep, FibreLengthsOverASlotShareOneFlowWithAChamberForTheLongest) {
  // The accept chamber's default depth follows the fibre (L + W): a sweep
  // over lengths makes one field, deep enough for the longest, not one per
  // length (10^3 lengths would hold 10^3 fields). A swept flow setting
  // still makes a field per value.
  const std::string base =
      "[fibre]\nlength = 1e-3\ndiameter = 3e-5\nbending_stiffness = 4.4e-12\nmodes = 0\n"
      "[flow]\ntype = \"slot-channel\"\nfine_spacing = 0.05e-3\ncoarse_spacing = 0.2e-3\n"
      "cache_file = \"\"\n[initial]\nmidpoint = [-4e-3, 0.3e-3]\n[integrator]\n"
      "end_time = 0.002\n[sweep]\n[sweep.values]\n";
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / "fibreflow-length-sweep";
  for (const auto& [values, flows] :
       {std::pair<std::string, int>{"fibre.length = [0.5e-3, 1e-3, 2e-3]\n", 1},
        std::pair<std::string, int>{"flow.slot_velocity_ratio = [0.5, 1.0]\n", 2}}) {
    std::filesystem::remove_all(folder);
    const CaseDescription c = read_case_text(base + values, "length_sweep.toml");
    SweepOptions options;
    options.threads = 2;
    const SweepReport report = run_sweep(c, folder, options, nullptr);
    EXPECT_EQ(report.status, "completed") << values;
    EXPECT_EQ(report.flows, flows) << values;
  }
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace fibreflow
