// Quadrature and time integration on problems with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/quadrature.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow {
namespace {

TEST(Quadrature, GaussLegendreIsExactToDegreeTwoNMinusOne) {
  for (int n : {1, 2, 3, 5, 8, 16, 33}) {
    const QuadratureRule rule = gauss_legendre(n, -0.5, 2.0);
    for (int degree = 0; degree <= 2 * n - 1; ++degree) {
      double sum = 0.0;
      for (int k = 0; k < n; ++k) sum += rule.weights(k) * std::pow(rule.nodes(k), degree);
      const double exact = (std::pow(2.0, degree + 1) - std::pow(-0.5, degree + 1)) / (degree + 1);
      EXPECT_NEAR(sum, exact, 1e-13 * std::max(1.0, std::abs(exact)))
          << "n=" << n << " deg=" << degree;
    }
    for (int k = 1; k < n; ++k) EXPECT_LT(rule.nodes(k - 1), rule.nodes(k));
  }
}

TEST(Quadrature, CompositeRuleIntegratesAKinkAtAPanelBoundaryExactly) {
  // |x| on [-1, 1]: one panel converges only algebraically, two panels
  // split at the kink integrate it exactly.
  const QuadratureRule split = composite_gauss_legendre(4, 2, -1.0, 1.0);
  const QuadratureRule whole = gauss_legendre(8, -1.0, 1.0);
  EXPECT_NEAR(split.weights.dot(split.nodes.cwiseAbs()), 1.0, 1e-15);
  EXPECT_GT(std::abs(whole.weights.dot(whole.nodes.cwiseAbs()) - 1.0), 1e-3);
  EXPECT_THROW(gauss_legendre(0, 0.0, 1.0), InputError);
  EXPECT_THROW(composite_gauss_legendre(4, 2, 1.0, 1.0), InputError);
}

TEST(Quadrature, CompositeRuleIsTheRuleOfEachPanel) {
  // The composite rule maps one rule on [-1, 1] to each panel, and rules are
  // kept per order: the numbers must be those of a rule solved on each panel,
  // bit for bit, from any thread, however often asked.
  const QuadratureRule composite = composite_gauss_legendre(9, 3, -1.5e-3, 1.5e-3);
  for (int p = 0; p < 3; ++p) {
    const double left = -1.5e-3 + p * 1.0e-3;
    const double right = p == 2 ? 1.5e-3 : left + 1.0e-3;
    const QuadratureRule panel = gauss_legendre(9, left, right);
    for (int k = 0; k < 9; ++k) {
      EXPECT_EQ(composite.nodes(9 * p + k), panel.nodes(k));
      EXPECT_EQ(composite.weights(9 * p + k), panel.weights(k));
    }
  }
  // Exact for polynomials of degree 2n - 1 (here x^17 on [0, 1]).
  const QuadratureRule rule = gauss_legendre(9, 0.0, 1.0);
  EXPECT_NEAR(rule.weights.dot(rule.nodes.array().pow(17).matrix()), 1.0 / 18.0, 1e-15);
  std::vector<std::thread> threads;
  std::vector<QuadratureRule> rules(4);
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&rules, t] { rules[t] = gauss_legendre(37 + t % 2, -1.0, 1.0); });
  for (std::thread& thread : threads) thread.join();
  for (int t = 2; t < 4; ++t) EXPECT_EQ(rules[t].nodes, rules[t - 2].nodes);
}

/// y' = lambda y (stiff for large |lambda|) and the harmonic oscillator,
/// optionally with its exact Jacobian.
class LinearSystem final : public OdeSystem {
 public:
  explicit LinearSystem(double decay, bool exact_jacobian = false)
      : decay_(decay), exact_jacobian_(exact_jacobian) {}
  int size() const override { return 3; }
  void rhs(const double* y, double, double* dydt) override {
    dydt[0] = -decay_ * y[0];
    dydt[1] = y[2];
    dydt[2] = -y[1];
  }
  bool jacobian(const double*, double, double* dfdy) override {
    if (!exact_jacobian_) return false;
    Eigen::Map<Eigen::Matrix3d> J(dfdy);
    J << -decay_, 0, 0, 0, 0, 1, 0, -1, 0;
    return true;
  }
  bool is_autonomous() const override { return true; }

