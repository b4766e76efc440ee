// The Rosenbrock methods on Eigen (integrator.hpp): rodas4 and ros4.
//   W = I/(gamma h) - J,  Y_1 = y,  Y_i = y + sum_j a_ij g_j,
//   W g_i = f(Y_i, t + alpha_i h) + d_i h f_t + sum_j c_ij g_j / h,
// with the Jacobian J and f_t = df/dt taken once per step (a rejected
// attempt retries with the same ones and a shorter h). Error: RMS norm of
// error_i / (atol + rtol max(|y_i|, |y1_i|)), as in Hairer's codes, SciPy
// and Odeint's Rosenbrock controller; step factor 0.9 err^(-1/4) within
// [0.2, 6], at most 1 right after a rejection.
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>

#include "integrate/driver_common.hpp"

namespace fibreflow::detail {
namespace {

/// The inverse of a small matrix by Gauss-Jordan elimination with partial
/// pivoting (row operations on the matrix and on the identity). A zero
/// pivot leaves infinities, which the callers' finiteness checks catch.
template <int N>
void gauss_jordan_inverse(Eigen::Matrix<double, N, N> a, Eigen::Matrix<double, N, N>& inverse) {
  inverse.setIdentity();
  for (int k = 0; k < N; ++k) {
    int p = k;
    for (int i = k + 1; i < N; ++i)
      if (std::abs(a(i, k)) > std::abs(a(p, k))) p = i;
    if (p != k) {
      a.row(k).swap(a.row(p));
      inverse.row(k).swap(inverse.row(p));
    }
    const double reciprocal = 1.0 / a(k, k);
    a.row(k) *= reciprocal;
    inverse.row(k) *= reciprocal;
    for (int i = 0; i < N; ++i) {
      if (i == k) continue;
      const double factor = a(i, k);
      a.row(i) -= factor * a.row(k);
      inverse.row(i) -= factor * inverse.row(k);
    }
  }
}

// g <- A g for an N x N column-major A, at a compile-time size.
template <int N>
void multiply_fixed(const double* a, double* g) {
  const Eigen::Matrix<double, N, 1> product = Eigen::Map<const Eigen::Matrix<double, N, N>>(a) *
                                              Eigen::Map<const Eigen::Matrix<double, N, 1>>(g);
  Eigen::Map<Eigen::Matrix<double, N, 1>> out(g);
  out = product;
}

template <int N>
void invert_fixed(const double* w, double* inverse) {
  Eigen::Matrix<double, N, N> result;
  gauss_jordan_inverse<N>(Eigen::Map<const Eigen::Matrix<double, N, N>>(w), result);
  Eigen::Map<Eigen::Matrix<double, N, N>> out(inverse);
  out = result;
}

/// Solves with the Rosenbrock matrix W, g <- W^{-1} g, once per stage of
/// each attempt. For n = 3..12 (rigid to 9 modes) through the explicit
/// inverse, by Gauss-Jordan at a compile-time size: the solves are then
/// independent matrix-vector products instead of latency-bound
/// substitutions (6 x 6: inverting and 6 products 226 ns, an LU and 6
/// solves 467 ns). Beyond, through Eigen's LU. Only these two kernels are
/// compiled per size; the stepper's vectors keep a run-time size (steppers
/// compiled per size cost minutes of sanitizer build for a few per cent).
class RosenbrockSolver {
 public:
  explicit RosenbrockSolver(int n) : n_(n), w_(n, n), inverse_(n, n), lu_(n) {
    select(std::make_integer_sequence<int, largest - smallest + 1>{});
  }
  /// Forms and factors W = I / gamma_h - J.
  void factor(const Eigen::MatrixXd& jacobian, double gamma_h) {
    w_ = -jacobian;
    w_.diagonal().array() += 1.0 / gamma_h;
    if (invert_) {
      invert_(w_.data(), inverse_.data());
    } else {
      lu_.compute(w_);
    }
  }
  void operator()(Eigen::VectorXd& g) {
    if (multiply_) {
      multiply_(inverse_.data(), g.data());
    } else {
      g = lu_.solve(g).eval();
    }
  }

 private:
  static constexpr int smallest = 3, largest = 12;
  template <int... K>
  void select(std::integer_sequence<int, K...>) {
    ((n_ == smallest + K
          ? (invert_ = &invert_fixed<smallest + K>, multiply_ = &multiply_fixed<smallest + K>, true)
          : false) ||
     ...);
  }
  int n_;
  Eigen::MatrixXd w_, inverse_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  void (*invert_)(const double*, double*) = nullptr;
  void (*multiply_)(const double*, double*) = nullptr;
};

class RosenbrockDriver final : public Driver {
 public:
  using Driver::Driver;

