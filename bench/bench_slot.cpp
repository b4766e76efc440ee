// Screen-slot benchmarks (docs/performance.md): the channel-and-slot flow
// solve at the default resolution, and one H_fcrit search with the flow
// already cached.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/integrate/integrator.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"

namespace {

using namespace fibreflow;

void BM_SlotFlowSolve(benchmark::State& state) {
  SlotChannelSpec spec;
  spec.reynolds = static_cast<double>(state.range(0));
  long unknowns = 0;
  for (auto _ : state) {
    const SlotChannelFlow flow = solve_slot_channel(spec);
    unknowns = flow.solution.unknowns;
    benchmark::DoNotOptimize(flow.slot_flux);
  }
  state.counters["unknowns"] = static_cast<double>(unknowns);
}
BENCHMARK(BM_SlotFlowSolve)->Arg(0)->Arg(100)->Unit(benchmark::kMillisecond)->Iterations(3);

// kraft, straight (examples/slot/kraft_straight.toml), first-contact rule,
// 12-height scan and bisection to 1 um; the flow read from its cache file.
void BM_CriticalHeightSearch(benchmark::State& state) {
  const std::filesystem::path case_file =
      std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "examples" / "slot" / "kraft_straight.toml";
  const CaseDescription c = read_case_file(case_file);
  make_flow(c.flow);  // solve and cache once, outside the timing
  std::size_t trials = 0;
  for (auto _ : state) {
    const CriticalHeight result = find_critical_height(c, 0.05e-3, 1.2e-3, 1e-6);
    trials = result.trials.size();
    benchmark::DoNotOptimize(result.critical_height);
  }
  state.counters["trials"] = static_cast<double>(trials);
}
BENCHMARK(BM_CriticalHeightSearch)->Unit(benchmark::kMillisecond)->Iterations(3);

// Issue 20's item 2: one first-contact slot trial of each thesis fibre
// (examples/slot/*.toml, from its own start), warm, set-up included (a
// population fibre's cost); the flow read from its cache file once. The
// target: under 0.5 ms of integration and about 100 accepted steps.
void BM_ThesisSlotTrial(benchmark::State& state) {
  static const char* const names[] = {"kraft_straight", "nylon_straight", "kraft_arc30",
                                      "nylon_arc30"};
  const char* name = names[state.range(0)];
  const std::filesystem::path case_file = std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "examples" /
                                          "slot" / (std::string(name) + ".toml");
  const Scenario scenario = make_scenario(read_case_file(case_file));
  TrialResult result;
  for (auto _ : state) {
    result = run_screening_trial(scenario);
    benchmark::DoNotOptimize(result.time);
  }
  state.counters["rhs"] = static_cast<double>(result.rhs_evaluations);
  state.counters["steps"] = static_cast<double>(result.accepted_steps);
  state.SetLabel(std::string(name) + ": " + to_string(result.outcome));
}
BENCHMARK(BM_ThesisSlotTrial)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

// The contact watch after every step, adding its time to `seconds` when
// given.
class WatchObserver final : public IntegrationObserver {
 public:
  WatchObserver(ContactWatch& watch, const FibreOdeSystem& system, double* seconds = nullptr)
      : watch_(watch), system_(system), seconds_(seconds) {}
  void at_output(double, const std::vector<double>& y, double) override {
    benchmark::DoNotOptimize(y.data());
  }
  bool locates_events() const override { return watch_.active(); }
  double locate_event(const StepInterpolant& step) override {
    if (!seconds_) return watch_.locate(step, system_);
    const auto start = std::chrono::steady_clock::now();
    const double hit = watch_.locate(step, system_);
    *seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return hit;
  }