 private:
  double decay_;
  bool exact_jacobian_;
};

class Collector final : public IntegrationObserver {
 public:
  void at_output(double t, const std::vector<double>& y, double) override {
    times.push_back(t);
    states.push_back(y);
  }
  std::vector<double> times;
  std::vector<std::vector<double>> states;
};

double max_error(const Collector& c, double decay) {
  double error = 0.0;
  for (std::size_t k = 0; k < c.times.size(); ++k) {
    const double t = c.times[k];
    error =
        std::max({error, std::abs(c.states[k][0] - std::exp(-decay * t)),
                  std::abs(c.states[k][1] - std::sin(t)), std::abs(c.states[k][2] - std::cos(t))});
  }
  return error;
}

class Methods : public ::testing::TestWithParam<IntegrationMethod> {};

TEST_P(Methods, MeetTheirToleranceAndLandOnOutputTimes) {
  std::vector<double> outputs;
  for (int k = 0; k <= 40; ++k) outputs.push_back(0.25 * k);
  double previous_error = 1.0;
  for (double tolerance : {1e-5, 1e-7, 1e-9}) {
    LinearSystem system(2.0);
    std::vector<double> y = {1.0, 0.0, 1.0};
    IntegratorSettings settings;
    settings.method = GetParam();
    settings.relative_tolerance = tolerance;
    settings.absolute_tolerance = tolerance;
    Collector collector;
    const IntegrationStats stats = integrate(system, y, 0.0, outputs, settings, collector);
    ASSERT_EQ(collector.times, outputs);  // exactly the requested times
    const double error = max_error(collector, 2.0);
    // Global error of a 10-unit run stays within 100x the local tolerance
    // and falls as the tolerance is tightened.
    EXPECT_LT(error, 100.0 * tolerance) << to_string(GetParam()) << " tol " << tolerance;
    EXPECT_LT(error, previous_error);
    previous_error = error;
    EXPECT_GT(stats.accepted_steps, 0);
    EXPECT_EQ(y, collector.states.back());
  }
}

INSTANTIATE_TEST_SUITE_P(All, Methods,
                         ::testing::Values(IntegrationMethod::cash_karp54,
                                           IntegrationMethod::dopri5,
                                           IntegrationMethod::rosenbrock4,
                                           IntegrationMethod::rodas4, IntegrationMethod::cvode_bdf,
                                           IntegrationMethod::ros4),
                         [](const auto& test_info) {
                           std::string name = to_string(test_info.param);
                           name.erase(std::remove(name.begin(), name.end(), '-'), name.end());
                           return name;
                         });

TEST(Integrator, RosenbrockTakesFarFewerStepsOnAStiffProblem) {
  // lambda = 1e5 over t = 10: explicit methods are held to |lambda h| < ~3.
  std::vector<double> outputs = {0.0, 10.0};
  long steps[2];
  int index = 0;
  for (auto method : {IntegrationMethod::cash_karp54, IntegrationMethod::rosenbrock4}) {
    LinearSystem system(1e5);
    std::vector<double> y = {1.0, 0.0, 1.0};
    IntegratorSettings settings;
    settings.method = method;
    Collector collector;
    steps[index++] = integrate(system, y, 0.0, outputs, settings, collector).accepted_steps;
  }
  EXPECT_GT(steps[0], 50 * steps[1]);
}

