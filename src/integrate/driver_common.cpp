#include "integrate/driver_common.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "fibreflow/base/errors.hpp"

namespace fibreflow::detail {

void CountingSystem::jacobian(const double* y, double t, const double* f0, double* J, bool exact) {
  ++stats.jacobian_evaluations;
  if ((!exact || system_.jacobian_is_exact()) && system_.jacobian(y, t, J)) {
    ++stats.analytic_jacobians;
    return;
  }
  const double root_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  std::copy(y, y + n_, shifted_.begin());
  for (int j = 0; j < n_; ++j) {
    const double h = root_eps * std::max(std::abs(shifted_[j]), 1.0);
    const double saved = shifted_[j];
    shifted_[j] = saved + h;
    const double actual_h = shifted_[j] - saved;
    system_.rhs(shifted_.data(), t, f_shift_.data());
    ++stats.rhs_evaluations;
    for (int i = 0; i < n_; ++i) J[i + n_ * j] = (f_shift_[i] - f0[i]) / actual_h;
    shifted_[j] = saved;
  }
}

void CountingSystem::time_derivative(const double* y, double t, const double* f0, double* dfdt) {
  if (system_.is_autonomous()) {
    std::fill(dfdt, dfdt + n_, 0.0);
    return;
  }
  const double ht =
      std::sqrt(std::numeric_limits<double>::epsilon()) * std::max(std::abs(t), time_scale);
  system_.rhs(y, t + ht, f_shift_.data());
  ++stats.rhs_evaluations;
  for (int i = 0; i < n_; ++i) dfdt[i] = (f_shift_[i] - f0[i]) / ht;
}

namespace {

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

}  // namespace

Driver::Driver(const Problem& problem)
    : system_(problem.system),
      counting_(problem.system),
      y_(problem.y),
      t0_(problem.t0),
      outputs_(problem.outputs),
      settings_(problem.settings),
      observer_(problem.observer),
      y_out_(problem.y.size()) {
  if (static_cast<int>(y_.size()) != system_.size())
    throw std::invalid_argument("integrate: state size does not match the system");
  if (outputs_.empty()) throw InputError("integrate: no output times");
  if (!std::is_sorted(outputs_.begin(), outputs_.end()) || outputs_.front() < t0_)
    throw InputError("integrate: output times must be sorted and >= t0");
  if (!(settings_.relative_tolerance > 0.0) || !(settings_.absolute_tolerance > 0.0))
    throw InputError("integrate: tolerances must be positive");
  magnitude_ = system_.tolerance_magnitudes();
  if (!magnitude_.empty() && magnitude_.size() != y_.size())
    throw std::invalid_argument("integrate: tolerance magnitudes do not match the state");
  for (double m : magnitude_)
    if (!(m >= 0.0) || !std::isfinite(m))
      throw std::invalid_argument("integrate: a tolerance magnitude is negative or not finite");
  if (std::all_of(magnitude_.begin(), magnitude_.end(), [](double m) { return m == 0.0; }))
    magnitude_.clear();
  t_end_ = outputs_.back();
  span_ = t_end_ - t0_;
  if (span_ > 0.0) counting_.time_scale = span_;
  min_step_ = minimum_step(t0_, t_end_);
}

IntegrationStats Driver::run() {
  while (next_ < outputs_.size() && outputs_[next_] <= t0_) {
    observer_.at_output(outputs_[next_], y_, 0.0);
    ++next_;
  }
  if (next_ == outputs_.size()) return counting_.stats;
  check_finite(t0_, y_);
  const double dt0 = initial_step();
  try {
    integrate_from(dt0);
  } catch (const NumericalFailure& failure) {
    if (failure_is_final_) throw;
    // Raised by the system inside a trial step: report it at the last
    // point of the solution reached, which is a valid state, and say
    // where the trial was.
    fail(fmt::format("{} (in a trial step, evaluating at t = {:.9g} s)", failure.reason(),
                     failure.time()),
         failure_time_, y_);
  }
  if (!counting_.stats.stopped_by_event) counting_.stats.end_time = t_end_;
  return counting_.stats;
}

double Driver::initial_step() {
  if (settings_.initial_step > 0.0) return std::min(settings_.initial_step, span_);
  const int n = counting_.size();
  State f(n);
  counting_.rhs(y_.data(), t0_, f.data());
  double d0 = 0.0, d1 = 0.0;
  for (int i = 0; i < n; ++i) {
    // A component of fixed magnitude has that size, whatever its value.
    const double size = magnitude(i) > 0.0 ? magnitude(i) : y_[i];
    const double scale = error_scale(i, y_[i], y_[i]);
    d0 += (size / scale) * (size / scale);
    d1 += (f[i] / scale) * (f[i] / scale);
  }
  double h = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 * span_ : 0.01 * std::sqrt(d0 / d1);
  h = std::min(h, span_);
  if (settings_.max_step > 0.0) h = std::min(h, settings_.max_step);
  return std::max(h, 10.0 * min_step_);
}

void Driver::check_finite(double t, const State& y) {
  for (double v : y)
    if (!std::isfinite(v)) fail("non-finite state", t, y);
}

void Driver::fail(const std::string& reason, double t, const State& y) {
  failure_is_final_ = true;
  throw NumericalFailure(reason, t, system_.physical_state(y.data()));
}

void Driver::accepted(double t, double taken, double proposed) {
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

void Driver::rejected(double retry, double t) {
  ++counting_.stats.rejected_steps;
  if (retry < min_step_) fail(fmt::format("step size underflow (dt = {:.3g} s)", retry), t, y_);
  if (counting_.stats.rejected_steps > settings_.max_steps) fail("too many rejected steps", t, y_);
}

bool Driver::event_in_step(double t0, double t1, const std::function<void(double, State&)>& state,
                           double step_size) {
  if (!observer_.locates_events()) return false;
  const CallableInterpolant step(t0, std::min(t1, t_end_), state);
  const double event = observer_.locate_event(step);
  if (!(event >= 0.0)) return false;
  // The outputs before the event, from the interpolant the observer has
  // just searched (not checked for finiteness, unlike deliver_outputs()).
  State y_out(y_.size());
  while (next_ < outputs_.size() && outputs_[next_] < event) {
    state(outputs_[next_], y_out);
    observer_.at_output(outputs_[next_], y_out, step_size);
    ++next_;
  }
  state(event, y_);
  counting_.stats.stopped_by_event = true;
  counting_.stats.end_time = event;
  next_ = outputs_.size();
  return true;
}

}  // namespace fibreflow::detail
