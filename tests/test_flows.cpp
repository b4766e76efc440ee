// Each analytic flow on its own: formula, gradient, incompressibility.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/flow/gridded_flow.hpp"

namespace fibreflow {
namespace {

// Central-difference gradient; exact for the linear flows, O(h^2) else.
Mat2 numerical_gradient(const FlowField& flow, const Vec2& x, double h) {
  Mat2 gradient;
  for (int j = 0; j < 2; ++j) {
    Vec2 dx = Vec2::Zero();
    dx(j) = h;
    gradient.col(j) = (flow.velocity(x + dx, 0.0) - flow.velocity(x - dx, 0.0)) / (2.0 * h);
  }
  return gradient;
}

const std::vector<Vec2> probe_points = {{0.0, 0.0}, {1e-3, -2e-3}, {-3e-3, 1.5e-3}, {2e-3, 0.7e-3}};

void expect_consistent(const FlowField& flow,
                       const std::vector<Vec2>& points_to_probe = probe_points) {
  for (const Vec2& x : points_to_probe) {
    const FlowSample sample = flow.sample(x, 0.0);
    EXPECT_EQ(sample.velocity, flow.velocity(x, 0.0)) << flow.describe();
    // Gradient against differences with h = 1e-7 m: rounding ~1e-9 of the
    // gradient's size; 1e-6 allows for the quadratic Poiseuille profile.
    const Mat2 numeric = numerical_gradient(flow, x, 1e-7);
    EXPECT_LT((sample.gradient - numeric).norm(), 1e-6 * (1.0 + sample.gradient.norm()))
        << flow.describe() << " at " << x.transpose();
    // Every flow here is incompressible: trace of grad U = 0.
    EXPECT_NEAR(sample.gradient.trace(), 0.0, 1e-12 * (1.0 + sample.gradient.norm()));
  }
  Eigen::Matrix2Xd points(2, probe_points.size());
  for (std::size_t k = 0; k < probe_points.size(); ++k) points.col(k) = probe_points[k];
  Eigen::Matrix2Xd batch;
  flow.velocities(points, 0.0, batch);
  for (std::size_t k = 0; k < probe_points.size(); ++k)
    EXPECT_EQ(Vec2(batch.col(k)), flow.velocity(probe_points[k], 0.0));
}

TEST(Flows, Uniform) {
  const UniformFlow flow({0.3, -0.2});
  EXPECT_EQ(flow.velocity({5.0, -7.0}, 3.0), Vec2(0.3, -0.2));
  expect_consistent(flow);
}

TEST(Flows, SimpleShear) {
  const SimpleShearFlow flow(50.0, 1e-3);
  EXPECT_DOUBLE_EQ(flow.velocity({2.0, 3e-3}, 0.0).x(), 50.0 * 2e-3);
  EXPECT_EQ(flow.velocity({2.0, 3e-3}, 0.0).y(), 0.0);
  EXPECT_EQ(flow.velocity({-1.0, 1e-3}, 0.0), Vec2::Zero());
  expect_consistent(flow);
}

TEST(Flows, PlanarExtension) {
  const PlanarExtensionFlow flow(20.0, {1e-3, -1e-3});
  EXPECT_EQ(flow.velocity({1e-3, -1e-3}, 0.0), Vec2::Zero());
  EXPECT_DOUBLE_EQ(flow.velocity({2e-3, 0.0}, 0.0).x(), 20.0 * 1e-3);
  EXPECT_DOUBLE_EQ(flow.velocity({2e-3, 0.0}, 0.0).y(), -20.0 * 1e-3);
  expect_consistent(flow);
}

TEST(Flows, PoiseuilleChannel) {
  const PoiseuilleChannelFlow flow(0.8, 4e-3, 1e-3);
  EXPECT_DOUBLE_EQ(flow.velocity({0.0, 1e-3}, 0.0).x(), 0.8);         // centreline
  EXPECT_NEAR(flow.velocity({0.0, 5e-3}, 0.0).x(), 0.0, 1e-15);       // upper wall
  EXPECT_NEAR(flow.velocity({0.0, -3e-3}, 0.0).x(), 0.0, 1e-15);      // lower wall
  EXPECT_DOUBLE_EQ(flow.velocity({0.0, 3e-3}, 0.0).x(), 0.8 * 0.75);  // half way
  EXPECT_EQ(flow.velocity({0.0, 9e-3}, 0.0), Vec2::Zero());           // outside: at rest
  // Mean velocity of the parabola is 2/3 of the centreline value.
  double mean = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k)
    mean += flow.velocity({0.0, -3e-3 + 8e-3 * (k + 0.5) / n}, 0.0).x() / n;
  EXPECT_NEAR(mean / 0.8, 2.0 / 3.0, 1e-8);
  expect_consistent(flow);
}

TEST(Flows, ValidationFlow) {
  const ValidationFlow flow(4.0, 0.0, 3e-3);
  EXPECT_DOUBLE_EQ(flow.velocity({0.0, 0.0}, 0.0).x(), -4.0);
  EXPECT_DOUBLE_EQ(flow.velocity({0.0, 1.5e-3}, 0.0).x(), 4.0);
  EXPECT_DOUBLE_EQ(flow.velocity({0.0, -1.5e-3}, 0.0).x(), 4.0);
  EXPECT_NEAR(flow.velocity({0.0, 0.75e-3}, 0.0).x(), 0.0, 1e-15);
  // Zero mean and zero first moment over the fibre |y| <= L/2.
  double mean = 0.0, moment = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double y = -1.5e-3 + 3e-3 * (k + 0.5) / n;
    mean += flow.velocity({0.0, y}, 0.0).x() / n;
    moment += y * flow.velocity({0.0, y}, 0.0).x() / n;
  }
  EXPECT_NEAR(mean, 0.0, 1e-12);
  EXPECT_NEAR(moment, 0.0, 1e-15);
  // Away from the kink at y = yc, where the gradient jumps.
  expect_consistent(flow, {{0.0, 1e-3}, {1e-3, -2e-3}, {-3e-3, 1.5e-3}});
}