/// A slow decay x' = -x driving M lightly damped oscillators, u_k'' +
/// 2 zeta omega_k u_k' + omega_k^2 (u_k - x) = 0 in (u_k, v_k = u_k' /
/// omega_k), omega_k spread evenly in log over [omega_1, omega_M], started
/// on their slow manifold (u_k = x, v_k = -x / omega_k): the shape of an
/// inertial rod's bending modes (docs/inertia.md#numerics).
class DrivenOscillators final : public OdeSystem {
 public:
  DrivenOscillators(double lowest, double highest, int count, double zeta, bool declared)
      : zeta_(zeta), declared_(declared) {
    for (int k = 0; k < count; ++k)
      omega_.push_back(lowest * std::pow(highest / lowest, k / (count - 1.0)));
  }
  int size() const override { return 1 + 2 * static_cast<int>(omega_.size()); }
  std::vector<double> slow_start() const {
    std::vector<double> y = {1.0};
    for (double omega : omega_) {
      y.push_back(1.0);
      y.push_back(-1.0 / omega);
    }
    return y;
  }
  void rhs(const double* y, double, double* dydt) override {
    dydt[0] = -y[0];
    for (std::size_t k = 0; k < omega_.size(); ++k) {
      const double w = omega_[k], u = y[1 + 2 * k], v = y[2 + 2 * k];
      dydt[1 + 2 * k] = w * v;
      dydt[2 + 2 * k] = -w * (u - y[0]) - 2.0 * zeta_ * w * v;
    }
  }
  bool jacobian(const double*, double, double* dfdy) override {
    const int n = size();
    Eigen::Map<Eigen::MatrixXd> J(dfdy, n, n);
    J.setZero();
    J(0, 0) = -1.0;
    for (std::size_t k = 0; k < omega_.size(); ++k) {
      const auto u = static_cast<Eigen::Index>(1 + 2 * k), v = u + 1;
      const double w = omega_[k];
      J(u, v) = w;
      J(v, 0) = w;
      J(v, u) = -w;
      J(v, v) = -2.0 * zeta_ * w;
    }
    return true;
  }
  bool is_autonomous() const override { return true; }
  bool has_stiff_oscillations() const override { return declared_; }

 private:
  std::vector<double> omega_;
  double zeta_;
  bool declared_;
};

TEST(Integrator, CvodeBdfKeepsToOrderTwoOnStiffOscillations) {
  // Eight oscillators from 1e2 to 1e5 rad/s, zeta = 1e-3, over t = 1: BDF
  // of order 3 to 5 is unstable in a band near the imaginary axis around
  // |h omega| of order one, and with frequencies spread over decades some
  // mode is in it at every step size; orders 1 and 2 are A-stable and
  // follow the slow decay alone. Both runs must meet x(1) = 1/e to 5e-5
  // (an order-2 method's global error at the default tolerances over the
  // decay); declared, the run must take a fifth of the steps or fewer.
  long steps[2];
  for (int declared = 0; declared < 2; ++declared) {
    DrivenOscillators system(1e2, 1e5, 8, 1e-3, declared == 1);
    std::vector<double> y = system.slow_start();
    IntegratorSettings settings;
    settings.method = IntegrationMethod::cvode_bdf;
    Collector collector;
    steps[declared] = integrate(system, y, 0.0, {0.0, 1.0}, settings, collector).accepted_steps;
    EXPECT_NEAR(collector.states.back()[0], std::exp(-1.0), 5e-5) << "declared " << declared;
  }
  RecordProperty("steps_orders_1_to_5", std::to_string(steps[0]));
  RecordProperty("steps_orders_1_and_2", std::to_string(steps[1]));
  EXPECT_LT(5 * steps[1], steps[0]) << steps[1] << " against " << steps[0];
}

