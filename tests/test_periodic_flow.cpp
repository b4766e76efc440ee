// The time-periodic flow solver against Womersley's oscillating channel
// flow (docs/flow-solver.md#time-periodic-flow).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/stokes_ns_solver.hpp"

namespace fibreflow {
namespace {

using Complex = std::complex<double>;
constexpr double pi = std::numbers::pi;

/// Womersley's flow in the channel 0 < y < 1 (rho = 1) driven by
/// -dp/dx = cos(omega t): u = Re[A(y) e^{i omega t}], with
/// A(y) = (1 / (i omega)) (1 - cosh(k (y - 1/2)) / cosh(k / 2)),
/// k = (1 + i) sqrt(omega / (2 nu)).
struct Womersley {
  double omega = 2.0 * pi;  // period 1
  double nu = 0.0;
  explicit Womersley(double alpha) : nu(omega * 0.25 / (alpha * alpha)) {}
  Complex k() const { return Complex(1.0, 1.0) * std::sqrt(omega / (2.0 * nu)); }
  Complex amplitude(double y) const {
    return (1.0 - std::cosh(k() * (y - 0.5)) / std::cosh(0.5 * k())) / Complex(0.0, omega);
  }
  double u(double y, double t) const {
    return (amplitude(y) * std::exp(Complex(0.0, omega * t))).real();
  }
  /// The flux's complex amplitude, int_0^1 A dy.
  Complex flux() const { return (1.0 - std::tanh(0.5 * k()) / (0.5 * k())) / Complex(0.0, omega); }
};

std::vector<double> uniform(double a, double b, int cells) {
  std::vector<double> edges(cells + 1);
  for (int k = 0; k <= cells; ++k) edges[k] = a + (b - a) * k / cells;
  return edges;
}

struct WomersleyRun {
  double profile_error = 0.0;   // max |u - u_exact| at the middle column / max |u_exact|
  Complex gradient;             // first harmonic of -dp/dx (exact: 1)
  double power = 0.0;           // period mean of -dp/dx Q
  double dissipation = 0.0;     // period mean of nu int (du/dy)^2 dy
  double flux_imbalance = 0.0;  // max over the snapshots of |Q_in - Q_out|
  PeriodicFlowSolution solution;
};

/// The channel [0, 1] x [0, 1] on nx x ny cells, the Womersley profile
/// prescribed at the inlet x = 0, traction-free at x = 1.
WomersleyRun womersley(double alpha, int ny, int steps, bool stokes) {
  const Womersley w(alpha);
  const int nx = 8;
  FlowProblem p;
  p.grid.x = uniform(0.0, 1.0, nx);
  p.grid.y = uniform(0.0, 1.0, ny);
  p.fluid.assign(nx * ny, 1);
  p.viscosity = w.nu;
  p.stokes = stokes;
  const TimeBoundaryFunction boundary = [w](const Eigen::Vector2d& x, const Eigen::Vector2d& normal,
                                            double t) {
    BoundaryCondition bc;
    if (normal.x() < -0.5 && x.x() < 1e-12) {
      bc.kind = BoundaryKind::velocity;
      bc.velocity = {w.u(x.y(), t), 0.0};
    } else if (normal.x() > 0.5 && x.x() > 1.0 - 1e-12) {
      bc.kind = BoundaryKind::outflow;
    }
    return bc;
  };
  PeriodicFlowSettings settings;
  settings.period = 1.0;
  settings.steps_per_period = steps;
  settings.periodicity = 1e-9;
  WomersleyRun run;
  run.solution = solve_periodic_flow(p, boundary, settings);
  double largest = 0.0;
  for (int j = 0; j < ny; ++j)
    largest = std::max(largest, std::abs(w.amplitude(p.grid.y_centre(j))));
  const int i = nx / 2;  // the face column x = 1/2
  const double h = 1.0 / ny;
  for (int k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    const FlowSolution& s = run.solution.snapshots[static_cast<std::size_t>(k)];
    run.flux_imbalance = std::max(run.flux_imbalance, std::abs(flux_through_x_face(s, 0, 0, ny) -
                                                               flux_through_x_face(s, nx, 0, ny)));
    double flux = 0.0, dissipation = 0.0;
    for (int j = 0; j < ny; ++j) {
      const double y = s.grid.y_centre(j);
      run.profile_error = std::max(run.profile_error, std::abs(s.u(i, j) - w.u(y, t)));
      flux += s.u(i, j) * h;
    }
    // du/dy between face centres, and half a cell to each wall (u = 0).
    for (int j = 0; j + 1 < ny; ++j)
      dissipation += std::pow((s.u(i, j + 1) - s.u(i, j)) / h, 2) * h;
    // The half cells at the walls by the scheme's own one-sided slope
    // (the quadratic through u = 0 at the wall and the two nearest faces).
    const double slope0 = (9.0 * s.u(i, 0) - s.u(i, 1)) / (3.0 * h);
    const double slope1 = (9.0 * s.u(i, ny - 1) - s.u(i, ny - 2)) / (3.0 * h);
    dissipation += 0.5 * h * (slope0 * slope0 + slope1 * slope1);
    // -dp/dx between the cell centres either side of the column, mid-height.
    double gradient = 0.0;
    for (int j = 0; j < ny; ++j) gradient -= (s.p(i, j) - s.p(i - 1, j)) / (1.0 / nx);
    gradient /= ny;
    run.gradient += 2.0 / steps * gradient * std::exp(Complex(0.0, -w.omega * t));
    run.power += gradient * flux / steps;
    run.dissipation += w.nu * dissipation / steps;
  }
  run.profile_error /= largest;
  return run;
}

TEST(PeriodicFlow, WomersleysOscillatingChannelFlowToSecondOrder) {
  // alpha = 4 (Stokes layers a quarter of the half-width thick): the
  // profile at the channel's middle within 0.5 % of the largest velocity
  // on 16 cells and 64 steps a period, and the error falls by at least 3
  // (second order: 4) when cells and steps are both doubled; -dp/dx's
  // first harmonic, the Womersley relation between pressure and flow,
  // within 1 % in amplitude and 0.01 rad in phase on the finer run.
  const WomersleyRun coarse = womersley(4.0, 16, 64, true);
  const WomersleyRun fine = womersley(4.0, 32, 128, true);
  EXPECT_TRUE(coarse.solution.periodic);
  EXPECT_TRUE(fine.solution.periodic);
  RecordProperty("profile_error_16", std::to_string(coarse.profile_error));
  RecordProperty("profile_error_32", std::to_string(fine.profile_error));
  EXPECT_LT(coarse.profile_error, 5e-3);
  EXPECT_GT(coarse.profile_error / fine.profile_error, 3.0);
  EXPECT_NEAR(std::abs(fine.gradient), 1.0, 0.01);
  EXPECT_NEAR(std::arg(fine.gradient), 0.0, 0.01);
  // Stokes: one factorisation for the BDF1 start, one for BDF2.
  EXPECT_EQ(fine.solution.factorisations, 2);
  // The flux balance: what enters leaves at every step (each cell's
  // continuity is one of the equations), to rounding.
  EXPECT_LT(coarse.flux_imbalance, 1e-12);
  EXPECT_LT(fine.flux_imbalance, 1e-12);

  // The energy balance: over a period the kinetic energy returns, so the
  // mean power of the pressure gradient, -dp/dx Q, equals the mean viscous
  // dissipation nu int (du/dy)^2 dy; both are (1/2) Re(Q^) exactly.
  // Measured on the middle column by second-order sums: the imbalance
  // within 1.5 % on 32 cells and falling by at least 3 from 16 cells; each
  // within 1.5 % of the exact value.
  const double exact = 0.5 * Womersley(4.0).flux().real();
  const double imbalance_coarse = std::abs(coarse.power - coarse.dissipation) / coarse.power;
  const double imbalance_fine = std::abs(fine.power - fine.dissipation) / fine.power;
  EXPECT_LT(imbalance_fine, 0.015);
  EXPECT_GT(imbalance_coarse / imbalance_fine, 3.0);
  EXPECT_NEAR(fine.power / exact, 1.0, 0.015);
  EXPECT_NEAR(fine.dissipation / exact, 1.0, 0.015);
}

TEST(PeriodicFlow, NavierStokesStepsAgreeWithStokesInParallelFlow) {
  // The convection terms vanish in the channel's parallel flow, so the
  // Navier-Stokes time stepping (Newton each step) gives the Stokes
  // answer, but for the convection of the small mismatch (O(h^2), 3e-3)
  // where the inlet's exact profile meets the discrete one, at a
  // Reynolds number of order 1: the middle column's profile error and
  // -dp/dx the same to 1e-5.
  const WomersleyRun stokes = womersley(4.0, 16, 64, true);
  const WomersleyRun navier_stokes = womersley(4.0, 16, 64, false);
  EXPECT_TRUE(navier_stokes.solution.periodic);
  EXPECT_NEAR(navier_stokes.profile_error, stokes.profile_error, 1e-5);
  EXPECT_NEAR(std::abs(navier_stokes.gradient), std::abs(stokes.gradient), 1e-5);
}

TEST(PeriodicFlow, SteadyDataGiveTheSteadyFlow) {
  // Boundary data constant in time: every snapshot is the steady solution
  // (the start) to 1e-12, and two periods suffice.
  const int nx = 24, ny = 8;
  FlowProblem p;
  p.grid.x = uniform(0.0, 3.0, nx);
  p.grid.y = uniform(0.0, 1.0, ny);
  p.fluid.assign(nx * ny, 1);
  for (int j = 0; j < 4; ++j)
    for (int i = 10; i < 13; ++i) p.fluid[i + nx * j] = 0;  // a step in the lower wall
  p.viscosity = 0.02;
  p.stokes = false;
  p.boundary = [](const Eigen::Vector2d& x, const Eigen::Vector2d& normal) {
    BoundaryCondition bc;
    if (normal.x() < -0.5 && x.x() < 1e-12) {
      bc.kind = BoundaryKind::velocity;
      bc.velocity = {6.0 * x.y() * (1.0 - x.y()), 0.0};
    } else if (normal.x() > 0.5 && x.x() > 3.0 - 1e-12) {
      bc.kind = BoundaryKind::outflow;
    }
    return bc;
  };
  const FlowSolution steady = solve_steady_flow(p, {});
  PeriodicFlowSettings settings;
  settings.period = 0.5;
  settings.steps_per_period = 8;
  settings.periodicity = 1e-10;
  const PeriodicFlowSolution periodic = solve_periodic_flow(
      p,
      [&p](const Eigen::Vector2d& x, const Eigen::Vector2d& n, double) { return p.boundary(x, n); },
      settings);
  EXPECT_TRUE(periodic.periodic);
  EXPECT_EQ(periodic.periods, 2);
  for (const FlowSolution& s : periodic.snapshots) {
    EXPECT_LT((s.u - steady.u).abs().maxCoeff(), 1e-12);
    EXPECT_LT((s.v - steady.v).abs().maxCoeff(), 1e-12);
  }
}

TEST(PeriodicFlow, RefusesUnusableSettingsAndFacesThatChangeKind) {
  FlowProblem p;
  p.grid.x = uniform(0.0, 1.0, 4);
  p.grid.y = uniform(0.0, 1.0, 4);
  p.fluid.assign(16, 1);
  const TimeBoundaryFunction walls = [](const Eigen::Vector2d&, const Eigen::Vector2d&, double) {
    return BoundaryCondition{};
  };
  PeriodicFlowSettings settings;
  EXPECT_THROW(solve_periodic_flow(p, walls, settings), InputError);  // no period
  settings.period = 1.0;
  settings.steps_per_period = 2;
  EXPECT_THROW(solve_periodic_flow(p, walls, settings), InputError);
  settings.steps_per_period = 8;
  const TimeBoundaryFunction switching = [](const Eigen::Vector2d& x, const Eigen::Vector2d& n,
                                            double t) {
    BoundaryCondition bc;
    if (n.x() > 0.5 && x.x() > 1.0 - 1e-12 && t > 0.3) bc.kind = BoundaryKind::outflow;
    return bc;
  };
  EXPECT_THROW(solve_periodic_flow(p, switching, settings), InputError);
}

}  // namespace
}  // namespace fibreflow