 private:
  ContactWatch& watch_;
  const FibreOdeSystem& system_;
  double* seconds_;
};

// The same four fibres as `fibreflow run` integrates them (every wall
// watched, the run stopping at the first touch), warm and without
// outputs, with the contact watch's share of the time; and (range 4) the
// straight kraft fibre released 1e-9 m above the slotted wall, which
// slides along it to the end time: the case the watch's per-axis bounds
// keep to a few clearances a step.
void BM_ThesisSlotRun(benchmark::State& state) {
  static const char* const names[] = {"kraft_straight", "nylon_straight", "kraft_arc30",
                                      "nylon_arc30", "kraft_straight"};
  const bool along_the_wall = state.range(0) == 4;
  const char* name = names[state.range(0)];
  const std::filesystem::path case_file = std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "examples" /
                                          "slot" / (std::string(name) + ".toml");
  CaseDescription c = read_case_file(case_file);
  Scenario scenario = make_scenario(c);
  if (along_the_wall) scenario = scenario.with_start_height(0.5 * c.fibre.diameter + 1e-9);
  IntegrationStats stats;
  double watch_seconds = 0.0, total_seconds = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    FibreDynamics dynamics(scenario.model(), scenario.flow());
    dynamics.set_inertia(scenario.inertia());
    FibreOdeSystem system(dynamics);
    ContactWatch watch(c, scenario.model(), *scenario.flow(), scenario.walls(),
                       scenario.initial_state(), ContactRule::first_contact,
                       /*deciding_walls_only=*/false, scenario.backflow_length());
    watch.install(dynamics);
    std::vector<double> y = initial_ode_state(c, system, scenario.initial_state());
    WatchObserver observer(watch, system, &watch_seconds);
    stats = integrate(system, y, c.start_time, {c.end_time}, c.integrator, observer);
    benchmark::DoNotOptimize(y.data());
    total_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  state.counters["steps"] = static_cast<double>(stats.accepted_steps);
  state.counters["rhs"] = static_cast<double>(stats.rhs_evaluations);
  state.counters["watch_share"] = watch_seconds / total_seconds;
  state.SetLabel(std::string(name) + (along_the_wall ? " 1e-9 m above the wall" : ""));
}
BENCHMARK(BM_ThesisSlotRun)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

// The peer comparison's cases (bench/peer/cases/*.toml) in-process, as
// `fibreflow run` integrates them but warm and without writing files: the
// fibre, the flow (cached) and the contact watch made once; each iteration
// integrates the case with the watch locating contacts after every step.
// bench/peer/compare.py takes its C++ times from here (like SciPy's, the
// fastest of repeated calls in one process).

void peer_trajectory(benchmark::State& state, const std::string& case_name) {
  const std::filesystem::path case_file = std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "bench" /
                                          "peer" / "cases" / (case_name + ".toml");
  CaseDescription c = read_case_file(case_file);
  c.integrator.method = static_cast<IntegrationMethod>(state.range(0));
  const auto model = make_fibre_model(c);
  const FlowPtr flow = make_flow(c.flow);
  const Eigen::VectorXd q0 = initial_state(c);
  IntegrationStats stats;
  for (auto _ : state) {
    FibreDynamics dynamics(model, flow);
    ContactWatch watch(c, model, *flow, q0, c.contact.rule, false);
    watch.install(dynamics);
    FibreOdeSystem system(dynamics);
    std::vector<double> y = system.to_scaled(q0);
    WatchObserver observer(watch, system);
    stats = integrate(system, y, c.start_time, {c.end_time}, c.integrator, observer);
    benchmark::DoNotOptimize(y.data());
  }
  state.SetLabel(case_name + " " + to_string(c.integrator.method));
  state.counters["steps"] = static_cast<double>(stats.accepted_steps);
  state.counters["rhs"] = static_cast<double>(stats.rhs_evaluations);
  state.counters["jacobians"] = static_cast<double>(stats.jacobian_evaluations);
}

void BM_PeerShearTrajectory(benchmark::State& state) {
  peer_trajectory(state, "shear_curled_m3");
}
void BM_PeerSlotTrajectory(benchmark::State& state) {
  peer_trajectory(state, "slot_trajectory");
}
void BM_PeerLongShearTrajectory(benchmark::State& state) {
  peer_trajectory(state, "shear_long_m4");
}
void peer_methods(benchmark::internal::Benchmark* b) {
  for (auto method :
       {IntegrationMethod::cash_karp54, IntegrationMethod::dopri5, IntegrationMethod::rosenbrock4,
        IntegrationMethod::rodas4, IntegrationMethod::cvode_bdf, IntegrationMethod::ros4})
    b->Arg(static_cast<int>(method));
  b->Unit(benchmark::kMicrosecond);
}
BENCHMARK(BM_PeerShearTrajectory)->Apply(peer_methods);
BENCHMARK(BM_PeerSlotTrajectory)->Apply(peer_methods);
BENCHMARK(BM_PeerLongShearTrajectory)->Apply(peer_methods);

// One lookup in the gridded slot field (the cached default field):
// velocity alone, and velocity with its gradient, at 4096 points spread
// over the channel near the slot (cell search by bisection on each axis).
void BM_GriddedLookup(benchmark::State& state) {
  const bool with_gradient = state.range(0) != 0;
  const GriddedFlowField field =
      cached_slot_channel_field(SlotChannelSpec{}, std::filesystem::path(FIBREFLOW_SOURCE_DIR) /
                                                       "examples" / "slot" / "slot_flow.flow.vtk");
  std::vector<Vec2> points;
  for (int k = 0; k < 4096; ++k)
    points.emplace_back(-5e-3 + 10e-3 * ((k * 37) % 4096) / 4096.0,
                        0.05e-3 + 1.9e-3 * ((k * 91) % 4096) / 4096.0);
  std::size_t k = 0;
  for (auto _ : state) {
    const Vec2& x = points[k++ & 4095];
    if (with_gradient) {
      benchmark::DoNotOptimize(field.sample(x, 0.0));
    } else {
      benchmark::DoNotOptimize(field.velocity(x, 0.0));
    }
  }
  state.SetLabel(with_gradient ? "velocity + gradient" : "velocity");
}
BENCHMARK(BM_GriddedLookup)->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);

// The lookups of one right-hand side (one Jacobian): the 32 quadrature
// nodes of a 3.6 mm fibre lying across the slot, batched, each cell search
// starting from the previous node's cell. Reported per node.
void BM_GriddedFibreLookup(benchmark::State& state) {
  const bool with_gradient = state.range(0) != 0;
  const GriddedFlowField field =
      cached_slot_channel_field(SlotChannelSpec{}, std::filesystem::path(FIBREFLOW_SOURCE_DIR) /
                                                       "examples" / "slot" / "slot_flow.flow.vtk");
  const int nodes = 32;
  Eigen::Matrix2Xd points(2, nodes), velocity;
  Eigen::Matrix4Xd gradient;
  for (int k = 0; k < nodes; ++k) points.col(k) = Vec2(-1.8e-3 + 3.6e-3 * k / (nodes - 1), 0.4e-3);
  for (auto _ : state) {
    if (with_gradient) {
      field.samples(points, 0.0, velocity, gradient);
      benchmark::DoNotOptimize(gradient.data());
    } else {
      field.velocities(points, 0.0, velocity);
    }
    benchmark::DoNotOptimize(velocity.data());
  }
  state.SetItemsProcessed(state.iterations() * nodes);
  state.SetLabel(with_gradient ? "velocity + gradient, 32 nodes" : "velocity, 32 nodes");
}
BENCHMARK(BM_GriddedFibreLookup)->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);

}  // namespace