TEST(Integrator, RosenbrockMethodsTakeTheSystemsJacobian) {
  // With the system's Jacobian no right-hand side goes to differencing:
  // rodas4 then costs exactly 1 + 5 per attempted step (the step's slope
  // and five stages) plus one for the starting step size, and the answer
  // is the differenced run's to within the tolerance.
  std::vector<double> outputs = {0.0, 10.0};
  IntegratorSettings settings;
  settings.method = IntegrationMethod::rodas4;
  LinearSystem exact(1e3, /*exact_jacobian=*/true);
  LinearSystem differenced(1e3);
  std::vector<double> y_exact = {1.0, 0.0, 1.0}, y_differenced = y_exact;
  Collector collector;
  const IntegrationStats stats = integrate(exact, y_exact, 0.0, outputs, settings, collector);
  EXPECT_EQ(stats.analytic_jacobians, stats.jacobian_evaluations);
  EXPECT_EQ(stats.jacobian_evaluations, stats.accepted_steps);
  EXPECT_EQ(stats.rhs_evaluations,
            1 + stats.accepted_steps + 5 * (stats.accepted_steps + stats.rejected_steps));
  // ros4: 2 per attempt (its 4th stage reuses the 3rd's f), the end slope
  // of every step but the last (the next step's), the first slope and the
  // starting step size.
  {
    IntegratorSettings ros4 = settings;
    ros4.method = IntegrationMethod::ros4;
    std::vector<double> y = {1.0, 0.0, 1.0};
    const IntegrationStats run = integrate(exact, y, 0.0, outputs, ros4, collector);
    EXPECT_EQ(run.jacobian_evaluations, run.accepted_steps);
    EXPECT_EQ(run.rhs_evaluations,
              1 + run.accepted_steps + 2 * (run.accepted_steps + run.rejected_steps));
  }
  const IntegrationStats fd =
      integrate(differenced, y_differenced, 0.0, outputs, settings, collector);
  EXPECT_EQ(fd.analytic_jacobians, 0);
  EXPECT_EQ(fd.rhs_evaluations, stats.rhs_evaluations + 3 * fd.jacobian_evaluations);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(y_exact[i], y_differenced[i], 1e-7);
  // The other Jacobian users take it too; their end states are within the
  // 100-tolerance global-error bound of the Methods test of the exact
  // solution (e^{-1000 t}, sin t, cos t) at t = 10.
  for (auto method : {IntegrationMethod::rodas4, IntegrationMethod::rosenbrock4,
                      IntegrationMethod::cvode_bdf, IntegrationMethod::ros4}) {
    settings.method = method;
    std::vector<double> y = {1.0, 0.0, 1.0};
    const IntegrationStats run = integrate(exact, y, 0.0, outputs, settings, collector);
    EXPECT_EQ(run.analytic_jacobians, run.jacobian_evaluations) << to_string(method);
    EXPECT_GT(run.jacobian_evaluations, 0) << to_string(method);
    EXPECT_NEAR(y[0], 0.0, 1e-4) << to_string(method);
    EXPECT_NEAR(y[1], std::sin(10.0), 1e-4) << to_string(method);
    EXPECT_NEAR(y[2], std::cos(10.0), 1e-4) << to_string(method);
  }
}

/// y0' = -y1 + t y0^2 / 10 - y0 / 2, y1' = y0 + cos(t) y1 / 10: nonlinear
/// and non-autonomous, so every order condition (the f_t terms included)
/// shows in the error.
class NonAutonomous final : public OdeSystem {
 public:
  int size() const override { return 2; }
  void rhs(const double* y, double t, double* dydt) override {
    dydt[0] = -y[1] + 0.1 * t * y[0] * y[0] - 0.5 * y[0];
    dydt[1] = y[0] + 0.1 * std::cos(t) * y[1];
  }
  bool jacobian(const double* y, double t, double* dfdy) override {
    Eigen::Map<Eigen::Matrix2d> J(dfdy);
    J << 0.2 * t * y[0] - 0.5, -1.0, 1.0, 0.1 * std::cos(t);
    return true;
  }
};