TEST(Flows, TransformedFlowIsTheRotatedAndTranslatedField) {
  // Shear U = (G y, 0) turned by +90 deg about the origin and moved to c:
  // U'(x) = (0, -G (x - c_x)). The point c + (-0.3, 0.5) comes from the
  // original point (0.5, 0.3), where U = (3, 0), turned to (0, 3).
  auto shear = std::make_shared<SimpleShearFlow>(10.0, 0.0);
  const TransformedFlow turned(shear, std::numbers::pi / 2, {1.0, 2.0});
  const Vec2 u = turned.velocity({1.0 - 0.3, 2.0 + 0.5}, 0.0);
  EXPECT_NEAR(u.x(), 0.0, 1e-12);
  EXPECT_NEAR(u.y(), 10.0 * 0.3, 1e-12);
  expect_consistent(turned);
  const TransformedFlow identity(shear, 0.0, Vec2::Zero());
  for (const Vec2& x : probe_points) EXPECT_EQ(identity.velocity(x, 0.0), shear->velocity(x, 0.0));
}

// ---- the fluid's acceleration DU/Dt (docs/inertia.md) ------------------------

// A field given by a function of (x, y) in mm, sampled on an uneven n x n
// grid over [0.5, 1.5]^2 (mm).
template <class Field>
GriddedFlowField sampled_field(int n, GridInterpolation interpolation, Field&& field) {
  NodalField f;
  for (int k = 0; k < n; ++k) {
    const double r = static_cast<double>(k) / (n - 1);
    f.x.push_back(1e-3 * (0.5 + r + 0.05 * std::sin(3.0 * r)));
    f.y.push_back(1e-3 * (0.5 + r * r * 0.5 + 0.5 * r));
  }
  f.u.resize(n, n);
  f.v.resize(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const Vec2 u = field(f.x[i] * 1e3, f.y[j] * 1e3);
      f.u(i, j) = u.x();
      f.v(i, j) = u.y();
    }
  return GriddedFlowField(std::move(f), "sampled", interpolation);
}

