// Engine benchmarks (docs/performance.md): one validation trajectory
// (m = 3, 3 ms of fibre time) per integrator, and one right-hand-side
// evaluation for several m and quadrature sizes.
#include <benchmark/benchmark.h>

#include "gemm_rate.hpp"

#include <memory>
#include <numbers>
#include <vector>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace {

using namespace fibreflow;

std::shared_ptr<ModalArcModel> validation_model(int modes, int points) {
  FibreProperties properties{CircularArc(3e-3, (2.0 * std::numbers::pi / 180.0) / 3e-3), 3e-5,
                             1e-11, modes};
  return std::make_shared<ModalArcModel>(properties, cox_coefficients(1e-3, 3e-3, 3e-5),
                                         QuadratureSpec{points, 2});
}

FlowPtr validation_flow(const FibreModel& model) {
  return std::make_shared<ValidationFlow>(9.6e-3 / model.resistance().normal, 0.0, 3e-3);
}

class Discard final : public IntegrationObserver {
 public:
  void at_output(double, const std::vector<double>& y, double) override {
    benchmark::DoNotOptimize(y.data());
  }
};

// The thesis's validation case of 7.1.3 (r = 85.9 mm, 2 deg, m = 3) from
// rest to 3 ms, 11 outputs, the default tolerances (1e-6 relative, 1e-7
// absolute on the scaled state).
void BM_ValidationTrajectory(benchmark::State& state) {
  const auto method = static_cast<IntegrationMethod>(state.range(0));
  auto model = validation_model(3, 32);
  auto flow = validation_flow(*model);
  std::vector<double> outputs;
  for (int k = 0; k <= 10; ++k) outputs.push_back(3e-4 * k);
  IntegratorSettings settings;
  settings.method = method;
  IntegrationStats stats;
  for (auto _ : state) {
    FibreDynamics dynamics(model, flow);
    FibreOdeSystem system(dynamics);
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
    q0.head<3>() = placement_from_centre_of_curvature(
        model->properties().rest_shape, Vec2(-85.9e-3, 0.0), -std::numbers::pi / 180.0);
    std::vector<double> y = system.to_scaled(q0);
    Discard discard;
    stats = integrate(system, y, 0.0, outputs, settings, discard);
    benchmark::DoNotOptimize(y.data());
  }
  state.SetLabel(to_string(method));
  state.counters["steps"] = static_cast<double>(stats.accepted_steps);
  state.counters["rhs"] = static_cast<double>(stats.rhs_evaluations);
  state.counters["jacobians"] = static_cast<double>(stats.jacobian_evaluations);
}
BENCHMARK(BM_ValidationTrajectory)
    ->Arg(static_cast<int>(IntegrationMethod::cash_karp54))
    ->Arg(static_cast<int>(IntegrationMethod::dopri5))
    ->Arg(static_cast<int>(IntegrationMethod::rosenbrock4))
    ->Arg(static_cast<int>(IntegrationMethod::rodas4))
    ->Arg(static_cast<int>(IntegrationMethod::cvode_bdf))
    ->Arg(static_cast<int>(IntegrationMethod::ros4))
    ->Unit(benchmark::kMicrosecond);

// One analytic Jacobian d qdot/dq (after the velocity at the same state),
// against which a finite-difference one costs n + 1 right-hand sides.
void BM_Jacobian(benchmark::State& state) {
  const int modes = static_cast<int>(state.range(0));
  auto model = validation_model(modes, ModalArcModel::default_quadrature(modes).points);
  FibreDynamics dynamics(model, validation_flow(*model));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model->dof());
  q(2) = std::numbers::pi / 2;
  for (int i = 0; i < modes; ++i) q(3 + i) = 1e-5 / (i + 1);
  Eigen::VectorXd qdot(model->dof());
  Eigen::MatrixXd jacobian;
  dynamics.velocity(q, 0.0, qdot);
  for (auto _ : state) {
    dynamics.velocity_jacobian(q, 0.0, jacobian);
    benchmark::DoNotOptimize(jacobian.data());
  }
}
BENCHMARK(BM_Jacobian)->Arg(3)->Arg(8)->Unit(benchmark::kNanosecond);

// One qdot = M^{-1}(F - G q): assembly at N points plus the n x n solve.
void BM_RightHandSide(benchmark::State& state) {
  const int modes = static_cast<int>(state.range(0));
  const int points = static_cast<int>(state.range(1));
  auto model = validation_model(modes, points);
  FibreDynamics dynamics(model, validation_flow(*model));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model->dof());
  q(2) = std::numbers::pi / 2;
  for (int i = 0; i < modes; ++i) q(3 + i) = 1e-5 / (i + 1);
  Eigen::VectorXd qdot(model->dof());
  for (auto _ : state) {
    dynamics.velocity(q, 0.0, qdot);
    benchmark::DoNotOptimize(qdot.data());
  }
  // Operation count (docs/performance.md#arithmetic-limit), floating-point
  // additions and multiplications of the body-frame assembly: per node,
  // deflection and point 2m + 12, the validation flow 3, the loads and
  // rigid force 28, the modal force 2m; per evaluation, the rigid block's
  // eta terms, the rotations and the Schur solve, about 8m^2 + 30m + 150.
  const double m = modes;
  const double flops = (43.0 + 4.0 * m) * points + 8.0 * m * m + 30.0 * m + 150.0;
  state.counters["flops"] = flops;
  state.counters["flop_rate"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RightHandSide)
    ->Args({3, 32})
    ->Args({1, 32})
    ->Args({8, 48})
    ->Args({16, 80})
    ->Args({3, 16})
    ->Args({3, 64})
    ->Args({3, 128})
    ->Unit(benchmark::kNanosecond);

// The attainable rate of this build on this core: a dense 96 x 96 matrix
// product (Eigen's blocked kernel, same compiler flags), 2 n^3 flops.
void BM_AttainableRate(benchmark::State& state) {
  time_gemm(state);
}
BENCHMARK(BM_AttainableRate)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
