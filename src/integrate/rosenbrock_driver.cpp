// The Rosenbrock methods on Eigen (integrator.hpp): rodas4 and ros4, one
// stepper driven by each method's coefficient table.
//   W = I/(gamma h) - J,  Y_1 = y,  Y_i = y + sum_j a_ij g_j,
//   W g_i = f(Y_i, t + alpha_i h) + d_i h f_t + sum_j c_ij g_j / h,
// with the Jacobian J and f_t = df/dt taken once per step (a rejected
// attempt retries with the same ones and a shorter h). Error: RMS norm of
// error_i / (atol + rtol max(|y_i|, |y1_i|)), as in Hairer's codes, SciPy
// and Odeint's Rosenbrock controller (atol + rtol m_i for a component of
// fixed magnitude m_i, OdeSystem::tolerance_magnitudes); step factor 0.9 err^(-1/4) within
// [0.2, 6], at most 1 right after a rejection.
#include <Eigen/LU>
#include <algorithm>
#include <array>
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

constexpr int max_stages = 6;
using Row = std::array<double, max_stages>;

/// A Rosenbrock method's coefficients (stages numbered from 0), and how it
/// forms the solution, the error and the dense output.
struct RosenbrockTableau {
  int stages;
  double gamma;
  std::array<Row, max_stages> a;  // Y_i = y + sum_{j<i} a[i][j] g_j
  std::array<Row, max_stages> c;  // W g_i = ... + sum_{j<i} c[i][j] g_j / h
  Row alpha;                      // Y_i is at t + alpha[i] h
  Row d;                          // W g_i = ... + d[i] h f_t; no term where d[i] = 0
  /// False where stage i takes the previous stage's f, Y_i and alpha_i
  /// being the previous stage's (and left out of a and alpha).
  std::array<bool, max_stages> evaluates;
  /// Stiffly accurate: y1 = Y_s + g_s and error = g_s (the embedded
  /// solution is the last stage, Y_s). Otherwise y1 = y + sum_i b_i g_i and
  /// error = sum_i e_i g_i.
  bool stiffly_accurate;
  Row b, e;
  /// The dense output: the method's own, from two more combinations of
  /// g_0 .. g_{s-2}, dense_k = sum_i dense[k][i] g_i (RODAS4's, order 3),
  ///   y(t + u h) = y (1 - u) + u (y1 + (1 - u) (dense_0 + u dense_1)),
  /// or (hermite) the cubic Hermite interpolant from both ends' states and
  /// slopes, the end slope f(y1) then being the next step's f(y).
  bool hermite;
  std::array<Row, 2> dense;
};

// RODAS4 (Hairer & Wanner, Solving ODEs II, section VI.4; the method of
// Odeint's rosenbrock4 and of Hairer's rodas.f): 6 stages, order 4,
// stiffly accurate, with an embedded order-3 solution and an order-3 dense
// output that cost nothing extra. A step costs 6 right-hand sides, one
// Jacobian, one inversion of W (RosenbrockSolver). Coefficients of
// Hairer's rodas.f. (Odeint's default_rosenbrock_coefficients have the same
// values except d4, whose sign is wrong there: with it the method drops to
// first order when f depends on t. The test
// Integrator.RosenbrockMethodsConvergeAtFourthOrder shows order 4 here.)
// The last stage is Y_6 = Y_5 + g_5, at t + h as the fifth.
constexpr double rodas_a51 = 0.1221224509226641e+01, rodas_a52 = 0.6019134481288629e+01,
                 rodas_a53 = 0.1253708332932087e+02, rodas_a54 = -0.6878860361058950e+00;
