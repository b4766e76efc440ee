// The rotor's pulse solved in time (docs/pulsation.md#unsteady): the
// time-periodic slot flow at a finite Reynolds number against what is known
// without it. At small Reynolds number it is the Stokes superposition; in
// unsteady Stokes flow (linear) its period mean is the steady field of the
// mean data exactly, and its departure from the quasi-steady superposition
// grows with the pulse's frequency; data constant in time give the steady
// Navier-Stokes field.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/periodic_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

SlotChannelSpec coarse(double reynolds) {
  SlotChannelSpec spec;
  spec.fine_spacing = 0.05e-3;
  spec.coarse_spacing = 0.2e-3;
  spec.reynolds = reynolds;
  return spec;
}

SlotPulse sinusoid(double period, double amplitude) {
  SlotPulse pulse;
  pulse.kind = SlotPulse::Kind::sinusoid;
  pulse.period = period;
  pulse.amplitude = amplitude;
  return pulse;
}

/// The two steady Stokes fields of the superposition (reynolds = 0): at
/// the means, and with the slot closed.
struct StokesFields {
  SlotChannelSpec spec;
  GriddedFlowField steady, closed;
};
StokesFields stokes_fields(SlotChannelSpec spec) {
  spec.reynolds = 0.0;
  SlotChannelSpec closed = spec;
  closed.slot_velocity_ratio = 0.0;
  return {spec, GriddedFlowField(solve_slot_channel(spec).field),
          GriddedFlowField(solve_slot_channel(closed).field)};
}
/// The Stokes superposition of a pulse.
PulsedSlotFlow superposition(const StokesFields& f, const SlotPulse& pulse) {
  return PulsedSlotFlow(f.steady, f.closed, f.spec.mean_velocity,
                        f.spec.slot_velocity_ratio * f.spec.mean_velocity, pulse);
}

SnapshotFlowField solved(const SlotChannelSpec& spec, const SlotPulse& pulse, int steps,
                         bool convection) {
  UnsteadySlotSettings settings;
  settings.steps_per_period = steps;
  settings.convection = convection;
  UnsteadySlotFlow flow = solve_slot_channel_pulse(spec, pulse, settings);
  EXPECT_LE(flow.periodicity, settings.periodicity);
  return SnapshotFlowField(std::move(flow.snapshots), flow.period, flow.period_start,
                           GriddedFlowField(solve_slot_channel(spec).field), "solved");
}

/// max |a - b| / max |b| over points about the slot and `phases` phases
/// (k + offset) / phases of the period.
double largest_difference(const FlowField& a, const FlowField& b, double period, int phases = 16,
                          double offset = 0.25) {
  double difference = 0.0, size = 0.0;
  for (int k = 0; k < phases; ++k) {
    const double t = period * (k + offset) / phases;
    for (const double x : {-1.0e-3, -0.2e-3, 0.0, 0.2e-3, 1.0e-3})
      for (const double y : {-0.5e-3, -0.1e-3, 0.1e-3, 0.3e-3, 1.0e-3}) {
        const Vec2 ub = b.velocity({x, y}, t);
        difference = std::max(difference, (a.velocity({x, y}, t) - ub).norm());
        size = std::max(size, ub.norm());
      }
  }
  return difference / size;
}

TEST(UnsteadyPulse, TendsToTheStokesSuperpositionAsTheReynoldsNumberFalls) {
  // A slow sinusoid (1 s, amplitude 0.5): the Navier-Stokes flow departs
  // from the quasi-steady Stokes superposition by convection and inertia,
  // both O(Re): under 1e-3 of the largest speed at Re = 0.1, and 3 to 5
  // times that at Re = 0.4 (linear: 4). Compared at the 8 snapshots'
  // phases, where no interpolation in time enters.
  const SlotPulse pulse = sinusoid(1.0, 0.5);
  const PulsedSlotFlow stokes = superposition(stokes_fields(coarse(0.0)), pulse);
  const double small = largest_difference(solved(coarse(0.1), pulse, 8, true), stokes, 1.0, 8, 0.0);
  const double larger =
      largest_difference(solved(coarse(0.4), pulse, 8, true), stokes, 1.0, 8, 0.0);
  RecordProperty("difference_re_0.1", std::to_string(small));
  RecordProperty("difference_re_0.4", std::to_string(larger));
  EXPECT_LT(small, 1e-3);
  EXPECT_GT(larger / small, 3.0);
  EXPECT_LT(larger / small, 5.0);
}

