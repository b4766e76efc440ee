// SUNDIALS CVODE's BDF method (integrator.hpp, cvode-bdf): variable-order
// (1-5; 1-2 for a system with stiff oscillations, for which only these are
// A-stable), variable-step BDF with a modified Newton iteration on a dense
// LU of I - gamma J (Eigen's, EigenLu below), the Jacobian (the system's
// own, or forward differences) and its factorisation reused over many
// steps; error in the weighted RMS norm
// with weights 1 / (rtol |y_i| + atol) (rtol m_i for a component of fixed
// magnitude, OdeSystem::tolerance_magnitudes). One step at a time (CV_ONE_STEP) up
// to the end time (a stop time: never beyond it); outputs and events from
// its interpolating polynomial (CVodeGetDky).
#include <cvode/cvode.h>
#include <fmt/format.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <exception>
#include <memory>
#include <string>

#include "integrate/driver_common.hpp"

namespace fibreflow::detail {
namespace {

/// CVODE's objects for one run, freed in reverse order of creation.
struct Cvode {
  SUNContext context = nullptr;
  N_Vector y = nullptr, y_dense = nullptr;
  SUNMatrix matrix = nullptr;
  SUNLinearSolver solver = nullptr;
  void* memory = nullptr;
  Cvode() = default;
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;
  ~Cvode() {
    if (memory) CVodeFree(&memory);
    if (solver) SUNLinSolFree(solver);
    if (matrix) SUNMatDestroy(matrix);
    if (y_dense) N_VDestroy(y_dense);
    if (y) N_VDestroy(y);
    if (context) SUNContext_Free(&context);
  }
};

/// A direct linear solver for CVODE on its dense matrix, by Eigen's LU with
/// partial pivoting: SUNDIALS's own dense LU and its solve are unblocked
/// loops, which took a quarter of an inertial rod's trajectory at 32
/// segments (70 unknowns), several times Eigen's time.
struct EigenLu {
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;

  static SUNLinearSolver make(SUNContext context) {
    SUNLinearSolver solver = SUNLinSolNewEmpty(context);
    if (!solver) return nullptr;
    solver->content = new EigenLu;
    solver->ops->gettype = [](SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; };
    solver->ops->getid = [](SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; };
    solver->ops->setup = &setup;
    solver->ops->solve = &solve;
    solver->ops->free = &free;
    return solver;
  }

 private:
  static EigenLu& of(SUNLinearSolver solver) { return *static_cast<EigenLu*>(solver->content); }
  // A zero pivot is a recoverable failure (positive): CVODE retries with
  // a smaller step, as with its own dense solver.
  static int setup(SUNLinearSolver solver, SUNMatrix A) {
    const auto n = static_cast<Eigen::Index>(SUNDenseMatrix_Rows(A));
    EigenLu& self = of(solver);
    self.lu.compute(Eigen::Map<const Eigen::MatrixXd>(SUNDenseMatrix_Data(A), n, n));
    const auto pivots = self.lu.matrixLU().diagonal().cwiseAbs();
    return pivots.minCoeff() > 0.0 && pivots.allFinite() ? SUNLS_SUCCESS : SUNLS_LUFACT_FAIL;
  }
  static int solve(SUNLinearSolver solver, SUNMatrix, N_Vector x, N_Vector b, double) {
    const auto n = static_cast<Eigen::Index>(N_VGetLength(b));
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(x), n) =
        of(solver).lu.solve(Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(b), n));
    return SUNLS_SUCCESS;
  }
  static int free(SUNLinearSolver solver) {
    if (!solver) return SUNLS_SUCCESS;
    delete static_cast<EigenLu*>(solver->content);
    solver->content = nullptr;
    SUNLinSolFreeEmpty(solver);
    return SUNLS_SUCCESS;
  }
};

class CvodeDriver final : public Driver {
 public:
  using Driver::Driver;

 private:
  // CVODE's callbacks, with the driver as user data. An exception (a
  // failure inside the system, an interrupt) cannot cross CVODE's C code:
  // it is kept, CVODE told of a failure, and it is rethrown after CVode()
  // returns.
  static int cvode_rhs(double t, N_Vector y, N_Vector ydot, void* data) {
    auto& driver = *static_cast<CvodeDriver*>(data);
    try {
      driver.counting_.rhs(N_VGetArrayPointer(y), t, N_VGetArrayPointer(ydot));
      return 0;
    } catch (...) {
      driver.callback_failure_ = std::current_exception();
      return -1;
    }
  }