TEST(Integrator, RosenbrockMethodsConvergeAtFourthOrder) {
  // Fixed steps (the step held at max_step, tolerances loose enough that
  // none is rejected): halving h divides the error at t = 2 by 2^4 = 16 for
  // an order-4 method; [12, 20] allows for the next term at these h. A
  // wrong coefficient drops the order and the ratio to 8 or less.
  auto end_state = [](IntegrationMethod method, double h, double tolerance) {
    NonAutonomous system;
    std::vector<double> y = {1.0, 0.0};
    Collector collector;
    IntegratorSettings settings;
    settings.method = method;
    settings.relative_tolerance = settings.absolute_tolerance = tolerance;
    settings.initial_step = h;
    settings.max_step = h;
    const IntegrationStats stats = integrate(system, y, 0.0, {0.0, 2.0}, settings, collector);
    if (tolerance == 1.0) {
      EXPECT_EQ(stats.rejected_steps, 0);
    }
    return y;
  };
  const std::vector<double> reference = end_state(IntegrationMethod::rodas4, 1e-3, 1e-13);
  for (auto method : {IntegrationMethod::rodas4, IntegrationMethod::ros4}) {
    std::vector<double> errors;
    for (double h : {0.125, 0.0625, 0.03125}) {
      const std::vector<double> y = end_state(method, h, 1.0);
      errors.push_back(std::max(std::abs(y[0] - reference[0]), std::abs(y[1] - reference[1])));
    }
    for (int k = 0; k + 1 < 3; ++k) {
      EXPECT_GT(errors[k] / errors[k + 1], 12.0) << to_string(method) << " h index " << k;
      EXPECT_LT(errors[k] / errors[k + 1], 20.0) << to_string(method) << " h index " << k;
    }
  }
  // Odeint's rosenbrock4 has one time-derivative coefficient with the wrong
  // sign (first order here, an error of 8e-7 at a tolerance of 1e-10), so
  // it refuses a time-dependent f rather than answer wrongly.
  NonAutonomous system;
  std::vector<double> y = {1.0, 0.0};
  Collector collector;
  IntegratorSettings settings;
  settings.method = IntegrationMethod::rosenbrock4;
  try {
    integrate(system, y, 0.0, {0.0, 2.0}, settings, collector);
    FAIL() << "rosenbrock4 accepted a time-dependent system";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("rodas4"), std::string::npos) << error.what();
  }
}

/// An angle turning unevenly, theta' = 1 + 0.9 cos(theta) (a Jeffery
/// orbit's form): an orientation, tolerance_magnitudes 1 when `fixed`.
class Turning final : public OdeSystem {
 public:
  explicit Turning(bool fixed) : fixed_(fixed) {}
  int size() const override { return 1; }
  void rhs(const double* y, double, double* dydt) override { dydt[0] = 1.0 + 0.9 * std::cos(y[0]); }
  bool jacobian(const double* y, double, double* dfdy) override {
    dfdy[0] = -0.9 * std::sin(y[0]);
    return true;
  }
  bool is_autonomous() const override { return true; }
  std::vector<double> tolerance_magnitudes() const override {
    return fixed_ ? std::vector<double>{1.0} : std::vector<double>{};
  }

 private:
  bool fixed_;
};

TEST(Integrator, AnOrientationsToleranceDoesNotDependOnItsBranch) {
  // The same turning started at theta and at theta + 6 pi (three turns
  // on), through 1.4 turns, by every method that takes the magnitudes
  // (all but Odeint's rosenbrock4): with the angle's relative tolerance,
  // and its size in the first step's guess, taken of one radian, each
  // step's error weight is the same, so the steps taken are the same
  // (measured: equal; allowed 2 % for a rounding of cos(theta + 6 pi)
  // that tips one step's choice) and the angles agree to the tolerance.
  // Weighed against its own value (the default), the angle 6 pi on is
  // held about 8 times looser and takes 25-37 % fewer steps.
  for (auto method :
       {IntegrationMethod::rodas4, IntegrationMethod::ros4, IntegrationMethod::cvode_bdf,
        IntegrationMethod::cash_karp54, IntegrationMethod::dopri5}) {
    auto run = [&](bool fixed, double shift, std::vector<double>& y) {
      Turning system(fixed);
      y = {0.4 + shift};
      Collector collector;
      IntegratorSettings settings;
      settings.method = method;
      return integrate(system, y, 0.0, {20.0}, settings, collector);
    };
    std::vector<double> near, far, own_near, own_far;
    const double turns = 6.0 * std::numbers::pi;
    const IntegrationStats a = run(true, 0.0, near), b = run(true, turns, far);
    const IntegrationStats c = run(false, 0.0, own_near), d = run(false, turns, own_far);
    std::printf("%s: %ld and %ld steps; against its own value %ld and %ld\n",
                to_string(method).c_str(), a.accepted_steps, b.accepted_steps, c.accepted_steps,
                d.accepted_steps);
    EXPECT_NEAR(static_cast<double>(b.accepted_steps), static_cast<double>(a.accepted_steps),
                0.02 * static_cast<double>(a.accepted_steps))
        << to_string(method);
    EXPECT_NEAR(far[0] - turns, near[0], 1e-5) << to_string(method);
    EXPECT_LT(static_cast<double>(d.accepted_steps), 0.8 * static_cast<double>(c.accepted_steps))
        << to_string(method);
  }
  // A magnitude that is negative or of the wrong count is refused.
  class Bad final : public OdeSystem {
   public:
    explicit Bad(std::vector<double> m) : m_(std::move(m)) {}
    int size() const override { return 2; }
    void rhs(const double*, double, double* dydt) override { dydt[0] = dydt[1] = 0.0; }
    std::vector<double> tolerance_magnitudes() const override { return m_; }

   private:
    std::vector<double> m_;
  };
  for (const std::vector<double>& m :
       {std::vector<double>{1.0}, std::vector<double>{-1.0, 0.0}, std::vector<double>{NAN, 0.0}}) {
    Bad system(m);
    std::vector<double> y = {0.0, 0.0};
    Collector collector;
    EXPECT_THROW(integrate(system, y, 0.0, {1.0}, IntegratorSettings{}, collector),
                 std::invalid_argument);
  }
}