 private:
  void integrate_from(double dt) override {
    if (settings_.method == IntegrationMethod::ros4) {
      run_ros4(dt);
    } else {
      run_rodas4(dt);
    }
  }

  // RODAS4 (Hairer & Wanner, Solving ODEs II, section VI.4; the method of
  // Odeint's rosenbrock4 and of Hairer's rodas.f), on Eigen with the
  // system's Jacobian: 6 stages, order 4, stiffly accurate, with an
  // embedded order-3 solution and an order-3 dense output that cost nothing
  // extra. A step costs 6 right-hand sides, one Jacobian, one inversion of
  // W (RosenbrockSolver):
  //   W = I/(gamma h) - J,  Y_1 = y,  Y_i = y + sum_j a_ij g_j,
  //   W g_i = f(Y_i, t + c_i h) + d_i h f_t + sum_j c_ij g_j / h,
  //   y1 = Y_6 + g_6, error = g_6.
  // Error: RMS norm of g_6,i / (atol + rtol max(|y_i|, |y1_i|)), as in
  // Hairer's codes, SciPy and Odeint's Rosenbrock controller; step factor
  // 0.9 err^(-1/4) within [0.2, 6], at most 1 right after a rejection.
  void run_rodas4(double dt) {
    // Coefficients of Hairer's rodas.f. (Odeint's default_rosenbrock_coefficients
    // have the same values except d4, whose sign is wrong there: with it the
    // method drops to first order when f depends on t. The test
    // Integrator.RosenbrockMethodsConvergeAtFourthOrder shows order 4 here.)
    constexpr double gamma = 0.25;
    constexpr double d1 = 0.25, d2 = -0.1043, d3 = 0.1035, d4 = -0.3620000000000023e-01;
    constexpr double c2 = 0.386, c3 = 0.21, c4 = 0.63;
    constexpr double c21 = -0.5668800000000000e+01, a21 = 0.1544000000000000e+01;
    constexpr double c31 = -0.2430093356833875e+01, c32 = -0.2063599157091915e+00;
    constexpr double a31 = 0.9466785280815826e+00, a32 = 0.2557011698983284e+00;
    constexpr double c41 = -0.1073529058151375e+00, c42 = -0.9594562251023355e+01,
                     c43 = -0.2047028614809616e+02;
    constexpr double a41 = 0.3314825187068521e+01, a42 = 0.2896124015972201e+01,
                     a43 = 0.9986419139977817e+00;
    constexpr double c51 = 0.7496443313967647e+01, c52 = -0.1024680431464352e+02,
                     c53 = -0.3399990352819905e+02, c54 = 0.1170890893206160e+02;
    constexpr double a51 = 0.1221224509226641e+01, a52 = 0.6019134481288629e+01,
                     a53 = 0.1253708332932087e+02, a54 = -0.6878860361058950e+00;
    constexpr double c61 = 0.8083246795921522e+01, c62 = -0.7981132988064893e+01,
                     c63 = -0.3152159432874371e+02, c64 = 0.1631930543123136e+02,
                     c65 = -0.6058818238834054e+01;
    constexpr double e21 = 0.1012623508344586e+02, e22 = -0.7487995877610167e+01,
                     e23 = -0.3480091861555747e+02, e24 = -0.7992771707568823e+01,
                     e25 = 0.1025137723295662e+01;
    constexpr double e31 = -0.6762803392801253e+00, e32 = 0.6087714651680015e+01,
                     e33 = 0.1643084320892478e+02, e34 = 0.2476722511418386e+02,
                     e35 = -0.6594389125716872e+01;

    using Vector = Eigen::VectorXd;
    const int n = counting_.size();
    Vector y = Eigen::Map<const Vector>(y_.data(), n);
    Vector f(n), ft(n), g1(n), g2(n), g3(n), g4(n), g5(n), g6(n), stage(n), y1(n);
    Vector dense3(n), dense4(n);
    Eigen::MatrixXd J(n, n);
    RosenbrockSolver solve(n);
    double t = t0_;
    failure_time_ = t;
    bool rejected_last = false;
    Vector f0(n);
    while (outputs_remain()) {
      counting_.rhs(y.data(), t, f0.data());
      counting_.jacobian(y.data(), t, f0.data(), J.data());
      counting_.time_derivative(y.data(), t, f0.data(), ft.data());
      while (true) {
        const bool last = reaches_end(t, dt);
        const double h = last ? t_end_ - t : dt;
        const double inv_h = 1.0 / h;
        solve.factor(J, gamma * h);
        g1 = f0 + (d1 * h) * ft;
        solve(g1);
        stage = y + a21 * g1;
        counting_.rhs(stage.data(), t + c2 * h, f.data());
        g2 = f + (d2 * h) * ft + (c21 * inv_h) * g1;
        solve(g2);
        stage = y + a31 * g1 + a32 * g2;
        counting_.rhs(stage.data(), t + c3 * h, f.data());
        g3 = f + (d3 * h) * ft + inv_h * (c31 * g1 + c32 * g2);
        solve(g3);
        stage = y + a41 * g1 + a42 * g2 + a43 * g3;
        counting_.rhs(stage.data(), t + c4 * h, f.data());
        g4 = f + (d4 * h) * ft + inv_h * (c41 * g1 + c42 * g2 + c43 * g3);
        solve(g4);
        stage = y + a51 * g1 + a52 * g2 + a53 * g3 + a54 * g4;
        counting_.rhs(stage.data(), t + h, f.data());
        g5 = f + inv_h * (c51 * g1 + c52 * g2 + c53 * g3 + c54 * g4);
        solve(g5);
        stage += g5;
        counting_.rhs(stage.data(), t + h, f.data());
        g6 = f + inv_h * (c61 * g1 + c62 * g2 + c63 * g3 + c64 * g4 + c65 * g5);
        solve(g6);
        y1 = stage + g6;
        const double norm = error_norm(y, y1, g6);
        if (!std::isfinite(norm) || norm > 1.0) {
          dt = after_rejection(h, norm, t);  // the same Jacobian, a shorter step
          rejected_last = true;
          continue;
        }
        const double t_new = last ? t_end_ : t + h;
        dt = next_step(h, norm, rejected_last);
        rejected_last = false;
        std::copy(y1.data(), y1.data() + n, y_.begin());
        accepted(t_new, h, dt);
        // The dense output's coefficients only when something looks inside the step.
        if (looks_inside(t_new)) {
          dense3 = e21 * g1 + e22 * g2 + e23 * g3 + e24 * g4 + e25 * g5;
          dense4 = e31 * g1 + e32 * g2 + e33 * g3 + e34 * g4 + e35 * g5;
        }
        // y(t + s h) = y (1 - s) + s (y1 + (1 - s) (dense3 + s dense4)).
        auto dense = [&, t_before = t](double time, State& out) {
          const double u = (time - t_before) / (t_new - t_before);
          out.resize(n);
          for (int i = 0; i < n; ++i)
            out[i] = (1 - u) * y(i) + u * (y1(i) + (1 - u) * (dense3(i) + u * dense4(i)));
        };
        if (observer_.locates_events() && event_in_step(t, t_new, dense, dt)) return;
        deliver_outputs(t_new, dense, y1.data(), dt);
        y = y1;
        t = t_new;
        break;
      }
    }
  }

