// The rod model's cost beside the modal model's (docs/performance.md, "Rod
// model"): one right-hand side and one analytic Jacobian in the slot flow,
// and one whole slot trajectory at the same tolerance, for the modal model
// (m = 3, the examples' choice) and the rod at N = 32 and 64.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/screening.hpp"

namespace {

using namespace fibreflow;

// examples/slot/kraft_arc30.toml as the modal model (segments = 0) or the
// rod with that many segments, its midpoint 0.7 mm above the slotted wall
// (it passes the slot: a whole trajectory to the downstream wall).
CaseDescription kraft_arc(int segments) {
  CaseDescription c = read_case_file(std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "examples" /
                                     "slot" / "kraft_arc30.toml");
  if (segments > 0) {
    RodFibreSpec rod;
    rod.segments = segments;
    c.fibre.model_spec = rod;
  }
  c.initial.placement(1) = 0.7e-3;
  return c;
}

void BM_RodRightHandSide(benchmark::State& state) {
  const CaseDescription c = kraft_arc(static_cast<int>(state.range(0)));
  auto model = make_fibre_model(c);
  FibreDynamics dynamics(model, make_flow(c.flow));
  const Eigen::VectorXd q = initial_state(c, *model);
  Eigen::VectorXd qdot(model->dof());
  for (auto _ : state) {
    dynamics.velocity(q, 0.0, qdot);
    benchmark::DoNotOptimize(qdot.data());
  }
}
BENCHMARK(BM_RodRightHandSide)->Arg(0)->Arg(32)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_RodJacobian(benchmark::State& state) {
  const CaseDescription c = kraft_arc(static_cast<int>(state.range(0)));
  auto model = make_fibre_model(c);
  FibreDynamics dynamics(model, make_flow(c.flow));
  const Eigen::VectorXd q = initial_state(c, *model);
  Eigen::MatrixXd jacobian;
  for (auto _ : state) {
    // A new time each call, so the velocity is assembled again (as in a step).
    dynamics.velocity_jacobian(q, 0.0, jacobian);
    Eigen::VectorXd qdot;
    dynamics.velocity(q, 1e-9, qdot);
    benchmark::DoNotOptimize(jacobian.data());
  }
}
BENCHMARK(BM_RodJacobian)->Arg(0)->Arg(32)->Arg(64)->Unit(benchmark::kMicrosecond);

// One first-contact trial over the slot (rodas4, the case's tolerances).
void BM_RodSlotTrajectory(benchmark::State& state) {
  const CaseDescription c = kraft_arc(static_cast<int>(state.range(0)));
  const Scenario scenario(c);
  long rhs = 0;
  for (auto _ : state) {
    const TrialResult trial = run_screening_trial(scenario, ContactRule::first_contact);
    rhs = trial.rhs_evaluations;
    benchmark::DoNotOptimize(trial.time);
  }
  state.counters["rhs_evaluations"] = static_cast<double>(rhs);
}
BENCHMARK(BM_RodSlotTrajectory)->Arg(0)->Arg(32)->Arg(64)->Unit(benchmark::kMillisecond);

}  // namespace
