#include "fibreflow/integrator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

#include "fibreflow/errors.hpp"

namespace fibreflow {
namespace odeint = boost::numeric::odeint;
namespace ublas = boost::numeric::ublas;

std::string to_string(IntegrationMethod method) {
  switch (method) {
    case IntegrationMethod::cash_karp54:
      return "cash-karp54";
    case IntegrationMethod::dopri5:
      return "dopri5";
    case IntegrationMethod::rosenbrock4:
      return "rosenbrock4";
  }
  return "unknown";
}

IntegrationMethod integration_method_from_string(const std::string& name) {
  if (name == "cash-karp54") return IntegrationMethod::cash_karp54;
  if (name == "dopri5") return IntegrationMethod::dopri5;
  if (name == "rosenbrock4") return IntegrationMethod::rosenbrock4;
  throw std::invalid_argument(fmt::format(
      "unknown integration method '{}' (expected cash-karp54, dopri5 or rosenbrock4)", name));
}

namespace {

using State = std::vector<double>;
using UState = ublas::vector<double>;
using UMatrix = ublas::matrix<double>;

/// Counts evaluations and remembers the last f(y, t), so the Jacobian taken
/// right after f at the same point does not evaluate it again.
class CountingSystem {
 public:
  explicit CountingSystem(OdeSystem& system)
      : system_(system), n_(system.size()), last_y_(n_), last_f_(n_), shifted_(n_), f_shift_(n_) {}

  void rhs(const double* y, double t, double* dydt) {
    system_.rhs(y, t, dydt);
    ++stats.rhs_evaluations;
    std::copy(y, y + n_, last_y_.begin());
    std::copy(dydt, dydt + n_, last_f_.begin());
    last_t_ = t;
    have_last_ = true;
  }

  // J_ij = df_i/dy_j by forward differences with h_j = sqrt(eps) max(|y_j|, 1):
  // the state is scaled to O(1) (fibre lengths), so 1 is its natural size.
  void jacobian(const UState& y, UMatrix& J, double t, UState& dfdt) {
    ++stats.jacobian_evaluations;
    const bool cached =
        have_last_ && t == last_t_ && std::equal(last_y_.begin(), last_y_.end(), &y[0]);
    State f0(n_);
    if (cached) {
      f0 = last_f_;
    } else {
      rhs(&y[0], t, f0.data());
    }
    const double root_eps = std::sqrt(std::numeric_limits<double>::epsilon());
    std::copy(&y[0], &y[0] + n_, shifted_.begin());
    for (int j = 0; j < n_; ++j) {
      const double h = root_eps * std::max(std::abs(shifted_[j]), 1.0);
      const double saved = shifted_[j];
      shifted_[j] = saved + h;
      const double actual_h = shifted_[j] - saved;
      system_.rhs(shifted_.data(), t, f_shift_.data());
      ++stats.rhs_evaluations;
      for (int i = 0; i < n_; ++i) J(i, j) = (f_shift_[i] - f0[i]) / actual_h;
      shifted_[j] = saved;
    }
    if (system_.is_autonomous()) {
      for (int i = 0; i < n_; ++i) dfdt[i] = 0.0;
    } else {
      const double ht = root_eps * std::max(std::abs(t), 1e-6);
      system_.rhs(shifted_.data(), t + ht, f_shift_.data());
      ++stats.rhs_evaluations;
      for (int i = 0; i < n_; ++i) dfdt[i] = (f_shift_[i] - f0[i]) / ht;
    }
  }

  int size() const { return n_; }
  IntegrationStats stats;

 private:
  OdeSystem& system_;
  int n_;
  State last_y_, last_f_, shifted_, f_shift_;
  double last_t_ = 0.0;
  bool have_last_ = false;
};

/// A StepInterpolant over a callable state(t, y).
class CallableInterpolant final : public StepInterpolant {
 public:
  CallableInterpolant(double t0, double t1, std::function<void(double, State&)> state)
      : t0_(t0), t1_(t1), state_(std::move(state)) {}
  double t_begin() const override { return t0_; }
  double t_end() const override { return t1_; }
  void state(double t, State& y) const override { state_(t, y); }