TEST(UnsteadyPulse, UnsteadyStokesFlowHasTheSteadyFieldAsItsMean) {
  // Without convection the equations are linear and the periodic BDF2
  // sequence's differences sum to zero over the period, so the snapshots'
  // mean is the steady Stokes field of the mean data (the superposition's
  // mean), here to 1e-6 of the mean speed (what is left of the start-up:
  // consecutive periods agree to 1e-5); the unsteadiness is all in the
  // oscillating part, which lags the quasi-steady one more at a higher
  // frequency (Re = 100: 5 Hz and 50 Hz, Womersley numbers omega W^2 / nu
  // 0.4 and 3.9): under 1 % of the largest speed at 5 Hz, and at least 3
  // times as far at 50 Hz.
  const SlotChannelSpec spec = coarse(100.0);
  const SnapshotFlowField slow = solved(spec, sinusoid(0.2, 0.5), 32, false);
  const SnapshotFlowField fast = solved(spec, sinusoid(0.02, 0.5), 32, false);
  const StokesFields stokes = stokes_fields(spec);
  const GriddedFlowField& steady = stokes.steady;
  double mean_difference = 0.0;
  for (const double x : {-1.0e-3, 0.0, 0.1e-3, 1.0e-3})
    for (const double y : {-0.5e-3, 0.05e-3, 0.5e-3})
      mean_difference = std::max(
          mean_difference, (fast.mean_velocity({x, y}) - steady.velocity({x, y}, 0.0)).norm());
  EXPECT_LT(mean_difference, 1e-6);
  const double slow_lag = largest_difference(slow, superposition(stokes, sinusoid(0.2, 0.5)), 0.2);
  const double fast_lag =
      largest_difference(fast, superposition(stokes, sinusoid(0.02, 0.5)), 0.02);
  RecordProperty("lag_5Hz", std::to_string(slow_lag));
  RecordProperty("lag_50Hz", std::to_string(fast_lag));
  EXPECT_LT(slow_lag, 0.01);
  EXPECT_GT(fast_lag, 3.0 * slow_lag);
}

TEST(UnsteadyPulse, DataConstantInTimeGiveTheSteadyNavierStokesField) {
  // A sinusoid of amplitude 0 solved in time at Re = 20 repeats from its
  // steady start: every snapshot is the steady solve's field to 1e-9 m/s.
  const SlotChannelSpec spec = coarse(20.0);
  UnsteadySlotSettings settings;
  settings.steps_per_period = 8;
  const UnsteadySlotFlow flow = solve_slot_channel_pulse(spec, sinusoid(0.01, 0.0), settings);
  const NodalField steady = solve_slot_channel(spec).field;
  EXPECT_EQ(flow.periods, 2);
  for (const NodalField& snapshot : flow.snapshots) {
    EXPECT_LT((snapshot.u - steady.u).abs().maxCoeff(), 1e-9);
    EXPECT_LT((snapshot.v - steady.v).abs().maxCoeff(), 1e-9);
  }
  EXPECT_THROW(solve_slot_channel_pulse(coarse(0.0), sinusoid(0.01, 0.5), settings), InputError);
}

TEST(UnsteadyPulse, ATracerLikeFibreMovesByTheIntegralOfTheLocalVelocity) {
  // The snapshot field interpolated in time and space is smooth enough for
  // the fibre's equations: short rigid fibres carried for one period of a
  // strong sinusoid (4 ms, amplitude 0.9) at Re = 5 move as the tracer
  // path from their centroid, to 1e-4 of its displacement at L = 40 um and
  // 3 times closer at 20 um (O(L^2)), as in the superposition's check.
  const double period = 0.004;
  const auto flow =
      std::make_shared<SnapshotFlowField>(solved(coarse(5.0), sinusoid(period, 0.9), 16, true));
  const testing::TracerCheck check = testing::tracer_like_fibres(flow, {-0.6e-3, 0.9e-3}, period);
  ASSERT_GT(check.tracer_move, 1e-3) << "the tracer moves over the period";
  RecordProperty("difference_40um", std::to_string(check.differences[0]));
  RecordProperty("difference_20um", std::to_string(check.differences[1]));
  EXPECT_LT(check.differences[0], 1e-4);
  EXPECT_LT(check.differences[1], check.differences[0] / 3.0);
}

TEST(UnsteadyPulse, ACaseAtFiniteReynoldsNumberRunsInTheSolvedPulse) {
  // The case file's route: [flow] reynolds > 0 with [flow.pulse] makes the
  // snapshot field, and a fibre's trial runs to a decision in it (a 1 mm
  // fibre released 1.2 mm before the slot, a foil pulse of 200 Hz at Re = 5).
  const std::string text =
      "[fibre]\nlength = 1e-3\ndiameter = 3e-5\nbending_stiffness = 1e-10\n"
      "[flow]\ntype = \"slot-channel\"\ncache_file = \"\"\nreynolds = 5\n"
      "fine_spacing = 0.05e-3\ncoarse_spacing = 0.2e-3\n"
      "[flow.pulse]\nkind = \"foil\"\nperiod = 0.005\npulse_width = 0.002\npeak_suction = 2.5\n"
      "backflush_fraction = 0.5\nsteps_per_period = 8\n"
      "[initial]\nmidpoint = [-1.2e-3, 0.15e-3]\n[integrator]\nend_time = 0.02\n";
  const Scenario scenario(read_case_text(text, "unsteady.toml"));
  const auto* periodic = dynamic_cast<const SnapshotFlowField*>(scenario.flow().get());
  ASSERT_NE(periodic, nullptr);
  EXPECT_EQ(periodic->snapshots().size(), 8u);
  EXPECT_DOUBLE_EQ(periodic->period(), 0.005);
  const TrialResult trial = run_screening_trial(scenario);
  EXPECT_NE(trial.outcome, ContactOutcome::out_of_time);
}

}  // namespace
}  // namespace fibreflow
