// The Odeint methods (integrator.hpp): cash-karp54, dopri5 and rosenbrock4.
// Boost 1.74's uBLAS, which rosenbrock4 uses, calls
// std::allocator::construct, removed in C++20: this file is compiled as
// C++17 (src/CMakeLists.txt), and what it includes must stay C++17-clean.
#include <fmt/format.h>

#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <utility>

#include "fibreflow/base/errors.hpp"
#include "integrate/driver_common.hpp"

namespace fibreflow::detail {
namespace {

namespace odeint = boost::numeric::odeint;
namespace ublas = boost::numeric::ublas;

using UState = ublas::vector<double>;
using UMatrix = ublas::matrix<double>;

/// Odeint's default error checker for the explicit steppers, the maximum
/// over i of |e_i| / (atol + rtol (|x_i| + dt |x'_i|)), with rtol m_i in
/// place of the bracket for a component of fixed magnitude
/// (OdeSystem::tolerance_magnitudes). Without any it is Odeint's, bit for bit.
class ErrorChecker {
 public:
  using value_type = double;
  using algebra_type = odeint::range_algebra;
  using operations_type = odeint::default_operations;

  ErrorChecker(double absolute, double relative, const std::vector<double>& magnitudes)
      : absolute_(absolute), relative_(relative), magnitudes_(&magnitudes) {}

  template <class State, class Deriv, class Err, class Time>
  double error(algebra_type&, const State& x_old, const Deriv& dxdt_old, Err& x_err,
               Time dt) const {
    return error(x_old, dxdt_old, x_err, dt);
  }
  template <class State, class Deriv, class Err, class Time>
  double error(const State& x_old, const Deriv& dxdt_old, Err& x_err, Time dt) const {
    double largest = 0.0;
    for (std::size_t i = 0; i < x_err.size(); ++i) {
      const double m = magnitudes_->empty() ? 0.0 : (*magnitudes_)[i];
      const double size = m > 0.0 ? m : std::abs(x_old[i]) + std::abs(dt) * std::abs(dxdt_old[i]);
      x_err[i] = std::abs(x_err[i]) / (absolute_ + relative_ * size);
      largest = std::max(largest, x_err[i]);
    }
    return largest;
  }

 private:
  double absolute_, relative_;
  const std::vector<double>* magnitudes_;
};

class OdeintDriver final : public Driver {
 public:
  explicit OdeintDriver(const Problem& problem)
      : Driver(problem), jacobian_(static_cast<std::size_t>(counting_.size()) * counting_.size()) {
    if (settings_.method == IntegrationMethod::rosenbrock4 && !system_.is_autonomous())
      throw InputError(
          "integrate: rosenbrock4 (Odeint's RODAS4) is first order when f depends on t (one "
          "time-derivative coefficient of Boost.Odeint's table has the wrong sign); use rodas4");
  }

 private:
  void integrate_from(double dt) override {
    try {
      switch (settings_.method) {
        case IntegrationMethod::cash_karp54:
          run_cash_karp(dt);
          break;
        case IntegrationMethod::dopri5:
          run_dopri5(dt);
          break;
        case IntegrationMethod::rosenbrock4:
          run_rosenbrock4(dt);
          break;
        default:
          throw std::logic_error("integrate: not an Odeint method");
      }
    } catch (const odeint::odeint_error& error) {
      fail(fmt::format("step size control failed ({})", error.what()), failure_time_, y_);
    }
  }

  ErrorChecker checker() const {
    return {settings_.absolute_tolerance, settings_.relative_tolerance, magnitude_};
  }

  auto explicit_system() {
    return
        [this](const State& x, State& dxdt, double t) { counting_.rhs(x.data(), t, dxdt.data()); };
  }

  /// Odeint's Jacobian call: J and df/dt at (y, t). f(y, t) comes from the
  /// last evaluation when that was at the same point (Odeint evaluates f
  /// just before), else it is evaluated.
  void jacobian(const UState& y, UMatrix& J, double t, UState& dfdt) {
    const int n = counting_.size();
    State f0(n);
    if (const double* cached = counting_.last_rhs_at(&y[0], t)) {
      std::copy(cached, cached + n, f0.begin());
    } else {
      counting_.rhs(&y[0], t, f0.data());
    }
    counting_.jacobian(&y[0], t, f0.data(), jacobian_.data());
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) J(i, j) = jacobian_[i + n * j];
    counting_.time_derivative(&y[0], t, f0.data(), &dfdt[0]);
  }

