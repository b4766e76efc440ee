// The cost of fibre inertia (docs/performance.md, "Inertia"): one
// right-hand side, inertialess (the velocity) beside inertial (the
// acceleration, water's inertia included), and one whole first-contact slot
// trajectory each way, for the modal model (m = 3) and the rod (N = 32), the
// kraft arc of examples/slot at 1 m/s and 1500 kg/m^3 (St = tau_n U / w = 1.5).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/screening.hpp"

namespace {

using namespace fibreflow;

// range(0): 0 the modal model, else rod segments; range(1): fibre density.
CaseDescription heavy_kraft_arc(int segments, double density) {
  CaseDescription c = read_case_file(std::filesystem::path(FIBREFLOW_SOURCE_DIR) / "examples" /
                                     "slot" / "kraft_arc30.toml");
  if (segments > 0) {
    RodFibreSpec rod;
    rod.segments = segments;
    c.fibre.model_spec = rod;
  }
  c.fibre.density = density;
  c.fibre.mass_per_length =
      density * 0.25 * 3.141592653589793 * c.fibre.diameter * c.fibre.diameter;
  c.initial.placement(1) = 0.7e-3;
  // The reader's default method for a fibre with mass.
  if (density > 0.0) c.integrator.method = IntegrationMethod::cvode_bdf;
  return c;
}

void BM_InertiaRightHandSide(benchmark::State& state) {
  const CaseDescription c =
      heavy_kraft_arc(static_cast<int>(state.range(0)), static_cast<double>(state.range(1)));
  auto model = make_fibre_model(c);
  FibreDynamics dynamics(model, make_flow(c.flow));
  dynamics.set_inertia(fibre_inertia(c));
  FibreOdeSystem system(dynamics);
  const Eigen::VectorXd q = initial_state(c, *model);
  const std::vector<double> y = initial_ode_state(c, system, q);
  std::vector<double> dydt(y.size());
  for (auto _ : state) {
    system.rhs(y.data(), 0.0, dydt.data());
    benchmark::DoNotOptimize(dydt.data());
  }
}
BENCHMARK(BM_InertiaRightHandSide)
    ->Args({0, 0})
    ->Args({0, 1500})
    ->Args({32, 0})
    ->Args({32, 1500})
    ->Unit(benchmark::kMicrosecond);

void BM_InertiaSlotTrajectory(benchmark::State& state) {
  const CaseDescription c =
      heavy_kraft_arc(static_cast<int>(state.range(0)), static_cast<double>(state.range(1)));
  const Scenario scenario(c);
  long rhs = 0;
  for (auto _ : state) {
    const TrialResult trial = run_screening_trial(scenario, ContactRule::first_contact);
    rhs = trial.rhs_evaluations;
    benchmark::DoNotOptimize(trial.time);
  }
  state.counters["rhs_evaluations"] = static_cast<double>(rhs);
}
BENCHMARK(BM_InertiaSlotTrajectory)
    ->Args({0, 0})
    ->Args({0, 1500})
    ->Args({32, 0})
    ->Args({32, 1500})
    ->Unit(benchmark::kMillisecond);

}  // namespace