// The divergence-free U = (x^2, -2 x y), (U . grad) U = (2 x^3, 2 x^2 y).
GriddedFlowField cubic_acceleration_field(int n) {
  return sampled_field(n, GridInterpolation::bilinear,
                       [](double x, double y) { return Vec2(x * x, -2.0 * x * y); });
}

TEST(Flows, BicubicGriddedFieldIsExactForQuadraticsAndContinuouslyDifferentiable) {
  // Hermite cells from three-point nodal slopes (exact for quadratics on an
  // uneven grid) reproduce a quadratic field and its gradient to rounding;
  // on a smooth field the gradient is continuous across cell edges, where
  // the bilinear interpolant's jumps; and the velocity converges at third
  // order or better (against the bilinear second order).
  auto quadratic = [](double x, double y) {
    return Vec2(x * x - 2 * x * y + 0.5 * y * y, 3 * x * y - y * y + x);
  };
  const GriddedFlowField q = sampled_field(9, GridInterpolation::bicubic, quadratic);
  for (int k = 0; k < 50; ++k) {
    const Vec2 p(1e-3 * (0.55 + 0.9 * ((k * 37) % 50) / 50.0),
                 1e-3 * (0.55 + 0.9 * ((k * 13) % 50) / 50.0));
    const double x = p.x() * 1e3, y = p.y() * 1e3;
    const FlowSample sample = q.sample(p, 0.0);
    EXPECT_LT((sample.velocity - quadratic(x, y)).norm(), 1e-12);
    Mat2 exact;  // d/dx in 1/s: the field's x is in mm
    exact << 2 * x - 2 * y, -2 * x + y, 3 * y + 1, 3 * x - 2 * y;
    EXPECT_LT((sample.gradient - 1e3 * exact).norm(), 1e-8 * (1e3 * exact).norm());
  }
  auto smooth = [](double x, double y) {
    return Vec2(std::sin(2 * x) * std::cos(y), -2 * std::cos(2 * x) * std::sin(y) * 0.5);
  };
  std::vector<double> cubic_errors, linear_errors;
  for (const int n : {11, 21, 41}) {
    for (const GridInterpolation mode : {GridInterpolation::bicubic, GridInterpolation::bilinear}) {
      const GriddedFlowField field = sampled_field(n, mode, smooth);
      double worst = 0.0;
      for (int k = 0; k < 400; ++k) {
        const Vec2 p(1e-3 * (0.6 + 0.8 * ((k * 37) % 400) / 400.0),
                     1e-3 * (0.6 + 0.8 * ((k * 91) % 400) / 400.0));
        worst = std::max(worst, (field.velocity(p, 0.0) - smooth(p.x() * 1e3, p.y() * 1e3)).norm());
      }
      (mode == GridInterpolation::bicubic ? cubic_errors : linear_errors).push_back(worst);
      // Across a cell edge: the gradient from both sides.
      const double edge = field.field().x[n / 2];
      const Mat2 left = field.sample(Vec2(edge * (1 - 1e-12), 1.0e-3), 0.0).gradient;
      const Mat2 right = field.sample(Vec2(edge * (1 + 1e-12), 1.0e-3), 0.0).gradient;
      if (mode == GridInterpolation::bicubic)
        EXPECT_LT((left - right).norm(), 1e-6 * left.norm()) << n;
      else
        EXPECT_GT((left - right).norm(), 1e-3 * left.norm()) << n;  // the bilinear jump
    }
    // The batched lookups are the pointwise ones.
    const GriddedFlowField field = sampled_field(n, GridInterpolation::bicubic, smooth);
    Eigen::Matrix2Xd points(2, 3), velocity;
    Eigen::Matrix4Xd gradient;
    points << 0.7e-3, 1.1e-3, 1.3e-3, 0.9e-3, 0.8e-3, 1.2e-3;
    field.samples(points, 0.0, velocity, gradient);
    for (int k = 0; k < 3; ++k) {
      const FlowSample one = field.sample(points.col(k), 0.0);
      EXPECT_EQ(Vec2(velocity.col(k)), one.velocity);
      EXPECT_EQ(gradient(0, k), one.gradient(0, 0));
      EXPECT_EQ(gradient(3, k), one.gradient(1, 1));
    }
  }
  for (std::size_t i = 0; i + 1 < cubic_errors.size(); ++i) {
    EXPECT_GT(std::log2(cubic_errors[i] / cubic_errors[i + 1]), 2.7)
        << cubic_errors[i] << " then " << cubic_errors[i + 1];
    EXPECT_LT(cubic_errors[i], linear_errors[i]);
  }
}