  // Cash-Karp: controlled steps, shortened to land on each output time.
  void run_cash_karp(double dt) {
    odeint::controlled_runge_kutta<odeint::runge_kutta_cash_karp54<State>, ErrorChecker> stepper(
        checker(), odeint::default_step_adjuster<double, double>(
                       settings_.max_step > 0.0 ? settings_.max_step : 0.0));
    auto sys = explicit_system();
    double t = t0_;
    failure_time_ = t;
    for (; outputs_remain(); ++next_) {
      const double target = outputs_[next_];
      while (t < target) {
        const double remaining = target - t;
        const bool clipped = dt >= remaining;
        double h = clipped ? remaining : dt;
        const double t_before = t;
        const State y_before = y_;
        const auto result = stepper.try_step(sys, y_, t, h);
        if (result == odeint::success) {
          if (clipped) t = target;  // land exactly, not one rounding off
          dt = clipped ? std::max(h, dt) : h;
          accepted(t, t - t_before, dt);
          if (observer_.locates_events()) {
            // Cubic Hermite interpolation from both ends' states and slopes
            // (two extra right-hand sides per step, only when locating).
            const int n = counting_.size();
            State f0(n), f1(n);
            counting_.rhs(y_before.data(), t_before, f0.data());
            counting_.rhs(y_.data(), t, f1.data());
            const State y_after = y_;
            const double t_after = t;
            auto dense = [=](double time, State& out) {
              hermite(t_before, t_after, y_before, f0, y_after, f1, time, out);
            };
            if (event_in_step(t_before, t_after, dense, dt)) return;
          }
        } else {
          dt = h;  // Odeint's shortened step
          rejected(dt, t);
        }
      }
      observer_.at_output(target, y_, dt);
    }
  }

  /// Odeint's dense-output steppers (dopri5, rosenbrock4, whose states are
  /// of type Vector): one step at a time, each step's event search and
  /// outputs from the stepper's interpolant; y_ is left at the end time,
  /// not at the end of the last (overshooting) step.
  template <class Vector, class Stepper, class System>
  void dense_loop(Stepper& stepper, const System& sys, double dt) {
    Vector start(y_.size()), scratch(y_.size());
    std::copy(y_.begin(), y_.end(), start.begin());
    stepper.initialize(start, t0_, dt);
    auto dense = [&](double time, State& out) {
      stepper.calc_state(time, scratch);
      out.assign(scratch.begin(), scratch.end());
    };
    failure_time_ = t0_;
    while (outputs_remain()) {
      const double t_before = stepper.current_time();
      stepper.do_step(sys);
      const double t_now = stepper.current_time();
      std::copy(stepper.current_state().begin(), stepper.current_state().end(), y_.begin());
      accepted(t_now, t_now - t_before, stepper.current_time_step());
      if (event_in_step(t_before, t_now, dense, stepper.current_time_step())) return;
      // Every output from the interpolant, at the step's end too.
      deliver_outputs(t_now, dense, nullptr, stepper.current_time_step());
    }
    dense(t_end_, y_);
  }

  void run_dopri5(double dt) {
    const double max_dt = settings_.max_step > 0.0 ? settings_.max_step : 0.0;
    using Controlled =
        odeint::controlled_runge_kutta<odeint::runge_kutta_dopri5<State>, ErrorChecker,
                                       odeint::default_step_adjuster<double, double>,
                                       odeint::initially_resizer,
                                       odeint::explicit_error_stepper_fsal_tag>;
    odeint::dense_output_runge_kutta<Controlled> stepper(
        Controlled(checker(), odeint::default_step_adjuster<double, double>(max_dt)));
    const long evaluations_before = counting_.stats.rhs_evaluations;
    dense_loop<State>(stepper, explicit_system(), dt);
    // Each dopri5 attempt costs 6 new evaluations (FSAL) plus 1 to start.
    const long attempts = (counting_.stats.rhs_evaluations - evaluations_before - 1) / 6;
    counting_.stats.rejected_steps = std::max(0L, attempts - counting_.stats.accepted_steps);
  }

  void run_rosenbrock4(double dt) {
    const double max_dt = settings_.max_step > 0.0 ? settings_.max_step : 0.0;
    auto stepper =
        odeint::make_dense_output(settings_.absolute_tolerance, settings_.relative_tolerance,
                                  max_dt, odeint::rosenbrock4<double>());
    auto deriv = [this](const UState& x, UState& dxdt, double t) {
      counting_.rhs(&x[0], t, &dxdt[0]);
    };
    auto jacobi = [this](const UState& x, UMatrix& J, double t, UState& dfdt) {
      jacobian(x, J, t, dfdt);
    };
    dense_loop<UState>(stepper, std::make_pair(deriv, jacobi), dt);
    // Each attempted step takes one Jacobian.
    counting_.stats.rejected_steps =
        std::max(0L, counting_.stats.jacobian_evaluations - counting_.stats.accepted_steps);
  }

  State jacobian_;  // column-major scratch
};

}  // namespace

std::unique_ptr<Driver> make_odeint_driver(const Problem& problem) {
  return std::make_unique<OdeintDriver>(problem);
}

}  // namespace fibreflow::detail
