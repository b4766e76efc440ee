// Writes the convergence tables of docs/convergence.md: static deflection
// against the number of modes, the quadrature rule and the integrator
// tolerance. Exits non-zero if a table does not converge as it should, so
// CTest runs it as a check.
//
//   convergence_tables [OUTPUT.md]
#include <fmt/format.h>
#include <fmt/os.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace {

using namespace fibreflow;
constexpr double pi = std::numbers::pi;
constexpr double length = 3e-3, stiffness = 1e-11, diameter = 3e-5, peak_load = 9.6e-3;
const double beam_theory = 7.0 * peak_load * std::pow(length, 4) / (1920.0 * stiffness);

class Last final : public IntegrationObserver {
 public:
  void at_output(double, const std::vector<double>& y, double) override { state = y; }
  std::vector<double> state;
};

struct Result {
  double deflection;
  IntegrationStats stats;
};

// Midpoint deflection of the validation case (straight, L = 3 mm) at `end`.
Result deflection(int modes, QuadratureSpec quadrature, double end, IntegratorSettings settings) {
  FibreProperties properties{CircularArc::straight(length), diameter, stiffness, modes};
  auto model = std::make_shared<ModalArcModel>(properties, cox_coefficients(1e-3, length, diameter),
                                               quadrature);
  FibreDynamics dynamics(
      model, std::make_shared<ValidationFlow>(peak_load / model->resistance().normal, 0.0, length));
  FibreOdeSystem system(dynamics);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0(2) = pi / 2;
  std::vector<double> y = system.to_scaled(q0);
  Last last;
  const IntegrationStats stats = integrate(system, y, 0.0, {end}, settings, last);
  return {-model->midpoint_deflection(system.to_physical(last.state)), stats};
}

// The rod's free end relative to its middle in the validation flow at
// `load` times F_max, relaxed for 2 ms (the shape has settled; at 10 times
// the load the symmetric state later turns unstable, tests/test_rod.cpp).
Eigen::Vector2d rod_end(int segments, double load, IntegratorSettings settings);

IntegratorSettings tight() {
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-12;
  settings.absolute_tolerance = 1e-14;
  return settings;
}

Eigen::Vector2d rod_end(int segments, double load, IntegratorSettings settings) {
  RodProperties properties;
  properties.rest_shape.length = length;
  properties.diameter = diameter;
  properties.bending_stiffness = stiffness;
  properties.segments = segments;
  auto rod = std::make_shared<RodModel>(properties, cox_coefficients(1e-3, length, diameter));
  FibreDynamics dynamics(rod, std::make_shared<ValidationFlow>(
                                  load * peak_load / rod->resistance().normal, 0.0, length));
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(rod->rest_state({0.0, 0.0, pi / 2}));
  Last last;
  integrate(system, y, 0.0, {0.002}, settings, last);
  const Eigen::VectorXd q = system.to_physical(last.state);
  return rod->point(q, 0.5 * length) - rod->point(q, 0.0);
}