 private:
  double t0_, t1_;
  std::function<void(double, State&)> state_;
};

class Run {
 public:
  Run(OdeSystem& system, State& y, double t0, const std::vector<double>& outputs,
      const IntegratorSettings& settings, IntegrationObserver& observer)
      : system_(system),
        counting_(system),
        y_(y),
        t0_(t0),
        outputs_(outputs),
        settings_(settings),
        observer_(observer) {
    if (static_cast<int>(y.size()) != system.size())
      throw std::invalid_argument("integrate: state size does not match the system");
    if (outputs.empty()) throw std::invalid_argument("integrate: no output times");
    if (!std::is_sorted(outputs.begin(), outputs.end()) || outputs.front() < t0)
      throw std::invalid_argument("integrate: output times must be sorted and >= t0");
    if (!(settings.relative_tolerance > 0.0) || !(settings.absolute_tolerance > 0.0))
      throw std::invalid_argument("integrate: tolerances must be positive");
    t_end_ = outputs.back();
    span_ = t_end_ - t0;
    min_step_ = 1e-13 * std::max({span_, std::abs(t0), std::abs(t_end_)});
  }

  IntegrationStats run() {
    std::size_t next = 0;
    while (next < outputs_.size() && outputs_[next] <= t0_) {
      observer_.at_output(outputs_[next], y_, 0.0);
      ++next;
    }
    if (next == outputs_.size()) return counting_.stats;
    check_finite(t0_, y_);
    const double dt0 = initial_step();
    try {
      switch (settings_.method) {
        case IntegrationMethod::cash_karp54:
          run_cash_karp(next, dt0);
          break;
        case IntegrationMethod::dopri5:
          run_dopri5(next, dt0);
          break;
        case IntegrationMethod::rosenbrock4:
          run_rosenbrock(next, dt0);
          break;
      }
    } catch (const NumericalFailure& failure) {
      if (failure_is_final_) throw;
      // Raised by the system inside a trial step: report it at the last
      // point of the solution reached, which is a valid state, and say
      // where the trial was.
      fail(fmt::format("{} (in a trial step, evaluating at t = {:.9g} s)", failure.reason(),
                       failure.time()),
           failure_time_, y_);
    } catch (const odeint::odeint_error& error) {
      fail(fmt::format("step size control failed ({})", error.what()), failure_time_, y_);
    }
    if (!counting_.stats.stopped_by_event) counting_.stats.end_time = t_end_;
    return counting_.stats;
  }

  // Asks the observer for an event in the step [t0, t1]; when it finds one,
  // delivers the outputs up to it, leaves its state in y and returns true.
  bool event_in_step(double t0, double t1, const std::function<void(double, State&)>& state,
                     std::size_t& next, double step_size) {
    if (!observer_.locates_events()) return false;
    const CallableInterpolant step(t0, std::min(t1, t_end_), state);
    const double event = observer_.locate_event(step);
    if (!(event >= 0.0)) return false;
    State y_out(y_.size());
    while (next < outputs_.size() && outputs_[next] < event) {
      state(outputs_[next], y_out);
      observer_.at_output(outputs_[next], y_out, step_size);
      ++next;
    }
    state(event, y_);
    counting_.stats.stopped_by_event = true;
    counting_.stats.end_time = event;
    next = outputs_.size();
    return true;
  }

 private:
  // Hairer, Norsett & Wanner's starting step: 0.01 ||y|| / ||f|| in the
  // tolerance-weighted norm, capped by the span and the user's maximum.
  double initial_step() {
    if (settings_.initial_step > 0.0) return std::min(settings_.initial_step, span_);
    const int n = counting_.size();
    State f(n);
    counting_.rhs(y_.data(), t0_, f.data());
    double d0 = 0.0, d1 = 0.0;
    for (int i = 0; i < n; ++i) {
      const double scale =
          settings_.absolute_tolerance + settings_.relative_tolerance * std::abs(y_[i]);
      d0 += (y_[i] / scale) * (y_[i] / scale);
      d1 += (f[i] / scale) * (f[i] / scale);
    }
    double h = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 * span_ : 0.01 * std::sqrt(d0 / d1);
    h = std::min(h, span_);
    if (settings_.max_step > 0.0) h = std::min(h, settings_.max_step);
    return std::max(h, 10.0 * min_step_);
  }