  static int cvode_jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, void* data, N_Vector,
                            N_Vector, N_Vector) {
    auto& driver = *static_cast<CvodeDriver*>(data);
    try {
      // Newton's iterations converge with an approximate Jacobian too.
      driver.counting_.jacobian(N_VGetArrayPointer(y), t, N_VGetArrayPointer(fy),
                                SUNDenseMatrix_Data(J), /*exact=*/false);
      return 0;
    } catch (...) {
      driver.callback_failure_ = std::current_exception();
      return -1;
    }
  }

  // The error weights 1 / (atol + rtol m_i) or 1 / (atol + rtol |y_i|)
  // (Driver::error_scale), for a system with fixed magnitudes.
  static int cvode_weights(N_Vector y, N_Vector weights, void* data) {
    const auto& driver = *static_cast<const CvodeDriver*>(data);
    const double* v = N_VGetArrayPointer(y);
    double* w = N_VGetArrayPointer(weights);
    for (sunindextype i = 0; i < N_VGetLength(y); ++i)
      w[i] = 1.0 / driver.error_scale(static_cast<int>(i), v[i], v[i]);
    return 0;
  }

  static void cvode_message(int, const char*, const char* function, char* message, void* data) {
    static_cast<CvodeDriver*>(data)->cvode_message_ = fmt::format("{}: {}", function, message);
  }

  void integrate_from(double dt) override {
    const int n = counting_.size();
    Cvode cv;
    auto check = [&](int flag, const char* what) {
      if (flag < 0) fail(fmt::format("CVODE {} failed ({})", what, flag), t0_, y_);
    };
    check(SUNContext_Create(nullptr, &cv.context), "context");
    cv.y = N_VNew_Serial(n, cv.context);
    cv.y_dense = N_VNew_Serial(n, cv.context);
    std::copy(y_.begin(), y_.end(), N_VGetArrayPointer(cv.y));
    // Fused vector operations: fewer passes (and calls) over the short state.
    check(N_VEnableFusedOps_Serial(cv.y, SUNTRUE), "fused vector operations");
    cv.memory = CVodeCreate(CV_BDF, cv.context);
    if (!cv.memory) fail("CVODE could not be created", t0_, y_);
    check(CVodeSetErrHandlerFn(cv.memory, cvode_message, this), "error handler");
    check(CVodeInit(cv.memory, cvode_rhs, t0_, cv.y), "initialisation");
    check(CVodeSetUserData(cv.memory, this), "user data");
    if (has_fixed_magnitudes())
      check(CVodeWFtolerances(cv.memory, cvode_weights), "tolerances");
    else
      check(
          CVodeSStolerances(cv.memory, settings_.relative_tolerance, settings_.absolute_tolerance),
          "tolerances");
    cv.matrix = SUNDenseMatrix(n, n, cv.context);
    cv.solver = EigenLu::make(cv.context);
    if (!cv.solver) fail("CVODE's linear solver could not be created", t0_, y_);
    check(CVodeSetLinearSolver(cv.memory, cv.solver, cv.matrix), "linear solver");
    check(CVodeSetJacFn(cv.memory, cvode_jacobian), "Jacobian");
    check(CVodeSetInitStep(cv.memory, dt), "initial step");
    if (settings_.max_step > 0.0) check(CVodeSetMaxStep(cv.memory, settings_.max_step), "max step");
    check(CVodeSetStopTime(cv.memory, t_end_), "stop time");
    if (system_.has_stiff_oscillations()) check(CVodeSetMaxOrd(cv.memory, 2), "order");

    double t = t0_;
    failure_time_ = t;
    auto dense = [&](double time, State& out) {
      out.resize(n);
      if (CVodeGetDky(cv.memory, time, 0, cv.y_dense) < 0)
        fail(fmt::format("CVODE cannot interpolate at t = {:.9g} s", time), t, y_);
      std::copy(N_VGetArrayPointer(cv.y_dense), N_VGetArrayPointer(cv.y_dense) + n, out.begin());
    };
    // CVODE's rejections: error test and Newton convergence failures.
    auto update_stats = [&]() {
      long error_failures = 0, convergence_failures = 0;
      CVodeGetNumErrTestFails(cv.memory, &error_failures);
      CVodeGetNumNonlinSolvConvFails(cv.memory, &convergence_failures);
      counting_.stats.rejected_steps = error_failures + convergence_failures;
    };
    while (outputs_remain()) {
      const double t_before = t;
      const int flag = CVode(cv.memory, t_end_, cv.y, &t, CV_ONE_STEP);
      if (flag < 0) {
        if (callback_failure_) std::rethrow_exception(callback_failure_);
        fail(fmt::format("CVODE step failed ({})",
                         cvode_message_.empty() ? std::to_string(flag) : cvode_message_),
             t_before, y_);
      }
      if (flag == CV_TSTOP_RETURN) t = t_end_;
      std::copy(N_VGetArrayPointer(cv.y), N_VGetArrayPointer(cv.y) + n, y_.begin());
      double taken = 0.0, proposed = 0.0;
      CVodeGetLastStep(cv.memory, &taken);
      CVodeGetCurrentStep(cv.memory, &proposed);
      accepted(t, taken, flag == CV_TSTOP_RETURN ? std::max(proposed, min_step_) : proposed);
      if (event_in_step(t_before, t, dense, proposed)) {
        update_stats();
        return;
      }
      deliver_outputs(t, dense, y_.data(), proposed);
    }
    update_stats();
  }

  std::exception_ptr callback_failure_;  // thrown inside a CVODE callback
  std::string cvode_message_;
};

}  // namespace

std::unique_ptr<Driver> make_cvode_driver(const Problem& problem) {
  return std::make_unique<CvodeDriver>(problem);
}

}  // namespace fibreflow::detail