  // ROS4 (Hairer & Wanner, Solving ODEs II, section IV.7, with the
  // L-stable coefficient set of their code ros4, gamma = 0.57282): 4
  // stages, order 4, embedded order 3, the 4th stage reusing the 3rd's
  // right-hand side. A step costs 2 new right-hand sides, one Jacobian and
  // one inversion of W, plus f at the step's end, which is the next step's slope
  // and gives a cubic Hermite dense output (order 3, as rodas4's). A
  // rejected attempt costs only 2 right-hand sides: where f is merely
  // Lipschitz (a bilinearly interpolated field, whose gradient jumps at
  // cell edges) and steps are often rejected, this beats rodas4's 5.
  // Same form, error norm and step control as rodas4:
  //   W g_i = f(Y_i, t + alpha_i h) + d_i h f_t + sum_j c_ij g_j / h,
  //   y1 = y + sum_i b_i g_i,  error = sum_i e_i g_i.
  void run_ros4(double dt) {
    constexpr double gamma = 0.57282;
    constexpr double a21 = 2.0, a31 = 1.867943637803922, a32 = 0.2344449711399156;
    constexpr double alpha2 = 1.14564, alpha3 = 0.65521686381559;
    constexpr double c21 = -7.137615036412310;
    constexpr double c31 = 2.580708087951457, c32 = 0.6515950076447975;
    constexpr double c41 = -2.137148994382534, c42 = -0.3214669691237626, c43 = -0.6949742501781779;
    constexpr double b1 = 2.255570073418735, b2 = 0.2870493262186792, b3 = 0.4353179431840180,
                     b4 = 1.093502252409163;
    constexpr double e1 = -0.2815431932141155, e2 = -0.07276199124938920, e3 = -0.1082196201495311,
                     e4 = -1.093502252409163;
    constexpr double d1 = 0.57282, d2 = -1.769193891319233, d3 = 0.7592633437920482,
                     d4 = -0.1049021087100450;

    using Vector = Eigen::VectorXd;
    const int n = counting_.size();
    Vector y = Eigen::Map<const Vector>(y_.data(), n);
    Vector f0(n), f1(n), f(n), ft(n), g1(n), g2(n), g3(n), g4(n), stage(n), y1(n), error(n);
    Eigen::MatrixXd J(n, n);
    RosenbrockSolver solve(n);
    double t = t0_;
    failure_time_ = t;
    bool rejected_last = false;
    counting_.rhs(y.data(), t, f0.data());
    while (outputs_remain()) {
      counting_.jacobian(y.data(), t, f0.data(), J.data());
      counting_.time_derivative(y.data(), t, f0.data(), ft.data());
      while (true) {
        const bool last = reaches_end(t, dt);
        const double h = last ? t_end_ - t : dt;
        const double inv_h = 1.0 / h;
        solve.factor(J, gamma * h);
        g1 = f0 + (d1 * h) * ft;
        solve(g1);
        stage = y + a21 * g1;
        counting_.rhs(stage.data(), t + alpha2 * h, f.data());
        g2 = f + (d2 * h) * ft + (c21 * inv_h) * g1;
        solve(g2);
        stage = y + a31 * g1 + a32 * g2;
        counting_.rhs(stage.data(), t + alpha3 * h, f.data());
        g3 = f + (d3 * h) * ft + inv_h * (c31 * g1 + c32 * g2);
        solve(g3);
        g4 = f + (d4 * h) * ft + inv_h * (c41 * g1 + c42 * g2 + c43 * g3);
        solve(g4);
        y1 = y + b1 * g1 + b2 * g2 + b3 * g3 + b4 * g4;
        error = e1 * g1 + e2 * g2 + e3 * g3 + e4 * g4;
        const double norm = error_norm(y, y1, error);
        if (!std::isfinite(norm) || norm > 1.0) {
          dt = after_rejection(h, norm, t);
          rejected_last = true;
          continue;
        }
        const double t_new = last ? t_end_ : t + h;
        dt = next_step(h, norm, rejected_last);
        rejected_last = false;
        std::copy(y1.data(), y1.data() + n, y_.begin());
        accepted(t_new, h, dt);
        // f at the end: the next step's slope and the dense output's.
        if (t_new < t_end_ || looks_inside(t_new)) counting_.rhs(y1.data(), t_new, f1.data());
        auto dense = [&, t_before = t](double time, State& out) {
          hermite(t_before, t_new, y, f0, y1, f1, time, out);
        };
        if (observer_.locates_events() && event_in_step(t, t_new, dense, dt)) return;
        deliver_outputs(t_new, dense, y1.data(), dt);
        y = y1;
        f0 = f1;
        t = t_new;
        break;
      }
    }
  }