  void check_finite(double t, const State& y) {
    for (double v : y)
      if (!std::isfinite(v)) fail("non-finite state", t, y);
  }

  [[noreturn]] void fail(const std::string& reason, double t, const State& y) {
    failure_is_final_ = true;
    throw NumericalFailure(reason, t, system_.physical_state(y.data()));
  }

  // After an accepted step ending at t, with the step proposed for next.
  void accepted(double t, double taken, double proposed) {
    ++counting_.stats.accepted_steps;
    counting_.stats.last_step_size = taken;
    failure_time_ = t;
    check_finite(t, y_);
    if (counting_.stats.accepted_steps > settings_.max_steps)
      fail(fmt::format("more than {} steps (max_steps)", settings_.max_steps), t, y_);
    if (proposed < min_step_)
      fail(fmt::format("step size underflow (dt = {:.3g} s)", proposed), t, y_);
    observer_.after_step(t, y_, taken);
  }

  auto explicit_system() {
    return
        [this](const State& x, State& dxdt, double t) { counting_.rhs(x.data(), t, dxdt.data()); };
  }

  // Cash-Karp: controlled steps, shortened to land on each output time.
  void run_cash_karp(std::size_t next, double dt) {
    auto stepper =
        settings_.max_step > 0.0
            ? odeint::make_controlled(settings_.absolute_tolerance, settings_.relative_tolerance,
                                      settings_.max_step, odeint::runge_kutta_cash_karp54<State>())
            : odeint::make_controlled(settings_.absolute_tolerance, settings_.relative_tolerance,
                                      odeint::runge_kutta_cash_karp54<State>());
    auto sys = explicit_system();
    double t = t0_;
    failure_time_ = t;
    for (; next < outputs_.size(); ++next) {
      const double target = outputs_[next];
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
            auto hermite = [=](double time, State& out) {
              const double span = t_after - t_before;
              const double u = (time - t_before) / span;
              const double h00 = (1 + 2 * u) * (1 - u) * (1 - u), h10 = u * (1 - u) * (1 - u);
              const double h01 = u * u * (3 - 2 * u), h11 = u * u * (u - 1);
              out.resize(n);
              for (int i = 0; i < n; ++i)
                out[i] =
                    h00 * y_before[i] + h10 * span * f0[i] + h01 * y_after[i] + h11 * span * f1[i];
            };
            if (event_in_step(t_before, t_after, hermite, next, dt)) return;
          }
        } else {
          ++counting_.stats.rejected_steps;
          dt = h;
          if (dt < min_step_) fail(fmt::format("step size underflow (dt = {:.3g} s)", dt), t, y_);
          if (counting_.stats.rejected_steps > settings_.max_steps)
            fail("too many rejected steps", t, y_);
        }
      }
      observer_.at_output(target, y_, dt);
    }
  }

  template <class Stepper, class System>
  void dense_loop(Stepper& stepper, System&& sys, std::size_t next, double dt) {
    stepper.initialize(y_, t0_, dt);
    State y_out(y_.size());
    failure_time_ = t0_;
    while (next < outputs_.size()) {
      const double t_before = stepper.current_time();
      stepper.do_step(sys);
      const double t_now = stepper.current_time();
      y_ = stepper.current_state();
      accepted(t_now, t_now - t_before, stepper.current_time_step());
      auto dense = [&](double time, State& out) {
        out.resize(y_.size());
        stepper.calc_state(time, out);
      };
      if (event_in_step(t_before, t_now, dense, next, stepper.current_time_step())) return;
      while (next < outputs_.size() && outputs_[next] <= t_now) {
        stepper.calc_state(outputs_[next], y_out);
        check_finite(outputs_[next], y_out);
        observer_.at_output(outputs_[next], y_out, stepper.current_time_step());
        ++next;
      }
    }
    // Leave y at the end time, not at the end of the last (overshooting) step.
    stepper.calc_state(t_end_, y_);
  }

  void run_dopri5(std::size_t next, double dt) {
    const double max_dt = settings_.max_step > 0.0 ? settings_.max_step : 0.0;
    auto stepper =
        odeint::make_dense_output(settings_.absolute_tolerance, settings_.relative_tolerance,
                                  max_dt, odeint::runge_kutta_dopri5<State>());
    const long evaluations_before = counting_.stats.rhs_evaluations;
    dense_loop(stepper, explicit_system(), next, dt);
    // Each dopri5 attempt costs 6 new evaluations (FSAL) plus 1 to start.
    const long attempts = (counting_.stats.rhs_evaluations - evaluations_before - 1) / 6;
    counting_.stats.rejected_steps = std::max(0L, attempts - counting_.stats.accepted_steps);
  }

  void run_rosenbrock(std::size_t next, double dt) {
    const double max_dt = settings_.max_step > 0.0 ? settings_.max_step : 0.0;
    auto stepper =
        odeint::make_dense_output(settings_.absolute_tolerance, settings_.relative_tolerance,
                                  max_dt, odeint::rosenbrock4<double>());
    auto deriv = [this](const UState& x, UState& dxdt, double t) {
      counting_.rhs(&x[0], t, &dxdt[0]);
    };
    auto jacobi = [this](const UState& x, UMatrix& J, double t, UState& dfdt) {
      counting_.jacobian(x, J, t, dfdt);
    };
    UState y(y_.size());
    std::copy(y_.begin(), y_.end(), y.begin());
    stepper.initialize(y, t0_, dt);
    UState y_out(y_.size());
    State y_report(y_.size());
    failure_time_ = t0_;
    while (next < outputs_.size()) {
      const double t_before = stepper.current_time();
      stepper.do_step(std::make_pair(deriv, jacobi));
      const double t_now = stepper.current_time();
      std::copy(stepper.current_state().begin(), stepper.current_state().end(), y_.begin());
      accepted(t_now, t_now - t_before, stepper.current_time_step());
      auto dense = [&](double time, State& out) {
        UState u(y_.size());
        stepper.calc_state(time, u);
        out.assign(u.begin(), u.end());
      };
      if (event_in_step(t_before, t_now, dense, next, stepper.current_time_step())) {
        counting_.stats.rejected_steps =
            std::max(0L, counting_.stats.jacobian_evaluations - counting_.stats.accepted_steps);
        return;
      }
      while (next < outputs_.size() && outputs_[next] <= t_now) {
        stepper.calc_state(outputs_[next], y_out);
        std::copy(y_out.begin(), y_out.end(), y_report.begin());
        check_finite(outputs_[next], y_report);
        observer_.at_output(outputs_[next], y_report, stepper.current_time_step());
        ++next;
      }
    }
    stepper.calc_state(t_end_, y_out);
    std::copy(y_out.begin(), y_out.end(), y_.begin());
    // Each attempted step takes one Jacobian.
    counting_.stats.rejected_steps =
        std::max(0L, counting_.stats.jacobian_evaluations - counting_.stats.accepted_steps);
  }

  OdeSystem& system_;
  CountingSystem counting_;
  State& y_;
  double t0_;
  const std::vector<double>& outputs_;
  const IntegratorSettings& settings_;
  IntegrationObserver& observer_;
  double t_end_ = 0.0;
  double span_ = 0.0;
  double min_step_ = 0.0;
  double failure_time_ = 0.0;
  bool failure_is_final_ = false;
};

}  // namespace

IntegrationStats integrate(OdeSystem& system, std::vector<double>& y, double t0,
                           const std::vector<double>& output_times,
                           const IntegratorSettings& settings, IntegrationObserver& observer) {
  Run run(system, y, t0, output_times, settings, observer);
  return run.run();
}

}  // namespace fibreflow
