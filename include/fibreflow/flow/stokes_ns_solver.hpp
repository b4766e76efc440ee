// Steady incompressible viscous flow on a masked rectilinear grid
// (docs/flow-solver.md): the finite-volume MAC scheme (pressure at cell
// centres, u on vertical faces, v on horizontal faces), second-order central
// differences, Newton's method for the convection terms, a sparse direct
// solve (Eigen SparseLU) per Newton step.
//
//   rho (u . grad) u = -grad p + mu lap u,   div u = 0
//
// The fluid region is a set of grid cells; every face between a fluid cell
// and a solid cell or the grid's edge is a boundary face, whose condition a
// user function gives: a wall or a prescribed velocity (inflow, outflow by
// flux, a moving lid), or a traction-free outflow (p = 0, du_n/dn = 0).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace fibreflow {

/// Grid lines of a rectilinear grid: cell edges, strictly increasing.
struct RectilinearGrid {
  std::vector<double> x;  // nx + 1 edges
  std::vector<double> y;  // ny + 1 edges
  int nx() const { return static_cast<int>(x.size()) - 1; }
  int ny() const { return static_cast<int>(y.size()) - 1; }
  double x_centre(int i) const { return 0.5 * (x[i] + x[i + 1]); }
  double y_centre(int j) const { return 0.5 * (y[j] + y[j + 1]); }
};

/// Edges from a to b with spacing `fine` at the ends flagged refined,
/// growing by `growth` per cell up to `coarse`; the last cell is adjusted so
/// the edges land exactly on a and b.
std::vector<double> graded_edges(double a, double b, double fine, double coarse, double growth,
                                 bool refine_at_a, bool refine_at_b);

enum class BoundaryKind { wall, velocity, outflow };

/// Condition on a boundary face: for `wall` and `velocity`, the velocity
/// there (a wall's is usually zero; a lid's is not); `outflow` is
/// traction-free.
struct BoundaryCondition {
  BoundaryKind kind = BoundaryKind::wall;
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
};

/// Condition at a boundary point with the outward unit normal of the fluid.
using BoundaryFunction =
    std::function<BoundaryCondition(const Eigen::Vector2d& point, const Eigen::Vector2d& normal)>;

struct FlowProblem {
  RectilinearGrid grid;
  std::vector<char> fluid;  // nx * ny, cell (i, j) at i + nx j; nonzero = fluid
  BoundaryFunction boundary;
  double density = 1.0;
  double viscosity = 1.0;
  bool stokes = false;  // drop the convection terms
};

struct SolverSettings {
  double tolerance = 1e-10;   // Newton stop: max residual / residual scale
  int max_newton_steps = 30;  // per Reynolds-number stage
  /// Continuation: solve at viscosity mu * f for each factor f (descending
  /// to 1) so Newton starts near the solution at high Reynolds number.
  std::vector<double> viscosity_factors = {1.0};
};

struct FlowSolution {
  RectilinearGrid grid;
  std::vector<char> fluid;
  Eigen::ArrayXXd u;  // (nx + 1) x ny, face (i, j) at x = x_i, y = y_centre(j)
  Eigen::ArrayXXd v;  // nx x (ny + 1), face (i, j) at x = x_centre(i), y = y_j
  Eigen::ArrayXXd p;  // nx x ny (solid cells 0)
  int newton_steps = 0;
  double residual = 0.0;  // final max residual / scale
  long unknowns = 0;
};

/// Solves the problem. Throws InputError for an inconsistent
/// problem (mask size, grid) and std::runtime_error when Newton's method
/// does not converge or the linear system is singular.
FlowSolution solve_steady_flow(const FlowProblem& problem, const SolverSettings& settings);

/// Boundary data that varies in time: the condition at a boundary point at
/// time t. Each boundary face keeps one kind (wall or prescribed velocity,
/// or outflow) for all time; only the velocities change.
using TimeBoundaryFunction = std::function<BoundaryCondition(
    const Eigen::Vector2d& point, const Eigen::Vector2d& normal, double t)>;

/// The time-periodic flow of time-periodic boundary data
/// (docs/flow-solver.md#time-periodic-flow).
struct PeriodicFlowSettings {
  double period = 0.0;        // the boundary data's period (> 0)
  int steps_per_period = 64;  // time steps of BDF2 (the first of BDF1)
  /// Start-up: at least min_periods, then until the periodicity test
  /// passes, at most max_periods.
  int min_periods = 2;
  int max_periods = 40;
  /// Two consecutive periods' states at the same phases differ by at most
  /// this fraction of the largest velocity over the period.
  double periodicity = 1e-6;
  /// Newton per time step: stop when the update is below tolerance times
  /// the largest velocity (the Jacobian is reused within a step).
  double tolerance = 1e-11;
  int max_newton_steps = 20;
  /// The start at t = 0: the steady flow of the boundary data at t = 0.
  SolverSettings start;
};

struct PeriodicFlowSolution {
  double period = 0.0;
  /// The last period's states at t_k = k period / steps_per_period.
  std::vector<FlowSolution> snapshots;
  int periods = 0;           // periods run
  double periodicity = 0.0;  // the last period's change, as in the settings
  long newton_steps = 0;     // over all steps
  long factorisations = 0;
  bool periodic = false;  // the periodicity test passed
};

/// Integrates rho (du/dt + (u . grad) u) = -grad p + mu lap u, div u = 0 in
/// time (BDF2 at a constant step, implicit, Newton's method per step;
/// Stokes: one factorisation for the whole run) from the steady flow of the
/// data at t = 0 until the flow repeats from period to period, and returns
/// the last period's states. `problem.boundary` is not used; `boundary`
/// gives the data. Throws InputError for bad settings or a face that
/// changes kind, SolverFailure when Newton's method fails.
PeriodicFlowSolution solve_periodic_flow(const FlowProblem& problem,
                                         const TimeBoundaryFunction& boundary,
                                         const PeriodicFlowSettings& settings);

/// Volume flux (per unit depth) through the vertical line x = x_i between
/// rows j0..j1-1, and through the horizontal line y = y_j between columns
/// i0..i1-1 (positive along +x, +y).
double flux_through_x_face(const FlowSolution& s, int i, int j0, int j1);
double flux_through_y_face(const FlowSolution& s, int j, int i0, int i1);

}  // namespace fibreflow