TEST(Flows, TrackedLookupsAreThePlainOnesWhateverTheHints) {
  // A fibre's nodes keep their cells between right-hand sides; the hints
  // only say where each search starts, so the values must be the plain
  // lookups' bit for bit: fresh hints, hints from points moved a little or
  // across the grid, nonsense hints, points beyond the grid (zero, hint
  // kept), and a caller whose number of points changes.
  auto smooth = [](double x, double y) {
    return Vec2(std::sin(2 * x) * std::cos(y), -std::cos(2 * x) * std::sin(y));
  };
  for (const GridInterpolation mode : {GridInterpolation::bicubic, GridInterpolation::bilinear}) {
    const GriddedFlowField field = sampled_field(41, mode, smooth);
    LookupHints hints;
    Eigen::Matrix2Xd plain_u, tracked_u, plain_su, tracked_su;
    Eigen::Matrix4Xd plain_g, tracked_g;
    auto check = [&](const Eigen::Matrix2Xd& points, const char* what) {
      field.velocities(points, 0.0, plain_u);
      field.tracked_velocities(points, 0.0, tracked_u, &hints);
      field.samples(points, 0.0, plain_su, plain_g);
      field.tracked_samples(points, 0.0, tracked_su, tracked_g, &hints);
      ASSERT_EQ(hints.cells.size(), 2 * static_cast<std::size_t>(points.cols())) << what;
      for (Eigen::Index k = 0; k < points.cols(); ++k) {
        for (int d = 0; d < 2; ++d) {
          EXPECT_EQ(tracked_u(d, k), plain_u(d, k)) << what << " point " << k;
          EXPECT_EQ(tracked_su(d, k), plain_su(d, k)) << what << " point " << k;
        }
        for (int d = 0; d < 4; ++d) EXPECT_EQ(tracked_g(d, k), plain_g(d, k)) << what;
      }
    };
    // A 32-node "fibre" across the grid, moved by a fraction of a cell,
    // then by many cells, then partly off the grid.
    Eigen::Matrix2Xd points(2, 32);
    for (int k = 0; k < 32; ++k) points.col(k) = Vec2(0.55e-3 + 0.9e-3 * k / 31.0, 0.9e-3);
    check(points, "fresh");
    points.row(0).array() += 3e-6;
    points.row(1).array() -= 2e-6;
    check(points, "moved a little");
    points.row(1).array() += 0.4e-3;
    check(points, "moved across many cells");
    points.row(0).array() += 0.5e-3;  // its end beyond x = 1.55 mm
    check(points, "partly off the grid");
    for (std::size_t k = 0; k < hints.cells.size(); ++k)
      hints.cells[k] = static_cast<int>(k % 2 ? -7 : 100000 + k);
    check(points, "nonsense hints");
    check(points.leftCols(5), "fewer points");
    check(points, "more points again");
    // The hints hold each point's cell (x[i] <= x < x[i + 1], the same in
    // y), so the next lookup of a point that stayed in it searches nothing.
    const std::vector<double>& X = field.field().x;
    const std::vector<double>& Y = field.field().y;
    for (Eigen::Index k = 0; k < 5; ++k) {
      const int i = hints.cells[2 * k], j = hints.cells[2 * k + 1];
      ASSERT_GE(i, 0);
      ASSERT_GE(j, 0);
      EXPECT_TRUE(X[i] <= points(0, k) && points(0, k) < X[i + 1]) << k;
      EXPECT_TRUE(Y[j] <= points(1, k) && points(1, k) < Y[j + 1]) << k;
    }
  }
}

