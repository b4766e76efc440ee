// The steady flow solver against exact and published solutions.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/stokes_ns_solver.hpp"

namespace fibreflow {
namespace {

std::vector<double> uniform(double a, double b, int cells) {
  std::vector<double> edges(cells + 1);
  for (int k = 0; k <= cells; ++k) edges[k] = a + (b - a) * k / cells;
  return edges;
}

// Channel [0, 4] x [0, 1], parabolic inflow of mean speed 1 at x = 0,
// traction-free outflow at x = 4, no-slip walls.
FlowProblem channel(int nx, int ny, double viscosity, bool stokes) {
  FlowProblem p;
  p.grid.x = uniform(0.0, 4.0, nx);
  p.grid.y = uniform(0.0, 1.0, ny);
  p.fluid.assign(nx * ny, 1);
  p.viscosity = viscosity;
  p.stokes = stokes;
  p.boundary = [](const Eigen::Vector2d& x, const Eigen::Vector2d& normal) {
    BoundaryCondition bc;  // walls, except the two ends
    if (normal.x() < -0.5 && x.x() < 1e-12) {
      bc.kind = BoundaryKind::velocity;
      bc.velocity = {6.0 * x.y() * (1.0 - x.y()), 0.0};
    } else if (normal.x() > 0.5 && x.x() > 4.0 - 1e-12) {
      bc.kind = BoundaryKind::outflow;
    }
    return bc;
  };
  return p;
}

TEST(FlowSolver, PlanePoiseuilleIsReproducedExactly) {
  // Central differences with second-order walls are exact for the parabola,
  // so velocity and pressure gradient match to rounding (1e-11), for Stokes
  // flow and at Re = 50 (convection vanishes in parallel flow).
  for (const bool stokes : {true, false}) {
    const double mu = 0.02;
    const FlowSolution s = solve_steady_flow(channel(24, 10, mu, stokes), {});
    for (int j = 0; j < 10; ++j) {
      const double y = s.grid.y_centre(j);
      for (int i = 0; i <= 24; ++i) EXPECT_NEAR(s.u(i, j), 6.0 * y * (1.0 - y), 1e-11);
    }
    EXPECT_LT(s.v.abs().maxCoeff(), 1e-11);
    // dp/dx = -12 mu U / H^2, and p = 0 at the outlet.
    for (int i = 1; i < 24; ++i) {
      const double gradient =
          (s.p(i, 5) - s.p(i - 1, 5)) / (s.grid.x_centre(i) - s.grid.x_centre(i - 1));
      EXPECT_NEAR(gradient, -12.0 * mu, 1e-10);
    }
    EXPECT_NEAR(s.p(23, 5), 12.0 * mu * (4.0 - s.grid.x_centre(23)), 1e-10);
  }
}

TEST(FlowSolver, MassIsConservedAroundAnObstacle) {
  // A block of solid cells in the channel: every cell's discrete divergence
  // and the inflow - outflow balance vanish to rounding (1e-12).
  FlowProblem p = channel(40, 10, 0.01, false);
  for (int j = 3; j < 7; ++j)
    for (int i = 15; i < 20; ++i) p.fluid[i + 40 * j] = 0;
  const FlowSolution s = solve_steady_flow(p, {});
  // Midpoint sum of the parabola over 10 cells: 1 + h^2/2 = 1.005.
  EXPECT_NEAR(flux_through_x_face(s, 0, 0, 10), 1.005, 1e-12);
  EXPECT_NEAR(flux_through_x_face(s, 40, 0, 10), flux_through_x_face(s, 0, 0, 10), 1e-12);
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 40; ++i) {
      if (!p.fluid[i + 40 * j]) continue;
      const double dx = s.grid.x[i + 1] - s.grid.x[i], dy = s.grid.y[j + 1] - s.grid.y[j];
      const double divergence = (s.u(i + 1, j) - s.u(i, j)) * dy + (s.v(i, j + 1) - s.v(i, j)) * dx;
      EXPECT_NEAR(divergence, 0.0, 1e-12);
    }
  // The flow goes round the block: no flux through it.
  EXPECT_EQ(s.u(17, 5), 0.0);
}

// Ghia, Ghia & Shin (1982), J. Comput. Phys. 48, 387-411, Tables I and II:
// u on the vertical centreline x = 0.5 and v on the horizontal centreline
// y = 0.5 of the unit lid-driven cavity (lid speed 1).
const std::array<double, 17> ghia_y = {1.0,    0.9766, 0.9688, 0.9609, 0.9531, 0.8516,
                                       0.7344, 0.6172, 0.5,    0.4531, 0.2813, 0.1719,
                                       0.1016, 0.0703, 0.0625, 0.0547, 0.0};
const std::array<double, 17> ghia_x = {1.0,    0.9688, 0.9609, 0.9531, 0.9453, 0.9063,
                                       0.8594, 0.8047, 0.5,    0.2344, 0.2266, 0.1563,
                                       0.0938, 0.0781, 0.0703, 0.0625, 0.0};
const std::array<double, 17> ghia_u100 = {1.0,      0.84123,  0.78871,  0.73722,  0.68717,  0.23151,
                                          0.00332,  -0.13641, -0.20581, -0.2109,  -0.15662, -0.1015,
                                          -0.06434, -0.04775, -0.04192, -0.03717, 0.0};
const std::array<double, 17> ghia_v100 = {
    0.0,     -0.05906, -0.07391, -0.08864, -0.10313, -0.16914, -0.22445, -0.24533, 0.05454,
    0.17527, 0.17507,  0.16077,  0.12317,  0.1089,   0.10091,  0.09233,  0.0};
const std::array<double, 17> ghia_u1000 = {1.0,     0.65928, 0.57492,  0.51117,  0.46604,  0.33304,
                                           0.18719, 0.05702, -0.0608,  -0.10648, -0.27805, -0.38289,
                                           -0.2973, -0.2222, -0.20196, -0.18109, 0.0};
const std::array<double, 17> ghia_v1000 = {
    0.0,     -0.21388, -0.27669, -0.33714, -0.39188, -0.5155, -0.42665, -0.31966, 0.02526,
    0.32235, 0.33075,  0.37095,  0.32627,  0.30353,  0.29012, 0.27485,  0.0};

FlowSolution cavity(int n, double reynolds) {
  FlowProblem p;
  p.grid.x = uniform(0.0, 1.0, n);
  p.grid.y = uniform(0.0, 1.0, n);
  p.fluid.assign(n * n, 1);
  p.viscosity = 1.0 / reynolds;
  p.boundary = [](const Eigen::Vector2d& x, const Eigen::Vector2d&) {
    BoundaryCondition bc;  // walls; the lid y = 1 moves at u = 1
    if (x.y() > 1.0 - 1e-12) bc.velocity = {1.0, 0.0};
    return bc;
  };
  SolverSettings settings;
  if (reynolds > 200.0) settings.viscosity_factors = {10.0, 4.0, 2.0, 1.0};
  return solve_steady_flow(p, settings);
}

// Centreline profiles by linear interpolation between face values (walls
// and lid included), the largest deviation from Ghia's 17 points each.
std::pair<double, double> ghia_deviation(const FlowSolution& s, const std::array<double, 17>& u_ref,
                                         const std::array<double, 17>& v_ref) {
  const int n = s.grid.nx();
  auto centreline_u = [&](double y) {
    std::vector<double> ys = {0.0}, us = {0.0};
    for (int j = 0; j < n; ++j) {
      ys.push_back(s.grid.y_centre(j));
      us.push_back(s.u(n / 2, j));
    }
    ys.push_back(1.0);
    us.push_back(1.0);
    for (std::size_t k = 1; k < ys.size(); ++k)
      if (y <= ys[k])
        return us[k - 1] + (us[k] - us[k - 1]) * (y - ys[k - 1]) / (ys[k] - ys[k - 1]);
    return 1.0;
  };
  auto centreline_v = [&](double x) {
    std::vector<double> xs = {0.0}, vs = {0.0};
    for (int i = 0; i < n; ++i) {
      xs.push_back(s.grid.x_centre(i));
      vs.push_back(s.v(i, n / 2));
    }
    xs.push_back(1.0);
    vs.push_back(0.0);
    for (std::size_t k = 1; k < xs.size(); ++k)
      if (x <= xs[k])
        return vs[k - 1] + (vs[k] - vs[k - 1]) * (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
    return 0.0;
  };
  double du = 0.0, dv = 0.0;
  for (std::size_t k = 0; k < 17; ++k) {
    du = std::max(du, std::abs(centreline_u(ghia_y[k]) - u_ref[k]));
    dv = std::max(dv, std::abs(centreline_v(ghia_x[k]) - v_ref[k]));
  }
  return {du, dv};
}

// Extremum of a centreline profile: the parabola through the discrete
// extremum and its two neighbours.
double extremum(const std::vector<double>& values, bool minimum) {
  std::size_t k = 1;
  for (std::size_t i = 1; i + 1 < values.size(); ++i)
    if (minimum ? values[i] < values[k] : values[i] > values[k]) k = i;
  const double a = values[k - 1], b = values[k], c = values[k + 1];
  const double curvature = a - 2.0 * b + c;
  return curvature == 0.0 ? b : b - (c - a) * (c - a) / (8.0 * curvature);
}

struct Extrema {
  double u_min, v_max, v_min;
};

Extrema centreline_extrema(const FlowSolution& s) {
  const int n = s.grid.nx();
  std::vector<double> u, v;
  for (int j = 0; j < n; ++j) u.push_back(s.u(n / 2, j));
  for (int i = 0; i < n; ++i) v.push_back(s.v(i, n / 2));
  return {extremum(u, true), extremum(v, false), extremum(v, true)};
}

TEST(FlowSolver, LidDrivenCavityMatchesGhiaAndSpectralAtRe100) {
  // 64 x 64 cells. Ghia's 129-point values carry about 1 % uncertainty:
  // all 34 points within 0.01 of the lid speed (measured 0.0030 in u,
  // 0.0078 in v). The centreline extrema against the spectral solution of
  // Botella & Peyret (1998, Computers & Fluids 27, 421-433): within 1 %
  // for a second-order scheme on 64 cells.
  const FlowSolution s = cavity(64, 100.0);
  const auto [du, dv] = ghia_deviation(s, ghia_u100, ghia_v100);
  EXPECT_LT(du, 0.01);
  EXPECT_LT(dv, 0.01);
  const Extrema e = centreline_extrema(s);
  EXPECT_NEAR(e.u_min / -0.2140424, 1.0, 0.01);
  EXPECT_NEAR(e.v_max / 0.1795728, 1.0, 0.01);
  EXPECT_NEAR(e.v_min / -0.2538030, 1.0, 0.01);
}

TEST(FlowSolver, LidDrivenCavityMatchesGhiaAndSpectralAtRe1000) {
  // 128 x 128 cells, continuation from Re = 100. Against Ghia: within 0.02
  // of the lid speed; the largest differences (0.015) sit in the right
  // wall's boundary layer, where Ghia's own values fall short of the
  // spectral solution (their v minimum -0.5155 against -0.5271; ours moves
  // toward the latter with refinement: -0.5198 at 128, -0.5234 at 192). The
  // extrema against Botella & Peyret (1998): within 2 %.
  const FlowSolution s = cavity(128, 1000.0);
  const auto [du, dv] = ghia_deviation(s, ghia_u1000, ghia_v1000);
  EXPECT_LT(du, 0.02);
  EXPECT_LT(dv, 0.02);
  const Extrema e = centreline_extrema(s);
  EXPECT_NEAR(e.u_min / -0.3885698, 1.0, 0.02);
  EXPECT_NEAR(e.v_max / 0.3769447, 1.0, 0.02);
  EXPECT_NEAR(e.v_min / -0.5270771, 1.0, 0.02);
}

TEST(FlowSolver, RejectsInconsistentProblems) {
  FlowProblem p = channel(4, 4, 1.0, true);
  p.fluid.pop_back();
  EXPECT_THROW(solve_steady_flow(p, {}), InputError);
  p = channel(4, 4, 1.0, true);
  p.grid.x[2] = p.grid.x[1];
  EXPECT_THROW(solve_steady_flow(p, {}), InputError);
  p = channel(4, 4, 1.0, true);
  p.fluid.assign(16, 0);
  EXPECT_THROW(solve_steady_flow(p, {}), InputError);
}

}  // namespace
}  // namespace fibreflow
