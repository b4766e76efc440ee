// What the drivers of integrate() (integrator.hpp) share, one driver per
// family of methods: Odeint's steppers (odeint_driver.cpp, compiled as
// C++17 for Boost.uBLAS), the Rosenbrock methods on Eigen
// (rosenbrock_driver.cpp) and SUNDIALS CVODE (cvode_driver.cpp). The shared
// part holds the checked inputs, the counted right-hand side and its
// Jacobians, the starting step, the checks after accepted and rejected
// steps, event location and the delivery of output times. Internal to the
// library; C++17-clean, as odeint_driver.cpp includes it.
#pragma once

#include <algorithm>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow::detail {

using State = std::vector<double>;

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

  /// f(y, t) when the last evaluation was at exactly (y, t), else null.
  const double* last_rhs_at(const double* y, double t) const {
    const bool cached = have_last_ && t == last_t_ && std::equal(last_y_.begin(), last_y_.end(), y);
    return cached ? last_f_.data() : nullptr;
  }

  /// J = df/dy at (y, t) (column-major), with f0 = f(y, t) given: the
  /// system's own Jacobian, or forward differences with
  /// h_j = sqrt(eps) max(|y_j|, 1) (the state is scaled to O(1), fibre
  /// lengths, so 1 is its natural size). With `exact`, a system's
  /// approximate Jacobian (OdeSystem::jacobian_is_exact) is differenced
  /// instead.
  void jacobian(const double* y, double t, const double* f0, double* J, bool exact = true);

  /// df/dt at (y, t), with f0 = f(y, t) given, by a forward difference in
  /// t of sqrt(eps) times the larger of |t| and the run's span (near t = 0
  /// an increment relative to t alone would be lost in rounding); zero for
  /// autonomous systems.
  void time_derivative(const double* y, double t, const double* f0, double* dfdt);

  int size() const { return n_; }
  IntegrationStats stats;
  double time_scale = 1.0;  // s: the span of the run

 private:
  OdeSystem& system_;
  int n_;
  State last_y_, last_f_, shifted_, f_shift_;
  double last_t_ = 0.0;
  bool have_last_ = false;
};

/// The cubic Hermite interpolant of a step [t0, t1] from both ends'
/// states and slopes (order 3), at `time`, into `out`.
template <class A, class B, class C, class D>
void hermite(double t0, double t1, const A& y0, const B& f0, const C& y1, const D& f1, double time,
             State& out) {
  const double span = t1 - t0;
  const double u = (time - t0) / span;
  const double h00 = (1 + 2 * u) * (1 - u) * (1 - u), h10 = u * (1 - u) * (1 - u);
  const double h01 = u * u * (3 - 2 * u), h11 = u * u * (u - 1);
  const int n = static_cast<int>(y0.size());
  out.resize(n);
  for (int i = 0; i < n; ++i)
    out[i] = h00 * y0[i] + h10 * span * f0[i] + h01 * y1[i] + h11 * span * f1[i];
}

/// The arguments of one integrate() call.
struct Problem {
  OdeSystem& system;
  State& y;
  double t0;
  const std::vector<double>& outputs;
  const IntegratorSettings& settings;
  IntegrationObserver& observer;
};

/// One integrate() call. The base checks the inputs and runs the parts
/// every method shares; a driver (one per family of methods) implements
/// integrate_from(), which steps from t0 to the end time, keeps y at the
/// last accepted step and delivers the outputs as it passes them.
class Driver {
 public:
  /// Throws std::invalid_argument for inputs that make no sense.
  explicit Driver(const Problem& problem);
  virtual ~Driver() = default;
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  /// Delivers the outputs at t0, then integrates through the rest; turns a
  /// failure raised by the system inside a trial step into one reported at
  /// the last point reached.
  IntegrationStats run();
  const IntegrationStats& statistics() const { return counting_.stats; }

 protected:
  /// Steps from t0 with a first trial step dt until every output time is
  /// delivered or an event ends the run.
  virtual void integrate_from(double dt) = 0;