TEST(Flows, SolidNodesWithAVelocityAreWarnedOfAndSetToRest) {
  // Walls are at rest: an imported solid node that carries a velocity is a
  // mislabelled node or a moving wall; it is set to zero, and said.
  NodalField f;
  f.x = {0.0, 1e-3, 2e-3};
  f.y = {0.0, 1e-3};
  f.u = Eigen::ArrayXXd::Constant(3, 2, 0.1);
  f.v = Eigen::ArrayXXd::Zero(3, 2);
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(3, 2);
  f.solid(0, 0) = 1;
  std::vector<std::string> warnings;
  const auto previous =
      set_warning_handler([&](const std::string& message) { warnings.push_back(message); });
  const GriddedFlowField field(std::move(f), "moving wall");
  set_warning_handler(previous);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("1 solid nodes carry a velocity (up to 0.1 m/s)"), std::string::npos)
      << warnings[0];
  EXPECT_EQ(field.field().u(0, 0), 0.0);
}

TEST(Flows, AnalyticAccelerationIsGradUTimesU) {
  // The default DU/Dt = (grad U) U: planar extension, U = E (x, -y), gives
  // E^2 (x, y) exactly.
  const PlanarExtensionFlow flow(30.0, Vec2(1e-3, 0.0));
  Eigen::Matrix2Xd points(2, probe_points.size()), velocity, acceleration;
  for (std::size_t k = 0; k < probe_points.size(); ++k) points.col(k) = probe_points[k];
  flow.accelerations(points, 0.0, velocity, acceleration);
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const Vec2 relative = points.col(k) - Vec2(1e-3, 0.0);
    EXPECT_LT((Vec2(acceleration.col(k)) - 900.0 * relative).norm(), 1e-12);
    EXPECT_EQ(Vec2(velocity.col(k)), flow.velocity(points.col(k), 0.0));
  }
}

TEST(Flows, GriddedAccelerationIsContinuousAndSecondOrder) {
  // A gridded field's DU/Dt is interpolated from nodal differences: it is
  // continuous across cell edges (to rounding, where the interpolant's own
  // (grad U) U jumps), and its error against the exact (2 x^3, 2 x^2 y)
  // falls as h^2 (measured order between 1.8 and 2.2 on refinement by 2).
  std::vector<double> errors;
  for (const int n : {11, 21, 41}) {
    const GriddedFlowField field = cubic_acceleration_field(n);
    Eigen::Matrix2Xd points(2, 400), velocity, acceleration;
    for (int k = 0; k < 400; ++k)
      points.col(k) << 1e-3 * (0.6 + 0.8 * ((k * 37) % 400) / 400.0),
          1e-3 * (0.6 + 0.8 * ((k * 91) % 400) / 400.0);
    field.accelerations(points, 0.0, velocity, acceleration);
    double worst = 0.0;
    for (int k = 0; k < 400; ++k) {
      const double x = points(0, k) * 1e3, y = points(1, k) * 1e3;
      // x, y in mm and U in m/s: DU/Dt in m/s^2 is 1e3 (2 x^3, 2 x^2 y).
      const Vec2 exact = 1e3 * Vec2(2 * x * x * x, 2 * x * x * y);
      worst = std::max(worst, (Vec2(acceleration.col(k)) - exact).norm());
    }
    errors.push_back(worst);
    // Across a cell edge: the two sides agree to rounding.
    const double edge = field.field().x[n / 2];
    Eigen::Matrix2Xd across(2, 2), u2, a2;
    across << edge * (1 - 1e-12), edge * (1 + 1e-12), 1.0e-3, 1.0e-3;
    field.accelerations(across, 0.0, u2, a2);
    EXPECT_LT((a2.col(0) - a2.col(1)).norm(), 1e-9 * a2.col(0).norm());
  }
  for (std::size_t i = 0; i + 1 < errors.size(); ++i) {
    const double order = std::log2(errors[i] / errors[i + 1]);
    EXPECT_GT(order, 1.8) << errors[i] << " then " << errors[i + 1];
    EXPECT_LT(order, 2.2) << errors[i] << " then " << errors[i + 1];
  }
}

}  // namespace
}  // namespace fibreflow
