// Time integration of y' = f(y, t) with adaptive steps (docs/numerics.md).
//
// The system, the stepper and the observers are separate pieces: changing
// the method is one setting and never touches the physics.
//   rodas4       Hairer & Wanner's RODAS4 (6 stages, order 4(3), L-stable,
//                stiffly accurate) on Eigen, error in the RMS norm (as
//                Hairer's codes and SciPy); dense output. The default.
//   ros4         Hairer & Wanner's ROS4, L-stable set (4 stages, 3 right-
//                hand sides, order 4(3)), the same step control, Hermite
//                dense output: cheaper rejected steps, so faster where f is
//                only Lipschitz (gridded fields).
//   cvode-bdf    SUNDIALS CVODE's variable-order BDF (orders 1-5) with a
//                dense Newton solve, Jacobian reused over many steps.
//   rosenbrock4  Odeint's implementation of the same RODAS4 (uBLAS linear
//                algebra: the same steps as rodas4, more overhead).
//   cash-karp54  Odeint's Cash-Karp Runge-Kutta 5(4), the thesis's method;
//                steps are shortened to land on output times.
//   dopri5       Odeint's Dormand-Prince 5(4) with dense output.
// The Rosenbrock methods and cvode-bdf take the system's own Jacobian when
// it has one (OdeSystem::jacobian) and difference the right-hand side
// otherwise.
#pragma once

#include <algorithm>
#include <cmath>

#include <string>
#include <vector>

namespace fibreflow {

enum class IntegrationMethod { cash_karp54, dopri5, rosenbrock4, rodas4, cvode_bdf, ros4 };

std::string to_string(IntegrationMethod method);
/// Throws InputError for an unknown name.
IntegrationMethod integration_method_from_string(const std::string& name);

/// A first-order system y' = f(y, t) of fixed size.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int size() const = 0;
  virtual void rhs(const double* y, double t, double* dydt) = 0;
  /// df/dy at (y, t) into `dfdy` (n x n, column-major) when the system can
  /// compute it directly; false leaves it to finite differences of rhs().
  virtual bool jacobian(const double* /*y*/, double /*t*/, double* /*dfdy*/) { return false; }
  /// False when jacobian() gives an approximation: good for the Newton
  /// iterations of a BDF method (cvode-bdf uses it), which only converge
  /// more slowly, but not for a Rosenbrock method, whose order conditions
  /// assume the exact Jacobian (those difference rhs() instead).
  virtual bool jacobian_is_exact() const { return true; }
  /// True when df/dy has stiff, lightly damped oscillations (eigenvalues
  /// far out close to the imaginary axis): BDF above order 2 is not
  /// A-stable there and holds h omega below about one whatever the
  /// tolerance, so cvode-bdf keeps to orders 1 and 2.
  virtual bool has_stiff_oscillations() const { return false; }
  /// True when f does not depend on t explicitly.
  virtual bool is_autonomous() const { return false; }
  /// The size each component's relative tolerance is taken of, where it
  /// is not the component's own value: m_i > 0 for a component with no
  /// natural zero (an orientation, which turning the frame or a full turn
  /// changes), whose error weight is then atol + rtol m_i whatever its
  /// value; 0 for one measured against itself, weighted atol +
  /// rtol |y_i|. Empty (the default): every component against itself.
  /// Every method's error control uses it but rosenbrock4's (Odeint's
  /// controller); every method's first-step guess does.
  virtual std::vector<double> tolerance_magnitudes() const { return {}; }
  /// y expressed in the user's variables, for failure reports.
  virtual std::vector<double> physical_state(const double* y) const { return {y, y + size()}; }
};

/// The default tolerances (docs/numerics.md#default-tolerances). The
/// absolute one bounds each step's error on the scaled state (lengths in
/// fibre lengths, angles in radians): 1e-7 keeps the four thesis slot
/// trajectories within 1e-5 L of a run at 1e-12 and 1e-10, well inside the
/// gridded flow's own error, with H_fcrit and population outcomes as at
/// tighter settings.
inline constexpr double default_relative_tolerance = 1e-6;
inline constexpr double default_absolute_tolerance = 1e-7;

struct IntegratorSettings {
  IntegrationMethod method = IntegrationMethod::rodas4;
  double relative_tolerance = default_relative_tolerance;
  double absolute_tolerance = default_absolute_tolerance;
  double initial_step = 0.0;  // s; 0 chooses one from the tolerances
  double max_step = 0.0;      // s; 0 leaves the step unlimited
  long max_steps = 1'000'000;
};

struct IntegrationStats {
  bool stopped_by_event = false;  // an observer ended the run early
  double end_time = 0.0;          // time the run ended (the event time when stopped)
  long accepted_steps = 0;
  long rejected_steps = 0;
  long rhs_evaluations = 0;       // including those spent on Jacobians
  long jacobian_evaluations = 0;  // Jacobians (Rosenbrock methods), of which
  long analytic_jacobians = 0;    // ... came from OdeSystem::jacobian
  double last_step_size = 0.0;
};

/// The solution over one accepted step, [t_begin, t_end], continuous in t:
/// the method's dense output, or cubic Hermite interpolation for
/// cash-karp54 (fourth-order accurate, from both ends' states and slopes).
class StepInterpolant {
 public:
  virtual ~StepInterpolant() = default;
  virtual double t_begin() const = 0;
  virtual double t_end() const = 0;
  virtual void state(double t, std::vector<double>& y) const = 0;
};

/// Receives the state at each requested output time and after each step.
class IntegrationObserver {
 public:
  virtual ~IntegrationObserver() = default;
  virtual void at_output(double t, const std::vector<double>& y, double step_size) = 0;
  /// Called after every accepted step, e.g. to show progress.
  virtual void after_step(double /*t*/, const std::vector<double>& /*y*/, double /*step_size*/) {}
  /// Event location. When true, locate_event is called after every
  /// accepted step (before its outputs are delivered).
  virtual bool locates_events() const { return false; }
  /// A time in (t_begin, t_end] at which to end the run (its state taken
  /// from the interpolant, outputs up to it delivered), or a negative value
  /// to go on.
  virtual double locate_event(const StepInterpolant& /*step*/) { return -1.0; }
};

/// The smallest step any driver takes on a run from t0 to t_end: 1e-13 of
/// the run (or of its times' magnitude), below which it fails with a
/// step-size underflow.
inline double minimum_step(double t0, double t_end) {
  return 1e-13 * std::max({t_end - t0, std::abs(t0), std::abs(t_end)});
}

/// Integrates from t0 through every time in `output_times` (sorted,
/// >= t0; the last is the end time), calling the observer at each one.
/// `y` holds the initial state and, on return, the state at the end time.
/// Throws NumericalFailure (step size underflow, non-finite state, step
/// budget exhausted, failure inside the system) with the time and state,
/// InputError for settings or times that make no sense.
/// `so_far`: if given, receives the statistics up to a failure or an
/// exception from the observer (an interrupt) before it propagates.
IntegrationStats integrate(OdeSystem& system, std::vector<double>& y, double t0,
                           const std::vector<double>& output_times,
                           const IntegratorSettings& settings, IntegrationObserver& observer,
                           IntegrationStats* so_far = nullptr);

}  // namespace fibreflow