  // Whether a step of dt from t ends the run (it then lands on t_end exactly).
  bool reaches_end(double t, double dt) const { return dt >= (t_end_ - t) * (1.0 - 1e-12); }

  // RMS norm of error_i / (atol + rtol max(|y_i|, |y1_i|)).
  template <class Vector>
  double error_norm(const Vector& y, const Vector& y1, const Vector& error) const {
    const Eigen::Index n = y.size();
    double sum = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double scale = settings_.absolute_tolerance +
                           settings_.relative_tolerance * std::max(std::abs(y(i)), std::abs(y1(i)));
      sum += (error(i) / scale) * (error(i) / scale);
    }
    return std::sqrt(sum / static_cast<double>(n));
  }

  // The step to retry after an attempt of h with error `norm` > 1 (or not finite).
  double after_rejection(double h, double norm, double t) {
    const double dt = h * (std::isfinite(norm) ? std::max(0.2, 0.9 * std::pow(norm, -0.25)) : 0.25);
    rejected(dt, t);
    return dt;
  }

  // The step after an accepted h: 0.9 err^(-1/4) within [0.2, 6], at most 1
  // right after a rejection, and within the user's maximum.
  double next_step(double h, double norm, bool rejected_last) const {
    double factor = norm > 0.0 ? 0.9 * std::pow(norm, -0.25) : 6.0;
    factor = std::clamp(factor, 0.2, rejected_last ? 1.0 : 6.0);
    double dt = h * factor;
    if (settings_.max_step > 0.0) dt = std::min(dt, settings_.max_step);
    return dt;
  }
};

}  // namespace

std::unique_ptr<Driver> make_rosenbrock_driver(const Problem& problem) {
  return std::make_unique<RosenbrockDriver>(problem);
}

}  // namespace fibreflow::detail