class BlowUp final : public OdeSystem {
 public:
  int size() const override { return 1; }
  void rhs(const double* y, double, double* dydt) override { dydt[0] = y[0] * y[0]; }
  bool is_autonomous() const override { return true; }
};

TEST(Integrator, FiniteTimeBlowUpIsANumericalFailureWithTimeAndState) {
  // y' = y^2, y(0) = 1 blows up at t = 1.
  for (auto method :
       {IntegrationMethod::cash_karp54, IntegrationMethod::dopri5, IntegrationMethod::rosenbrock4,
        IntegrationMethod::rodas4, IntegrationMethod::cvode_bdf, IntegrationMethod::ros4}) {
    BlowUp system;
    std::vector<double> y = {1.0};
    Collector collector;
    try {
      integrate(system, y, 0.0, {0.0, 0.5, 2.0}, {method, 1e-8, 1e-8, 0.0, 0.0, 100000}, collector);
      FAIL() << "no failure reported by " << to_string(method);
    } catch (const NumericalFailure& failure) {
      EXPECT_NEAR(failure.time(), 1.0, 1e-2) << to_string(method) << ": " << failure.what();
      EXPECT_EQ(failure.state().size(), 1u);
      EXPECT_EQ(collector.times.size(), 2u);  // 0 and 0.5 were delivered
    }
  }
}

TEST(Integrator, StepBudgetIsEnforced) {
  LinearSystem system(1.0);
  std::vector<double> y = {1.0, 0.0, 1.0};
  Collector collector;
  IntegratorSettings settings;
  settings.method = IntegrationMethod::cash_karp54;
  settings.max_steps = 5;
  settings.relative_tolerance = settings.absolute_tolerance = 1e-12;
  EXPECT_THROW(integrate(system, y, 0.0, {0.0, 100.0}, settings, collector), NumericalFailure);
}

TEST(Integrator, RejectsMeaninglessSettings) {
  LinearSystem system(1.0);
  std::vector<double> y = {1.0, 0.0, 1.0};
  Collector collector;
  IntegratorSettings settings;
  EXPECT_THROW(integrate(system, y, 0.0, {}, settings, collector), InputError);
  EXPECT_THROW(integrate(system, y, 1.0, {0.5, 2.0}, settings, collector), InputError);
  EXPECT_THROW(integrate(system, y, 0.0, {2.0, 1.0}, settings, collector), InputError);
  settings.relative_tolerance = 0.0;
  EXPECT_THROW(integrate(system, y, 0.0, {1.0}, settings, collector), InputError);
  EXPECT_THROW(integration_method_from_string("euler"), InputError);
}

}  // namespace
}  // namespace fibreflow
