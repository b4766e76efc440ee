// The stiff integrator against the thesis's Cash-Karp RK 5(4) at equal
// accuracy (issue 4, docs/performance.md): the nylon fibre (EI = 3.29e-10
// N m^2, L = 3 mm) carried along the slot channel, m = 5 and m = 8, 2 ms
// from 0.5 mm above the slotted wall (no contact). Each method runs at a
// ladder of tolerances; its error is the largest difference of the final
// scaled state from a reference (rodas4 at rtol 1e-12); at each target
// error the cheapest run of each method that meets it is compared.
//
//   stiff_comparison [FLOW_CACHE.vtk]     prints a Markdown table
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace {

using namespace fibreflow;

struct Run {
  IntegrationMethod method;
  double tolerance;
  double error = 0.0;
  long rhs = 0;
  double seconds = 0.0;  // best of 3 (of 1 when over 0.2 s)
};

class Nothing final : public IntegrationObserver {
 public:
  void at_output(double, const std::vector<double>&, double) override {}
};

std::vector<double> integrate_once(const std::shared_ptr<ModalArcModel>& model, const FlowPtr& flow,
                                   IntegrationMethod method, double rtol, IntegrationStats& stats,
                                   double& seconds) {
  seconds = std::numeric_limits<double>::infinity();
  std::vector<double> y;
  for (int repeat = 0; repeat < 3 && (repeat == 0 || seconds < 0.2); ++repeat) {
    FibreDynamics dynamics(model, flow);
    FibreOdeSystem system(dynamics);
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
    q0(0) = -10.25e-3;
    q0(1) = 0.5e-3;
    y = system.to_scaled(q0);
    IntegratorSettings settings;
    settings.method = method;
    settings.relative_tolerance = rtol;
    settings.absolute_tolerance = 1e-3 * rtol;
    settings.max_steps = 100'000'000;
    Nothing nothing;
    const auto start = std::chrono::steady_clock::now();
    stats = integrate(system, y, 0.0, {2e-3}, settings, nothing);
    seconds = std::min(
        seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return y;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path cache =
      argc > 1 ? std::filesystem::path(argv[1]) : std::filesystem::path("slot_flow.flow.vtk");
  const FlowPtr flow =
      std::make_shared<GriddedFlowField>(cached_slot_channel_field(SlotChannelSpec{}, cache));
  fmt::print(
      "| m | target error | rodas4 RHS | cash-karp54 RHS | RHS ratio | "
      "rodas4 ms | cash-karp54 ms | time ratio |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const int modes : {5, 8}) {
    FibreProperties properties{CircularArc(3e-3, 0.0), 3e-5, 3.29e-10, modes};
    auto model = std::make_shared<ModalArcModel>(properties, cox_coefficients(1e-3, 3e-3, 3e-5),
                                                 ModalArcModel::default_quadrature(modes));
    IntegrationStats stats;
    double seconds = 0.0;
    const std::vector<double> reference =
        integrate_once(model, flow, IntegrationMethod::rodas4, 1e-12, stats, seconds);
    std::vector<Run> runs;
    for (const IntegrationMethod method :
         {IntegrationMethod::rodas4, IntegrationMethod::cash_karp54}) {
      for (double tolerance = 1e-3; tolerance >= 1e-9; tolerance /= 100.0) {
        Run run{method, tolerance};
        const std::vector<double> y =
            integrate_once(model, flow, method, tolerance, stats, seconds);
        for (std::size_t i = 0; i < y.size(); ++i)
          run.error = std::max(run.error, std::abs(y[i] - reference[i]));
        run.rhs = stats.rhs_evaluations;
        run.seconds = seconds;
        runs.push_back(run);
        fmt::print(stderr, "m = {} {:12} rtol {:7.0e}: error {:9.2e}, {:8} RHS, {:8.3f} ms\n",
                   modes, to_string(method), tolerance, run.error, run.rhs, 1e3 * seconds);
      }
    }
    for (const double target : {1e-6, 1e-8}) {
      auto cheapest = [&](IntegrationMethod method) -> const Run* {
        const Run* best = nullptr;
        for (const Run& run : runs)
          if (run.method == method && run.error <= target && (!best || run.rhs < best->rhs))
            best = &run;
        return best;
      };
      const Run* stiff = cheapest(IntegrationMethod::rodas4);
      const Run* explicit_rk = cheapest(IntegrationMethod::cash_karp54);
      if (!stiff || !explicit_rk) {
        fmt::print("| {} | {:.0e} | not reached | | | | | |\n", modes, target);
        continue;
      }
      fmt::print("| {} | {:.0e} | {} | {} | {:.1f} | {:.2f} | {:.2f} | {:.1f} |\n", modes, target,
                 stiff->rhs, explicit_rk->rhs,
                 static_cast<double>(explicit_rk->rhs) / static_cast<double>(stiff->rhs),
                 1e3 * stiff->seconds, 1e3 * explicit_rk->seconds,
                 explicit_rk->seconds / stiff->seconds);
    }
  }
  return 0;
}