int failures = 0;
void require(bool condition, const std::string& what) {
  if (!condition) {
    std::fprintf(stderr, "convergence_tables: NOT CONVERGED: %s\n", what.c_str());
    ++failures;
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string text;
  auto out = std::back_inserter(text);
  fmt::format_to(out,
                 "# Convergence tables\n\n"
                 "Written by `tools/convergence_tables` (built with the project; run it as\n"
                 "`build/release/tools/convergence_tables docs/convergence.md`). Case: the static\n"
                 "deflection of docs/model.md 7.1 (straight fibre, L = 3 mm, EI = 1e-11 N m^2,\n"
                 "k_n U* = 9.6e-3 N/m, Cox coefficients, d = 30 um), relaxed for 20 ms.\n"
                 "Exact beam-theory deflection 7 F L^4/(1920 EI) = {:.6f} mm.\n\n",
                 beam_theory * 1e3);

  // 1. Modes.
  fmt::format_to(out,
                 "## Number of modes m\n\n"
                 "Quadrature: the default rule for each m. Only odd modes are loaded, so even m\n"
                 "repeat the odd m below them. The loaded coefficients fall like i^-5 with\n"
                 "alternating sign, so the error interleaves two sequences (m = 1, 5, 9, ... and\n"
                 "m = 3, 7, 11, ...); the observed order p is taken between m - 4 and m and\n"
                 "reaches 4 and more once the series is in its asymptotic range (m >= 9).\n\n"
                 "| m | deflection (mm) | relative error | observed order p (m - 4 to m) |\n"
                 "| --- | --- | --- | --- |\n");
  std::vector<double> errors(17, 0.0);
  for (int m = 1; m <= 16; ++m) {
    const Result r = deflection(m, ModalArcModel::default_quadrature(m), 0.02, tight());
    errors[m] = std::abs(r.deflection / beam_theory - 1.0);
    std::string order;
    if (m % 2 == 1 && m > 4) {
      order = fmt::format("{:.2f}", std::log(errors[m - 4] / errors[m]) /
                                        std::log(static_cast<double>(m) / (m - 4)));
      require(errors[m] < errors[m - 4],
              fmt::format("modes: error at m = {} not below m = {}", m, m - 4));
    }
    fmt::format_to(out, "| {} | {:.9f} | {:.3e} | {} |\n", m, r.deflection * 1e3, errors[m], order);
  }
  const double previous_error = errors[15];
  require(previous_error < 1e-5, "modes: m = 15 error not below 1e-5");

  // 2. Quadrature.
  fmt::format_to(out,
                 "\n## Quadrature points (m = 3)\n\n"
                 "Error against the same m = 3 model with 2 x 256 points. The load |Y| has a kink\n"
                 "at the midpoint: one panel converges only algebraically; two panels split there\n"
                 "integrate it to rounding once the sines are resolved (the default is 2 panels,\n"
                 "max(32, 4m + 16) points).\n\n"
                 "| points | 1 panel: relative error | 2 panels: relative error |\n"
                 "| --- | --- | --- |\n");
  const double reference = deflection(3, {512, 2}, 0.02, tight()).deflection;
  double last_two_panel = 0.0;
  for (int points : {8, 12, 16, 24, 32, 48, 64, 128}) {
    const double one =
        std::abs(deflection(3, {points, 1}, 0.02, tight()).deflection / reference - 1);
    const double two =
        std::abs(deflection(3, {points, 2}, 0.02, tight()).deflection / reference - 1);
    fmt::format_to(out, "| {} | {:.3e} | {:.3e} |\n", points, one, two);
    if (points == 32) {
      require(two < 1e-9, "quadrature: default 2 x 16 points not converged to 1e-9");
      require(one > 100 * two, "quadrature: the midpoint panel split shows no gain");
    }
    last_two_panel = two;
  }
  require(last_two_panel < 1e-9, "quadrature: 128 points not converged");

  // 3. Tolerance: the transient at t = 0.1 ms, where the deflection is
  // about half its final value, against each method at 1e-13.
  fmt::format_to(out,
                 "\n## Integrator tolerance (m = 3, deflection at t = 0.1 ms, in the transient)\n\n"
                 "Relative and absolute tolerance set equal (the state is scaled by L). Error\n"
                 "against rosenbrock4 at 1e-13. Steps and right-hand-side evaluations show the\n"
                 "cost; the stiff method needs far fewer of both.\n\n"
                 "| method | tolerance | relative error | steps | rhs evaluations |\n"
                 "| --- | --- | --- | --- | --- |\n");
  IntegratorSettings best = tight();
  best.relative_tolerance = best.absolute_tolerance = 1e-13;
  const double transient =
      deflection(3, ModalArcModel::default_quadrature(3), 1e-4, best).deflection;
  for (auto method : {IntegrationMethod::cash_karp54, IntegrationMethod::dopri5,
                      IntegrationMethod::rosenbrock4}) {
    double previous = 1.0;
    for (double tolerance : {1e-4, 1e-6, 1e-8, 1e-10}) {
      IntegratorSettings settings;
      settings.method = method;
      settings.relative_tolerance = settings.absolute_tolerance = tolerance;
      const Result r = deflection(3, ModalArcModel::default_quadrature(3), 1e-4, settings);
      const double error = std::abs(r.deflection / transient - 1.0);
      fmt::format_to(out, "| {} | {:.0e} | {:.3e} | {} | {} |\n", to_string(method), tolerance,
                     error, r.stats.accepted_steps, r.stats.rhs_evaluations);
      require(error < 100 * tolerance, fmt::format("tolerance: {} at {:g} misses by {:.3g}",
                                                   to_string(method), tolerance, error));
      require(
          error < previous || error < 1e-11,
          fmt::format("tolerance: {} error did not fall at {:g}", to_string(method), tolerance));
      previous = error;
    }
  }

  // 4. The rod model's segments.
  fmt::format_to(out,
                 "\n## Rod model: number of segments N\n\n"
                 "The free end's position relative to the middle, at 1 and 10 times the load\n"
                 "(end deflections 0.09 L and 0.34 L), against the static elastica solved by\n"
                 "SciPy's solve_bvp (`tools/elastica_bvp.py`, residual 1e-9): error in units of\n"
                 "L and the observed order between N/2 and N. Two Gauss points per straight\n"
                 "segment: second order in h = L/N.\n\n"
                 "| N | error at 1 x load (L) | order | error at 10 x load (L) | order |\n"
                 "| --- | --- | --- | --- | --- |\n");
  // tests/data/elastica_validation_flow.csv (tools/elastica_bvp.py).
  const Eigen::Vector2d elastica_1(2.706925275924e-04, 1.470634170015e-03);
  const Eigen::Vector2d elastica_10(1.011774900592e-03, 1.001767833709e-03);
  double previous_1 = 0.0, previous_10 = 0.0;
  for (int segments : {4, 8, 16, 32, 64, 128}) {
    const double e1 = (rod_end(segments, 1.0, tight()) - elastica_1).norm() / length;
    const double e10 = (rod_end(segments, 10.0, tight()) - elastica_10).norm() / length;
    const std::string p1 = previous_1 > 0 ? fmt::format("{:.2f}", std::log2(previous_1 / e1)) : "";
    const std::string p10 =
        previous_10 > 0 ? fmt::format("{:.2f}", std::log2(previous_10 / e10)) : "";
    fmt::format_to(out, "| {} | {:.3e} | {} | {:.3e} | {} |\n", segments, e1, p1, e10, p10);
    if (segments >= 32 && segments <= 128) {
      require(previous_1 / e1 > 3.0, fmt::format("rod: N = {} not second order at 1 x", segments));
      require(previous_10 / e10 > 3.0,
              fmt::format("rod: N = {} not second order at 10 x", segments));
    }
    previous_1 = e1;
    previous_10 = e10;
  }

  if (argc > 1) {
    std::FILE* file = std::fopen(argv[1], "w");
    if (!file || std::fputs(text.c_str(), file) < 0 || std::fclose(file) != 0) {
      std::fprintf(stderr, "convergence_tables: cannot write %s\n", argv[1]);
      return 4;
    }
  } else {
    std::fputs(text.c_str(), stdout);
  }
  return failures == 0 ? 0 : 1;
}