  /// Hairer, Norsett & Wanner's starting step: 0.01 ||y|| / ||f|| in the
  /// tolerance-weighted norm (with m_i for |y_i| where the magnitude is
  /// fixed), capped by the span and the user's maximum.
  double initial_step();

  void check_finite(double t, const State& y);

  /// The error weight's denominator of component i between the values a
  /// and b (a step's two ends): atol + rtol max(|a|, |b|), or atol + rtol
  /// m_i for a component with a fixed magnitude
  /// (OdeSystem::tolerance_magnitudes).
  double error_scale(int i, double a, double b) const {
    const double m = magnitude(i);
    return settings_.absolute_tolerance +
           settings_.relative_tolerance * (m > 0.0 ? m : std::max(std::abs(a), std::abs(b)));
  }
  /// Component i's fixed magnitude, 0 where it is measured against itself.
  double magnitude(int i) const { return magnitude_.empty() ? 0.0 : magnitude_[i]; }
  /// Whether some component's relative tolerance is of a fixed magnitude.
  bool has_fixed_magnitudes() const { return !magnitude_.empty(); }

  /// Throws NumericalFailure at (t, y), marked as final so that run()
  /// passes it on unchanged.
  [[noreturn]] void fail(const std::string& reason, double t, const State& y);

  /// After an accepted step of `taken` ending at t, with y_ updated and the
  /// step `proposed` for next: counts it, checks the state, the step budget
  /// and the next step's size, and tells the observer.
  void accepted(double t, double taken, double proposed);

  /// After a rejected attempt at t, with the step `retry` to try next:
  /// counts it and fails on step size underflow or too many rejections.
  void rejected(double retry, double t);

  /// Whether anything will look inside the step ending at t_new: an event
  /// search, or an output time before its end.
  bool looks_inside(double t_new) const {
    return observer_.locates_events() || (next_ < outputs_.size() && outputs_[next_] < t_new);
  }

  /// Asks the observer for an event in the step [t0, t1] (t1 capped at the
  /// end time) interpolated by `state`; when it finds one, delivers the
  /// outputs before it, leaves its state in y_, records it and returns true.
  bool event_in_step(double t0, double t1, const std::function<void(double, State&)>& state,
                     double step_size);

  /// Delivers each output time due up to and including t, the end of an
  /// accepted step: its state from the step's interpolant `state(time,
  /// out)`, or, at t itself, `state_at_t` when given (the step's own end
  /// state, exact where the interpolant may differ in rounding); each
  /// checked finite and reported with `step_size`.
  template <class Dense>
  void deliver_outputs(double t, const Dense& state, const double* state_at_t, double step_size) {
    while (next_ < outputs_.size() && outputs_[next_] <= t) {
      if (state_at_t && outputs_[next_] == t) {
        std::copy(state_at_t, state_at_t + y_out_.size(), y_out_.begin());
      } else {
        state(outputs_[next_], y_out_);
      }
      check_finite(outputs_[next_], y_out_);
      observer_.at_output(outputs_[next_], y_out_, step_size);
      ++next_;
    }
  }

  bool outputs_remain() const { return next_ < outputs_.size(); }

  OdeSystem& system_;
  CountingSystem counting_;
  State& y_;  // the state at the last accepted step
  double t0_;
  const std::vector<double>& outputs_;
  const IntegratorSettings& settings_;
  IntegrationObserver& observer_;
  std::size_t next_ = 0;  // the first output time not yet delivered
  double t_end_ = 0.0;
  double span_ = 0.0;
  double min_step_ = 0.0;
  double failure_time_ = 0.0;  // where a failure inside a trial step is reported
  // The system's tolerance_magnitudes(), empty when none is fixed.
  std::vector<double> magnitude_;

 private:
  State y_out_;  // the state at an output time
  bool failure_is_final_ = false;
};

// The drivers, by family (the files named above).
std::unique_ptr<Driver> make_odeint_driver(const Problem& problem);
std::unique_ptr<Driver> make_rosenbrock_driver(const Problem& problem);
std::unique_ptr<Driver> make_cvode_driver(const Problem& problem);

}  // namespace fibreflow::detail