constexpr RosenbrockTableau rodas4{
    .stages = 6,
    .gamma = 0.25,
    .a = {{{},
           {0.1544000000000000e+01},
           {0.9466785280815826e+00, 0.2557011698983284e+00},
           {0.3314825187068521e+01, 0.2896124015972201e+01, 0.9986419139977817e+00},
           {rodas_a51, rodas_a52, rodas_a53, rodas_a54},
           {rodas_a51, rodas_a52, rodas_a53, rodas_a54, 1.0}}},
    .c = {{{},
           {-0.5668800000000000e+01},
           {-0.2430093356833875e+01, -0.2063599157091915e+00},
           {-0.1073529058151375e+00, -0.9594562251023355e+01, -0.2047028614809616e+02},
           {0.7496443313967647e+01, -0.1024680431464352e+02, -0.3399990352819905e+02,
            0.1170890893206160e+02},
           {0.8083246795921522e+01, -0.7981132988064893e+01, -0.3152159432874371e+02,
            0.1631930543123136e+02, -0.6058818238834054e+01}}},
    .alpha = {0.0, 0.386, 0.21, 0.63, 1.0, 1.0},
    .d = {0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0},
    .evaluates = {true, true, true, true, true, true},
    .stiffly_accurate = true,
    .b = {},
    .e = {},
    .hermite = false,
    .dense = {{{0.1012623508344586e+02, -0.7487995877610167e+01, -0.3480091861555747e+02,
                -0.7992771707568823e+01, 0.1025137723295662e+01},
               {-0.6762803392801253e+00, 0.6087714651680015e+01, 0.1643084320892478e+02,
                0.2476722511418386e+02, -0.6594389125716872e+01}}}};

// ROS4 (Hairer & Wanner, Solving ODEs II, section IV.7, with the
// L-stable coefficient set of their code ros4, gamma = 0.57282): 4
// stages, order 4, embedded order 3, the 4th stage reusing the 3rd's
// right-hand side. A step costs 2 new right-hand sides, one Jacobian and
// one inversion of W, plus f at the step's end, which is the next step's
// slope and gives a cubic Hermite dense output (order 3, as rodas4's). A
// rejected attempt costs only 2 right-hand sides: where f is merely
// Lipschitz (a bilinearly interpolated field, whose gradient jumps at
// cell edges) and steps are often rejected, this beats rodas4's 5.
constexpr RosenbrockTableau ros4{
    .stages = 4,
    .gamma = 0.57282,
    .a = {{{}, {2.0}, {1.867943637803922, 0.2344449711399156}}},
    .c = {{{},
           {-7.137615036412310},
           {2.580708087951457, 0.6515950076447975},
           {-2.137148994382534, -0.3214669691237626, -0.6949742501781779}}},
    .alpha = {0.0, 1.14564, 0.65521686381559},
    .d = {0.57282, -1.769193891319233, 0.7592633437920482, -0.1049021087100450},
    .evaluates = {true, true, true, false},
    .stiffly_accurate = false,
    .b = {2.255570073418735, 0.2870493262186792, 0.4353179431840180, 1.093502252409163},
    .e = {-0.2815431932141155, -0.07276199124938920, -0.1082196201495311, -1.093502252409163},
    .hermite = true,
    .dense = {}};

class RosenbrockDriver final : public Driver {
 public:
  RosenbrockDriver(const Problem& problem, const RosenbrockTableau& tableau)
      : Driver(problem), tableau_(tableau) {
    for (int i = 0; i < tableau.stages; ++i) extends_previous_[i] = extends_previous(tableau, i);
  }

 private:
  using Vector = Eigen::VectorXd;

  // One step at a time: the Jacobian and f_t at its start, then attempts
  // of shrinking h until one meets the tolerance; after each accepted step
  // its event search and outputs, from the dense output.
  void integrate_from(double dt) override {
    const RosenbrockTableau& m = tableau_;
    const int n = counting_.size();
    Vector y = Eigen::Map<const Vector>(y_.data(), n);
    Vector f0(n), f1(n), f(n), ft(n), stage(n), y1(n), error(n), coupling(n);
    Vector dense0(n), dense1(n);
    std::array<Vector, max_stages> g;
    for (int i = 0; i < m.stages; ++i) g[i].resize(n);
    Eigen::MatrixXd J(n, n);
    RosenbrockSolver solve(n);
    double t = t0_;
    failure_time_ = t;
    bool rejected_last = false;
    bool slope_known = false;  // f0 = f(y, t) already, the last step's end slope
    while (outputs_remain()) {
      if (!slope_known) counting_.rhs(y.data(), t, f0.data());
      counting_.jacobian(y.data(), t, f0.data(), J.data());
      counting_.time_derivative(y.data(), t, f0.data(), ft.data());
      while (true) {
        const bool last = reaches_end(t, dt);
        const double h = last ? t_end_ - t : dt;
        const double inv_h = 1.0 / h;
        solve.factor(J, m.gamma * h);
        for (int i = 0; i < m.stages; ++i) {
          if (i > 0 && m.evaluates[i]) {
            if (extends_previous_[i]) {
              stage += g[i - 1];
            } else {
              stage = y;
              for (int j = 0; j < i; ++j) stage += m.a[i][j] * g[j];
            }
            counting_.rhs(stage.data(), t + m.alpha[i] * h, f.data());
          }
          g[i] = i == 0 ? f0 : f;
          if (m.d[i] != 0.0) g[i] += (m.d[i] * h) * ft;
          // The coupling: a single term as (c[1][0] / h) g[0], several summed
          // and the sum then divided by h. The two round differently, and
          // any other order would change the results in their last bits.
          if (i == 1) {
            g[i] += (m.c[1][0] * inv_h) * g[0];
          } else if (i > 1) {
            coupling = m.c[i][0] * g[0];
            for (int j = 1; j < i; ++j) coupling += m.c[i][j] * g[j];
            g[i] += inv_h * coupling;
          }
          solve(g[i]);
        }
        const Vector& last_g = g[m.stages - 1];
        if (m.stiffly_accurate) {
          y1 = stage + last_g;
        } else {
          y1 = y;
          for (int i = 0; i < m.stages; ++i) y1 += m.b[i] * g[i];
          error = m.e[0] * g[0];
          for (int i = 1; i < m.stages; ++i) error += m.e[i] * g[i];
        }
        const double norm = error_norm(y, y1, m.stiffly_accurate ? last_g : error);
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
        if (m.hermite) {
          // f at the end: the next step's slope and the dense output's.
          if (t_new < t_end_ || looks_inside(t_new)) counting_.rhs(y1.data(), t_new, f1.data());
        } else if (looks_inside(t_new)) {
          // The dense output's combinations only when something looks inside the step.
          dense0 = m.dense[0][0] * g[0];
          for (int i = 1; i < m.stages - 1; ++i) dense0 += m.dense[0][i] * g[i];
          dense1 = m.dense[1][0] * g[0];
          for (int i = 1; i < m.stages - 1; ++i) dense1 += m.dense[1][i] * g[i];
        }
        auto dense = [&, t_before = t](double time, State& out) {
          if (m.hermite) {
            hermite(t_before, t_new, y, f0, y1, f1, time, out);
            return;
          }
          const double u = (time - t_before) / (t_new - t_before);
          out.resize(n);
          for (int i = 0; i < n; ++i)
            out[i] = (1 - u) * y(i) + u * (y1(i) + (1 - u) * (dense0(i) + u * dense1(i)));
        };
        if (observer_.locates_events() && event_in_step(t, t_new, dense, dt)) return;
        deliver_outputs(t_new, dense, y1.data(), dt);
        y = y1;
        if (m.hermite) {
          f0 = f1;
          slope_known = true;
        }
        t = t_new;
        break;
      }
    }
  }

  // Whether stage i is the previous stage moved on by its own increment,
  // Y_i = Y_{i-1} + g_{i-1} (RODAS4's last stage), which is then formed so
  // rather than summed again.
  static bool extends_previous(const RosenbrockTableau& m, int i) {
    if (i < 2 || !m.evaluates[i - 1] || m.a[i][i - 1] != 1.0) return false;
    for (int j = 0; j + 1 < i; ++j)
      if (m.a[i][j] != m.a[i - 1][j]) return false;
    return true;
  }

  // Whether a step of dt from t ends the run (it then lands on t_end exactly).
  bool reaches_end(double t, double dt) const { return dt >= (t_end_ - t) * (1.0 - 1e-12); }

  // RMS norm of error_i / (atol + rtol max(|y_i|, |y1_i|)), or rtol m_i
  // for a component of fixed magnitude (error_scale).
  double error_norm(const Vector& y, const Vector& y1, const Vector& error) const {
    const Eigen::Index n = y.size();
    double sum = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double scale = error_scale(static_cast<int>(i), y(i), y1(i));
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

  const RosenbrockTableau& tableau_;
  std::array<bool, max_stages> extends_previous_{};
};

}  // namespace

std::unique_ptr<Driver> make_rosenbrock_driver(const Problem& problem) {
  return std::make_unique<RosenbrockDriver>(
      problem, problem.settings.method == IntegrationMethod::ros4 ? ros4 : rodas4);
}

}  // namespace fibreflow::detail
