#include "fibreflow/flow/gridded_flow.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "fibreflow/base/csv.hpp"
#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/files.hpp"

namespace fibreflow {
namespace {

void check_axis(const std::vector<double>& axis, const char* name, const std::string& where) {
  if (axis.size() < 2)
    throw InputError(
        fmt::format("{}: the grid needs at least 2 {} nodes, has {}", where, name, axis.size()));
  for (std::size_t k = 0; k < axis.size(); ++k) {
    if (!std::isfinite(axis[k]))
      throw InputError(fmt::format("{}: {} coordinate {} is not finite", where, name, k));
    if (k > 0 && !(axis[k] > axis[k - 1]))
      throw InputError(
          fmt::format("{}: {} coordinates must increase strictly (node {}: {} after {})", where,
                      name, k, axis[k], axis[k - 1]));
  }
}

// The cell [axis[i], axis[i+1]) holding v, found by walking from `i` (the
// previous point's cell: fibre nodes are close together), with the last
// cell closed. Same answer as upper_bound - 1, clamped.
int cell_walk(const std::vector<double>& axis, double v, int i) {
  const int last = static_cast<int>(axis.size()) - 2;
  i = std::clamp(i, 0, last);
  for (int walk = 0; walk < 2; ++walk) {
    if (i > 0 && v < axis[i]) {
      --i;
    } else if (i < last && v >= axis[i + 1]) {
      ++i;
    } else {
      return i;
    }
  }
  if ((i > 0 && v < axis[i]) || (i < last && v >= axis[i + 1]))
    i = std::clamp(
        static_cast<int>(std::upper_bound(axis.begin(), axis.end(), v) - axis.begin()) - 1, 0,
        last);
  return i;
}

// The same, with the common case (still in the previous point's cell)
// inline in the lookup loops: a call per axis and point was an eighth of a
// population's instructions.
[[gnu::always_inline]] inline int cell_from(const std::vector<double>& axis, double v, int i) {
  if (i >= 0 && static_cast<std::size_t>(i) + 1 < axis.size() && v >= axis[i] && v < axis[i + 1])
    return i;
  return cell_walk(axis, v, i);
}

}  // namespace

GriddedFlowField::GriddedFlowField(NodalField field, std::string description,
                                   GridInterpolation interpolation)
    : field_(std::move(field)), description_(std::move(description)) {
  const std::string& where = description_;
  check_axis(field_.x, "x", where);
  check_axis(field_.y, "y", where);
  const Eigen::Index nx = static_cast<Eigen::Index>(field_.x.size());
  const Eigen::Index ny = static_cast<Eigen::Index>(field_.y.size());
  if (field_.u.rows() != nx || field_.u.cols() != ny || field_.v.rows() != nx ||
      field_.v.cols() != ny)
    throw InputError(fmt::format("{}: velocity arrays are not {} x {}", where, nx, ny));
  if (field_.solid.size() == 0)
    field_.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(nx, ny);
  if (field_.solid.rows() != nx || field_.solid.cols() != ny)
    throw InputError(fmt::format("{}: solid mask is not {} x {}", where, nx, ny));
  bool any_fluid = false;
  long moving_solid = 0;
  double fastest_solid = 0.0;
  for (Eigen::Index j = 0; j < ny; ++j)
    for (Eigen::Index i = 0; i < nx; ++i) {
      if (field_.solid(i, j)) {
        // Walls are at rest: a velocity at a solid node is set to zero, and
        // said (a mislabelled node, or a moving wall this model lacks).
        const double speed = std::hypot(field_.u(i, j), field_.v(i, j));
        if (speed != 0.0) {
          ++moving_solid;
          fastest_solid = std::max(fastest_solid, std::isfinite(speed) ? speed : HUGE_VAL);
        }
        field_.u(i, j) = field_.v(i, j) = 0.0;
        continue;
      }
      any_fluid = true;
      if (!std::isfinite(field_.u(i, j)) || !std::isfinite(field_.v(i, j)))
        throw InputError(fmt::format("{}: velocity at node ({}, {}) = ({}, {}) m is not finite",
                                     where, field_.x[i], field_.y[j], field_.u(i, j),
                                     field_.v(i, j)));
    }
  if (!any_fluid) throw InputError(fmt::format("{}: every node is solid", where));
  if (moving_solid > 0)
    warn(
        fmt::format("{}: {} solid nodes carry a velocity (up to {:g} m/s); walls are at rest, "
                    "so it is set to zero",
                    where, moving_solid, fastest_solid));
  for (std::size_t i = 0; i + 1 < field_.x.size(); ++i)
    inverse_dx_.push_back(1.0 / (field_.x[i + 1] - field_.x[i]));
  for (std::size_t j = 0; j + 1 < field_.y.size(); ++j)
    inverse_dy_.push_back(1.0 / (field_.y[j + 1] - field_.y[j]));
  nodes_.resize(2, nx * ny);
  for (Eigen::Index j = 0; j < ny; ++j)
    for (Eigen::Index i = 0; i < nx; ++i) nodes_.col(i + nx * j) << field_.u(i, j), field_.v(i, j);
  // (U . grad) U at the nodes: three-point differences on the uneven grid
  // (second order), one-sided at the grid's edges; solid nodes, at rest,
  // have none.
  auto derivative = [](const std::vector<double>& axis, Eigen::Index k, Eigen::Index n,
                       const auto& value) {
    if (n < 2) return 0.0;
    if (k == 0) return (value(1) - value(0)) / (axis[1] - axis[0]);
    if (k == n - 1) return (value(n - 1) - value(n - 2)) / (axis[n - 1] - axis[n - 2]);
    const double h1 = axis[k] - axis[k - 1], h2 = axis[k + 1] - axis[k];
    return (h1 * h1 * value(k + 1) - h2 * h2 * value(k - 1) + (h2 * h2 - h1 * h1) * value(k)) /
           (h1 * h2 * (h1 + h2));
  };
  acceleration_nodes_.setZero(2, nx * ny);
  gradient_nodes_.setZero(4, nx * ny);
  for (Eigen::Index j = 0; j < ny; ++j)
    for (Eigen::Index i = 0; i < nx; ++i) {
      if (field_.solid(i, j)) continue;
      Mat2 gradient;
      for (int d = 0; d < 2; ++d) {
        const Eigen::ArrayXXd& f = d == 0 ? field_.u : field_.v;
        gradient(d, 0) = derivative(field_.x, i, nx, [&](Eigen::Index k) { return f(k, j); });
        gradient(d, 1) = derivative(field_.y, j, ny, [&](Eigen::Index k) { return f(i, k); });
      }
      acceleration_nodes_.col(i + nx * j) = gradient * nodes_.col(i + nx * j);
      gradient_nodes_.col(i + nx * j) = gradient.reshaped();
    }
  interpolation_ = interpolation;
  if (interpolation_ == GridInterpolation::bicubic) {
    // Nodal slopes for the Hermite cells: three-point differences at a
    // fluid node (a solid neighbour is the wall at rest), one-sided toward
    // the fluid at a solid node with a fluid neighbour (its other side is
    // inside the wall), none inside a wall.
    // One-sided three-point slope at k from k, k + step, k + 2 step (second
    // order, exact for quadratics); two-point where only one neighbour is.
    auto one_sided = [](const std::vector<double>& axis, Eigen::Index k, int step, bool third,
                        const auto& value) {
      const double h1 = axis[k + step] - axis[k];
      if (!third) return (value(k + step) - value(k)) / h1;
      const double h2 = axis[k + 2 * step] - axis[k + step];
      return -(2 * h1 + h2) / (h1 * (h1 + h2)) * value(k) +
             (h1 + h2) / (h1 * h2) * value(k + step) - h1 / (h2 * (h1 + h2)) * value(k + 2 * step);
    };
    auto slope = [&](const std::vector<double>& axis, Eigen::Index k, Eigen::Index n, bool solid,
                     const auto& value, const auto& is_solid) {
      if (n < 2) return 0.0;
      const bool before = k > 0 && (solid ? !is_solid(k - 1) : true);
      const bool after = k + 1 < n && (solid ? !is_solid(k + 1) : true);
      if (solid && !before && !after) return 0.0;  // inside a wall
      if (after && !before)
        return one_sided(axis, k, 1, k + 2 < n && (!solid || !is_solid(k + 2)), value);
      if (before && !after)
        return one_sided(axis, k, -1, k >= 2 && (!solid || !is_solid(k - 2)), value);
      return derivative(axis, k, n, value);
    };
    hermite_nodes_.setZero(8, nx * ny);
    Eigen::ArrayXXd du_dx(nx, ny), dv_dx(nx, ny);
    for (Eigen::Index j = 0; j < ny; ++j)
      for (Eigen::Index i = 0; i < nx; ++i) {
        const bool solid = field_.solid(i, j);
        auto solid_x = [&](Eigen::Index k) { return field_.solid(k, j) != 0; };
        auto solid_y = [&](Eigen::Index k) { return field_.solid(i, k) != 0; };
        auto u_x = [&](Eigen::Index k) { return field_.u(k, j); };
        auto v_x = [&](Eigen::Index k) { return field_.v(k, j); };
        auto u_y = [&](Eigen::Index k) { return field_.u(i, k); };
        auto v_y = [&](Eigen::Index k) { return field_.v(i, k); };
        du_dx(i, j) = slope(field_.x, i, nx, solid, u_x, solid_x);
        dv_dx(i, j) = slope(field_.x, i, nx, solid, v_x, solid_x);
        auto& h = hermite_nodes_;
        const Eigen::Index c = i + nx * j;
        h(0, c) = field_.u(i, j);
        h(1, c) = field_.v(i, j);
        h(2, c) = du_dx(i, j);
        h(3, c) = dv_dx(i, j);
        h(4, c) = slope(field_.y, j, ny, solid, u_y, solid_y);
        h(5, c) = slope(field_.y, j, ny, solid, v_y, solid_y);
      }
    // The cross slope: the y-slope of the x-slopes, by the same rule.
    for (Eigen::Index j = 0; j < ny; ++j)
      for (Eigen::Index i = 0; i < nx; ++i) {
        const bool solid = field_.solid(i, j);
        auto solid_y = [&](Eigen::Index k) { return field_.solid(i, k) != 0; };
        const Eigen::Index c = i + nx * j;
        hermite_nodes_(6, c) = slope(
            field_.y, j, ny, solid, [&](Eigen::Index k) { return du_dx(i, k); }, solid_y);
        hermite_nodes_(7, c) = slope(
            field_.y, j, ny, solid, [&](Eigen::Index k) { return dv_dx(i, k); }, solid_y);
      }
  }
}

bool GriddedFlowField::locate(const Vec2& x, int& i, int& j, double& s, double& t) const {
  const auto& X = field_.x;
  const auto& Y = field_.y;
  if (!(x.x() >= X.front() && x.x() <= X.back() && x.y() >= Y.front() && x.y() <= Y.back()))
    return false;
  i = cell_from(X, x.x(), i);
  j = cell_from(Y, x.y(), j);
  s = (x.x() - X[i]) * inverse_dx_[i];
  t = (x.y() - Y[j]) * inverse_dy_[j];
  return true;
}

bool GriddedFlowField::contains(const Vec2& x) const {
  int i = 0, j = 0;
  double s, t;
  return locate(x, i, j, s, t);
}

bool GriddedFlowField::in_fluid(const Vec2& x) const {
  int i = static_cast<int>(field_.x.size()) / 2, j = static_cast<int>(field_.y.size()) / 2;
  double s, t;
  if (!locate(x, i, j, s, t)) return false;
  return !field_.solid(i, j) && !field_.solid(i + 1, j) && !field_.solid(i, j + 1) &&
         !field_.solid(i + 1, j + 1);
}

Vec2 GriddedFlowField::interpolate(int i, int j, double s, double t) const {
  const Eigen::Index nx = static_cast<Eigen::Index>(field_.x.size());
  const Eigen::Index base = i + nx * j;
  return (1 - t) * ((1 - s) * nodes_.col(base) + s * nodes_.col(base + 1)) +
         t * ((1 - s) * nodes_.col(base + nx) + s * nodes_.col(base + nx + 1));
}

// Inlined into the lookups (all in this file): the call and its arguments
// cost half as much as the interpolation.
[[gnu::always_inline]] inline void GriddedFlowField::hermite_in_cell(int i, int j, double s,
                                                                     double t, Vec2& velocity,
                                                                     Mat2* gradient) const {
  const Eigen::Index nx = static_cast<Eigen::Index>(field_.x.size());
  const double hx = field_.x[i + 1] - field_.x[i], hy = field_.y[j + 1] - field_.y[j];
  // Cubic Hermite bases on [0, 1]: values (H) and slopes (G) at 0 and 1,
  // and their derivatives.
  const double s2 = s * s, s3 = s2 * s, t2 = t * t, t3 = t2 * t;
  const double Hs[2] = {1 - 3 * s2 + 2 * s3, 3 * s2 - 2 * s3};
  const double Gs[2] = {(s - 2 * s2 + s3) * hx, (s3 - s2) * hx};
  const double Ht[2] = {1 - 3 * t2 + 2 * t3, 3 * t2 - 2 * t3};
  const double Gt[2] = {(t - 2 * t2 + t3) * hy, (t3 - t2) * hy};
  // The tensor product, summed over x first: along row b of the cell,
  //   A_b = sum_a Hs_a f + Gs_a f_x,   B_b = sum_a Hs_a f_y + Gs_a f_xy,
  // then u = sum_b Ht_b A_b + Gt_b B_b (and d/dy with the t-derivatives,
  // d/dx with the s-derivatives in A_b, B_b).
  double A[2][2], B[2][2];  // [b][component]
  for (int b = 0; b < 2; ++b) {
    const double* n0 = hermite_nodes_.data() + 8 * (i + nx * (j + b));
    const double* n1 = n0 + 8;
    for (int d = 0; d < 2; ++d) {
      A[b][d] = Hs[0] * n0[d] + Gs[0] * n0[2 + d] + Hs[1] * n1[d] + Gs[1] * n1[2 + d];
      B[b][d] = Hs[0] * n0[4 + d] + Gs[0] * n0[6 + d] + Hs[1] * n1[4 + d] + Gs[1] * n1[6 + d];
    }
  }
  for (int d = 0; d < 2; ++d)
    velocity(d) = Ht[0] * A[0][d] + Gt[0] * B[0][d] + Ht[1] * A[1][d] + Gt[1] * B[1][d];
  if (!gradient) return;
  const double dHs[2] = {(6 * s2 - 6 * s) / hx, (6 * s - 6 * s2) / hx};
  const double dGs[2] = {1 - 4 * s + 3 * s2, 3 * s2 - 2 * s};
  const double dHt[2] = {(6 * t2 - 6 * t) / hy, (6 * t - 6 * t2) / hy};
  const double dGt[2] = {1 - 4 * t + 3 * t2, 3 * t2 - 2 * t};
  for (int d = 0; d < 2; ++d) {
    double ux = 0.0;
    for (int b = 0; b < 2; ++b) {
      const double* n0 = hermite_nodes_.data() + 8 * (i + nx * (j + b));
      const double* n1 = n0 + 8;
      const double Ax = dHs[0] * n0[d] + dGs[0] * n0[2 + d] + dHs[1] * n1[d] + dGs[1] * n1[2 + d];
      const double Bx =
          dHs[0] * n0[4 + d] + dGs[0] * n0[6 + d] + dHs[1] * n1[4 + d] + dGs[1] * n1[6 + d];
      ux += Ht[b] * Ax + Gt[b] * Bx;
    }
    (*gradient)(d, 0) = ux;
    (*gradient)(d, 1) = dHt[0] * A[0][d] + dGt[0] * B[0][d] + dHt[1] * A[1][d] + dGt[1] * B[1][d];
  }
}

Vec2 GriddedFlowField::velocity(const Vec2& x, double) const {
  int i = static_cast<int>(field_.x.size()) / 2, j = static_cast<int>(field_.y.size()) / 2;
  double s, t;
  if (!locate(x, i, j, s, t)) return Vec2::Zero();
  if (interpolation_ == GridInterpolation::bicubic) {
    Vec2 u;
    hermite_in_cell(i, j, s, t, u, nullptr);
    return u;
  }
  return interpolate(i, j, s, t);
}

// The interpolant's own derivative in the cell: what the fibre's equations
// see, so their Jacobian is exact (it jumps across cell edges).
FlowSample GriddedFlowField::sample_in_cell(int i, int j, double s, double t) const {
  const Eigen::Index nx = static_cast<Eigen::Index>(field_.x.size());
  const Eigen::Index base = i + nx * j;
  const Vec2 f00 = nodes_.col(base), f10 = nodes_.col(base + 1), f01 = nodes_.col(base + nx),
             f11 = nodes_.col(base + nx + 1);
  FlowSample result;
  result.velocity = (1 - t) * ((1 - s) * f00 + s * f10) + t * ((1 - s) * f01 + s * f11);
  result.gradient.col(0) = ((1 - t) * (f10 - f00) + t * (f11 - f01)) * inverse_dx_[i];
  result.gradient.col(1) = ((1 - s) * (f01 - f00) + s * (f11 - f10)) * inverse_dy_[j];
  return result;
}

FlowSample GriddedFlowField::sample(const Vec2& x, double) const {
  int i = static_cast<int>(field_.x.size()) / 2, j = static_cast<int>(field_.y.size()) / 2;
  double s, t;
  if (!locate(x, i, j, s, t)) return {};
  if (interpolation_ == GridInterpolation::bicubic) {
    FlowSample result;
    hermite_in_cell(i, j, s, t, result.velocity, &result.gradient);
    return result;
  }
  return sample_in_cell(i, j, s, t);
}

// The batched lookups of a right-hand side or a Jacobian: locate() for
// each point, the cell search starting from the point's cell in `hints`
// (the last call's, when given and known) or else from the previous
// point's, and visit(k, corners) with the interleaved (u, v) of the cell's four
// corners, its cell (i, j) and local coordinates (s, t); outside(k) for a
// point beyond the grid. Same arithmetic, in the same order, as the
// one-point lookups.
struct CellCorners {
  const double* f00;  // (u, v) at (i, j), then at (i + 1, j)
  const double* f01;  // (u, v) at (i, j + 1), then at (i + 1, j + 1)
  int i, j;
  double s, t;
};

template <class Visit, class Outside>
void for_each_cell(const NodalField& field, const Eigen::Matrix2Xd& nodes,
                   const std::vector<double>& inverse_dx, const std::vector<double>& inverse_dy,
                   const Eigen::Matrix2Xd& points, LookupHints* hints, Visit&& visit,
                   Outside&& outside) {
  const std::vector<double>& X = field.x;
  const std::vector<double>& Y = field.y;
  const double x_first = X.front(), x_last = X.back(), y_first = Y.front(), y_last = Y.back();
  const std::ptrdiff_t nx = static_cast<std::ptrdiff_t>(X.size());
  const double* point = points.data();
  int i = static_cast<int>(X.size()) / 2, j = static_cast<int>(Y.size()) / 2;
  int* hint = nullptr;
  if (hints) {
    hints->cells.resize(2 * static_cast<std::size_t>(points.cols()), -1);
    hint = hints->cells.data();
  }
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const double px = point[2 * k], py = point[2 * k + 1];
    if (!(px >= x_first && px <= x_last && py >= y_first && py <= y_last)) {
      outside(k);
      continue;
    }
    if (hint && hint[2 * k] >= 0) {
      i = hint[2 * k];
      j = hint[2 * k + 1];
    }
    i = cell_from(X, px, i);
    j = cell_from(Y, py, j);
    if (hint) {
      hint[2 * k] = i;
      hint[2 * k + 1] = j;
    }
    const double* f00 = nodes.data() + 2 * (i + nx * j);
    visit(k, CellCorners{f00, f00 + 2 * nx, i, j, (px - X[i]) * inverse_dx[i],
                         (py - Y[j]) * inverse_dy[j]});
  }
}

namespace {

/// Bilinear interpolation of the 2-vectors at the nodes (`nodes`, column
/// i + nx j) at each point; 0 outside the grid.
void interpolate_nodes(const NodalField& field, const Eigen::Matrix2Xd& nodes,
                       const std::vector<double>& inverse_dx, const std::vector<double>& inverse_dy,
                       const Eigen::Matrix2Xd& points, Eigen::Matrix2Xd& out,
                       LookupHints* hints = nullptr) {
  out.resize(2, points.cols());
  double* u = out.data();
  for_each_cell(
      field, nodes, inverse_dx, inverse_dy, points, hints,
      [u](Eigen::Index k, const CellCorners& c) {
        const double s = c.s, t = c.t;
        for (int d = 0; d < 2; ++d)
          u[2 * k + d] = (1 - t) * ((1 - s) * c.f00[d] + s * c.f00[2 + d]) +
                         t * ((1 - s) * c.f01[d] + s * c.f01[2 + d]);
      },
      [u](Eigen::Index k) { u[2 * k] = u[2 * k + 1] = 0.0; });
}

}  // namespace

void GriddedFlowField::velocities(const Eigen::Matrix2Xd& points, double t,
                                  Eigen::Matrix2Xd& out) const {
  tracked_velocities(points, t, out, nullptr);
}

void GriddedFlowField::tracked_velocities(const Eigen::Matrix2Xd& points, double,
                                          Eigen::Matrix2Xd& out, LookupHints* hints) const {
  if (interpolation_ == GridInterpolation::bicubic) {
    out.resize(2, points.cols());
    for_each_cell(
        field_, nodes_, inverse_dx_, inverse_dy_, points, hints,
        [&](Eigen::Index k, const CellCorners& c) {
          Vec2 u;
          hermite_in_cell(c.i, c.j, c.s, c.t, u, nullptr);
          out.col(k) = u;
        },
        [&](Eigen::Index k) { out.col(k).setZero(); });
    return;
  }
  interpolate_nodes(field_, nodes_, inverse_dx_, inverse_dy_, points, out, hints);
}

void GriddedFlowField::accelerations(const Eigen::Matrix2Xd& points, double t,
                                     Eigen::Matrix2Xd& velocity,
                                     Eigen::Matrix2Xd& acceleration) const {
  velocities(points, t, velocity);
  interpolate_nodes(field_, acceleration_nodes_, inverse_dx_, inverse_dy_, points, acceleration);
}

Eigen::Matrix2Xd GriddedFlowField::cross_convection_nodes(const GriddedFlowField& other) const {
  if (other.nodes_.cols() != nodes_.cols() || other.field_.x != field_.x ||
      other.field_.y != field_.y)
    throw std::invalid_argument("cross_convection_nodes: the fields' grids differ");
  Eigen::Matrix2Xd cross(2, nodes_.cols());
  for (Eigen::Index k = 0; k < nodes_.cols(); ++k) {
    const Mat2 a = gradient_nodes_.col(k).reshaped(2, 2),
               b = other.gradient_nodes_.col(k).reshaped(2, 2);
    cross.col(k) = a * other.nodes_.col(k) + b * nodes_.col(k);
  }
  return cross;
}

void GriddedFlowField::interpolate_node_values(const Eigen::Matrix2Xd& node_values,
                                               const Eigen::Matrix2Xd& points,
                                               Eigen::Matrix2Xd& out) const {
  interpolate_nodes(field_, node_values, inverse_dx_, inverse_dy_, points, out);
}

// As velocities(), with sample_in_cell()'s gradient of the interpolant.
void GriddedFlowField::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                               Eigen::Matrix4Xd& gradient) const {
  tracked_samples(points, t, velocity, gradient, nullptr);
}

void GriddedFlowField::tracked_samples(const Eigen::Matrix2Xd& points, double,
                                       Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient,
                                       LookupHints* hints) const {
  velocity.resize(2, points.cols());
  gradient.resize(4, points.cols());
  if (interpolation_ == GridInterpolation::bicubic) {
    for_each_cell(
        field_, nodes_, inverse_dx_, inverse_dy_, points, hints,
        [&](Eigen::Index k, const CellCorners& c) {
          Vec2 u;
          Mat2 G;
          hermite_in_cell(c.i, c.j, c.s, c.t, u, &G);
          velocity.col(k) = u;
          gradient.col(k) << G(0, 0), G(1, 0), G(0, 1), G(1, 1);
        },
        [&](Eigen::Index k) {
          velocity.col(k).setZero();
          gradient.col(k).setZero();
        });
    return;
  }
  double* u = velocity.data();
  double* g = gradient.data();
  const double* inverse_dx = inverse_dx_.data();
  const double* inverse_dy = inverse_dy_.data();
  for_each_cell(
      field_, nodes_, inverse_dx_, inverse_dy_, points, hints,
      [=](Eigen::Index k, const CellCorners& c) {
        const double s = c.s, t = c.t;
        for (int d = 0; d < 2; ++d) {
          const double a = c.f00[d], b = c.f00[2 + d], e = c.f01[d], f = c.f01[2 + d];
          u[2 * k + d] = (1 - t) * ((1 - s) * a + s * b) + t * ((1 - s) * e + s * f);
          g[4 * k + d] = ((1 - t) * (b - a) + t * (f - e)) * inverse_dx[c.i];      // d u_d / dx
          g[4 * k + 2 + d] = ((1 - s) * (e - a) + s * (f - b)) * inverse_dy[c.j];  // d u_d / dy
        }
      },
      [=](Eigen::Index k) {
        u[2 * k] = u[2 * k + 1] = 0.0;
        for (int d = 0; d < 4; ++d) g[4 * k + d] = 0.0;
      });
}

// ---- VTK legacy --------------------------------------------------------------

void write_vtk_rectilinear(const std::filesystem::path& path, const NodalField& f,
                           const std::string& title) {
  LineFile file(path);
  file.write_line("# vtk DataFile Version 3.0");
  file.write_line(title.empty() ? "fibreflow field" : title);
  file.write_line("ASCII");
  file.write_line("DATASET RECTILINEAR_GRID");
  file.write_line(fmt::format("DIMENSIONS {} {} 1", f.x.size(), f.y.size()));
  auto axis = [&](const char* name, const std::vector<double>& values) {
    file.write_line(fmt::format("{} {} double", name, values.size()));
    std::string line;
    for (double v : values) line += fmt::format("{} ", v);  // shortest round trip
    file.write_line(line);
  };
  axis("X_COORDINATES", f.x);
  axis("Y_COORDINATES", f.y);
  axis("Z_COORDINATES", {0.0});
  file.write_line(fmt::format("POINT_DATA {}", f.x.size() * f.y.size()));
  file.write_line("VECTORS velocity double");
  for (std::size_t j = 0; j < f.y.size(); ++j)
    for (std::size_t i = 0; i < f.x.size(); ++i)
      file.write_line(fmt::format("{} {} 0", f.u(i, j), f.v(i, j)));
  file.write_line("SCALARS solid int 1");
  file.write_line("LOOKUP_TABLE default");
  for (std::size_t j = 0; j < f.y.size(); ++j)
    for (std::size_t i = 0; i < f.x.size(); ++i)
      file.write_line(f.solid.size() ? (f.solid(i, j) ? "1" : "0") : "0");
  file.flush();
}

namespace {

/// Whitespace-separated tokens with the line each came from.
class Tokens {
 public:
  explicit Tokens(const std::filesystem::path& path) : file_(path.string()) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(fmt::format("{}: cannot open the flow file", file_));
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      lines_.push_back(line);
      std::istringstream words(line);
      std::string word;
      while (words >> word) tokens_.push_back({word, number});
    }
  }
  const std::string& file() const { return file_; }
  const std::vector<std::string>& lines() const { return lines_; }
  bool done() const { return next_ >= tokens_.size(); }
  std::size_t remaining() const { return tokens_.size() - std::min(next_, tokens_.size()); }
  int line() const { return done() ? static_cast<int>(lines_.size()) : tokens_[next_].second; }
  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(fmt::format("{}:{}: {}", file_, line(), message));
  }
  std::string word(const std::string& what) {
    if (done()) fail(fmt::format("file ends early: expected {}", what));
    return tokens_[next_++].first;
  }
  void expect(const std::string& keyword) {
    const std::string w = word(keyword);
    if (!iequal(w, keyword)) {
      --next_;
      fail(fmt::format("expected {}, found '{}'", keyword, w));
    }
  }
  double number(const std::string& what) {
    const std::string w = word(what);
    char* end = nullptr;
    const double value = std::strtod(w.c_str(), &end);
    // Decimal only: strtod also reads hexadecimal (0x10 is 16).
    if (end == w.c_str() || *end != '\0' || w.find_first_of("xX") != std::string::npos) {
      --next_;
      fail(fmt::format("expected {} (a number), found '{}'", what, w));
    }
    if (!std::isfinite(value)) {
      --next_;
      fail(fmt::format("{} is not finite ('{}')", what, w));
    }
    return value;
  }
  long count(const std::string& what) {
    const double value = number(what);
    if (value < 0 || value != std::floor(value)) {
      --next_;
      fail(fmt::format("{} must be a non-negative integer", what));
    }
    if (value > 1e8) {
      --next_;
      fail(fmt::format("{} {:g} is larger than fibreflow reads (at most 1e8)", what, value));
    }
    return static_cast<long>(value);
  }
  void skip_to_line_after(int line_number) {
    while (!done() && tokens_[next_].second <= line_number) ++next_;
  }
  static bool iequal(const std::string& a, const std::string& b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char p, char q) {
             return std::toupper(p) == std::toupper(q);
           });
  }

 private:
  std::string file_;
  std::vector<std::string> lines_;
  std::vector<std::pair<std::string, int>> tokens_;
  std::size_t next_ = 0;
};

}  // namespace

NodalField read_vtk_legacy(const std::filesystem::path& path, const std::string& vector_name,
                           const std::string& mask_name, bool mask_required) {
  Tokens in(path);
  const auto& lines = in.lines();
  if (lines.size() < 4 || lines[0].rfind("# vtk DataFile", 0) != 0)
    throw InputError(fmt::format(
        "{}:1: not a VTK legacy file (first line must start '# vtk DataFile')", path.string()));
  // Line 2 is a free title; tokens start on line 3.
  in.skip_to_line_after(2);
  const std::string format = in.word("ASCII");
  if (Tokens::iequal(format, "BINARY"))
    throw InputError(
        fmt::format("{}:3: binary VTK is not supported; save the file as ASCII", path.string()));
  if (!Tokens::iequal(format, "ASCII")) in.fail("expected ASCII");
  in.expect("DATASET");
  const std::string dataset = in.word("a dataset type");
  NodalField f;
  long nx = 0, ny = 0;
  if (Tokens::iequal(dataset, "RECTILINEAR_GRID") || Tokens::iequal(dataset, "STRUCTURED_POINTS")) {
    const bool rectilinear = Tokens::iequal(dataset, "RECTILINEAR_GRID");
    in.expect("DIMENSIONS");
    nx = in.count("the x dimension");
    ny = in.count("the y dimension");
    const long nz = in.count("the z dimension");
    if (nz != 1)
      in.fail(fmt::format("only 2-D grids are supported (z dimension {} must be 1)", nz));
    if (nx < 2 || ny < 2) in.fail("the grid needs at least 2 x 2 nodes");
    // Before allocating: the velocity alone needs 3 numbers per node.
    if (3.0 * static_cast<double>(nx) * static_cast<double>(ny) >
        static_cast<double>(in.remaining()))
      in.fail(fmt::format(
          "the file is too short for a {} x {} grid: its velocity needs {} numbers, {} words "
          "remain (truncated?)",
          nx, ny, 3 * nx * ny, in.remaining()));
    if (rectilinear) {
      auto axis = [&](const char* keyword, long n, std::vector<double>& out) {
        in.expect(keyword);
        if (in.count("the coordinate count") != n)
          in.fail(fmt::format("{} count does not match DIMENSIONS", keyword));
        in.word("the coordinate type");
        for (long k = 0; k < n; ++k)
          out.push_back(in.number(fmt::format("{} value {}", keyword, k)));
      };
      std::vector<double> z;
      axis("X_COORDINATES", nx, f.x);
      axis("Y_COORDINATES", ny, f.y);
      axis("Z_COORDINATES", 1, z);
    } else {
      double origin[3] = {0, 0, 0}, spacing[3] = {1, 1, 1};
      for (int item = 0; item < 2; ++item) {
        const std::string key = in.word("ORIGIN or SPACING");
        double* target = Tokens::iequal(key, "ORIGIN") ? origin
                         : (Tokens::iequal(key, "SPACING") || Tokens::iequal(key, "ASPECT_RATIO"))
                             ? spacing
                             : nullptr;
        if (!target) in.fail(fmt::format("expected ORIGIN or SPACING, found '{}'", key));
        for (int c = 0; c < 3; ++c) target[c] = in.number(key);
      }
      if (!(spacing[0] > 0 && spacing[1] > 0)) in.fail("SPACING must be positive");
      for (long k = 0; k < nx; ++k) f.x.push_back(origin[0] + spacing[0] * static_cast<double>(k));
      for (long k = 0; k < ny; ++k) f.y.push_back(origin[1] + spacing[1] * static_cast<double>(k));
    }
  } else {
    in.fail(fmt::format("dataset {} is not supported (use RECTILINEAR_GRID or STRUCTURED_POINTS)",
                        dataset));
  }
  in.expect("POINT_DATA");
  const long points = in.count("the point count");
  if (points != nx * ny)
    in.fail(fmt::format("POINT_DATA {} does not match the grid's {} nodes", points, nx * ny));
  bool have_velocity = false, have_mask = false;
  f.u = Eigen::ArrayXXd::Zero(nx, ny);
  f.v = Eigen::ArrayXXd::Zero(nx, ny);
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(nx, ny);
  while (!in.done()) {
    const std::string section = in.word("a data section");
    if (Tokens::iequal(section, "VECTORS")) {
      const std::string name = in.word("the vector name");
      in.word("the vector type");
      const bool wanted = !have_velocity && (vector_name.empty() || name == vector_name);
      for (long j = 0; j < ny; ++j)
        for (long i = 0; i < nx; ++i) {
          const double u = in.number(fmt::format("{} x component at node {}", name, i + nx * j));
          const double v = in.number(fmt::format("{} y component at node {}", name, i + nx * j));
          in.number(fmt::format("{} z component at node {}", name, i + nx * j));
          if (wanted) {
            f.u(i, j) = u;
            f.v(i, j) = v;
          }
        }
      have_velocity = have_velocity || wanted;
    } else if (Tokens::iequal(section, "SCALARS")) {
      const std::string name = in.word("the scalar name");
      in.word("the scalar type");
      // Optional component count, then LOOKUP_TABLE.
      std::string next = in.word("LOOKUP_TABLE");
      long components = 1;
      if (!Tokens::iequal(next, "LOOKUP_TABLE")) {
        components = std::strtol(next.c_str(), nullptr, 10);
        if (components < 1 || components > 4) in.fail("bad SCALARS component count");
        in.expect("LOOKUP_TABLE");
      }
      in.word("the lookup table name");
      have_mask = have_mask || name == mask_name;
      for (long j = 0; j < ny; ++j)
        for (long i = 0; i < nx; ++i)
          for (long c = 0; c < components; ++c) {
            const double value = in.number(fmt::format("{} at node {}", name, i + nx * j));
            if (name == mask_name && c == 0) f.solid(i, j) = value != 0.0;
          }
    } else {
      in.fail(fmt::format("data section '{}' is not supported (VECTORS and SCALARS are)", section));
    }
  }
  if (!have_velocity)
    throw InputError(fmt::format("{}: no VECTORS {}found", path.string(),
                                 vector_name.empty() ? "" : "named '" + vector_name + "' "));
  if (mask_required && !have_mask)
    throw InputError(fmt::format("{}: no SCALARS named '{}' found (the mask the case names)",
                                 path.string(), mask_name));
  return f;
}

NodalField read_csv_field(const std::filesystem::path& path, const std::string& mask_name,
                          bool mask_required) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open the flow file", file));
  std::string line;
  // Comment lines (#) and blank lines before the header are skipped, and a
  // UTF-8 byte-order mark is not part of the first column's name.
  int number = 0;
  for (;;) {
    if (!std::getline(in, line))
      throw InputError(fmt::format("{}:{}: no header line (x, y, u, v)", file, number + 1));
    ++number;
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first != std::string::npos && line[first] != '#') break;
  }
  const int header_line = number;
  const std::vector<std::string> header = split_csv_fields(line);
  auto column = [&](const std::string& name, bool required) {
    const auto at = std::find(header.begin(), header.end(), name);
    if (at == header.end()) {
      if (required)
        throw InputError(fmt::format("{}:{}: no column '{}' in the header (need x, y, u, v)", file,
                                     header_line, name));
      return -1;
    }
    if (std::find(at + 1, header.end(), name) != header.end())
      throw InputError(
          fmt::format("{}:{}: the column '{}' is named twice", file, header_line, name));
    return static_cast<int>(at - header.begin());
  };
  const int cx = column("x", true), cy = column("y", true), cu = column("u", true),
            cv = column("v", true);
  const int cs = column(mask_name, mask_required);
  // Columns not read: a mask under another name (its solid nodes would be
  // taken for fluid) is refused, any other is said.
  std::vector<std::string> ignored;
  for (std::size_t c = 0; c < header.size(); ++c) {
    if (static_cast<int>(c) == cx || static_cast<int>(c) == cy || static_cast<int>(c) == cu ||
        static_cast<int>(c) == cv || static_cast<int>(c) == cs)
      continue;
    std::string lower = header[c];
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    if (lower.find("solid") != std::string::npos || lower.find("mask") != std::string::npos)
      throw InputError(fmt::format(
          "{}:{}: the column '{}' is not read: the solid nodes are read from the column '{}' "
          "(names are case-sensitive); rename it, or name it in [flow] mask",
          file, header_line, header[c], mask_name));
    ignored.push_back("'" + header[c] + "'");
  }
  if (!ignored.empty())
    warn(fmt::format("{}:{}: column{} {} not read (x, y, u, v and '{}' are)", file, header_line,
                     ignored.size() > 1 ? "s" : "", fmt::join(ignored, ", "), mask_name));
  struct Row {
    double x, y, u, v;
    bool solid;
  };
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    ++number;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string> cells = split_csv_fields(line);
    if (cells.size() != header.size())
      throw InputError(fmt::format("{}:{}: {} fields, the header has {}", file, number,
                                   cells.size(), header.size()));
    auto value = [&](int c) {
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      while (end && (*end == ' ' || *end == '\r' || *end == '\t')) ++end;
      // Decimal only: strtod also reads hexadecimal (0x10 is 16).
      if (end == cells[c].c_str() || *end != '\0' ||
          cells[c].find_first_of("xX") != std::string::npos)
        throw InputError(fmt::format("{}:{}: column '{}' is not a number: '{}'", file, number,
                                     header[c], cells[c]));
      if (!std::isfinite(v))
        throw InputError(fmt::format("{}:{}: column '{}' is not finite", file, number, header[c]));
      return v;
    };
    rows.push_back({value(cx), value(cy), value(cu), value(cv), cs >= 0 && value(cs) != 0.0});
  }
  if (rows.empty()) throw InputError(fmt::format("{}: no data rows", file));
  std::vector<double> xs, ys;
  for (const Row& r : rows) {
    xs.push_back(r.x);
    ys.push_back(r.y);
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  if (rows.size() != xs.size() * ys.size())
    throw InputError(
        fmt::format("{}: {} rows do not fill a rectilinear grid of {} x {} nodes (truncated or "
                    "duplicated rows?)",
                    file, rows.size(), xs.size(), ys.size()));
  NodalField f;
  f.x = xs;
  f.y = ys;
  f.u = Eigen::ArrayXXd::Zero(xs.size(), ys.size());
  f.v = Eigen::ArrayXXd::Zero(xs.size(), ys.size());
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(xs.size(), ys.size());
  Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic> seen =
      Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(xs.size(), ys.size());
  for (const Row& r : rows) {
    const auto i = std::lower_bound(xs.begin(), xs.end(), r.x) - xs.begin();
    const auto j = std::lower_bound(ys.begin(), ys.end(), r.y) - ys.begin();
    if (seen(i, j))
      throw InputError(fmt::format("{}: node ({}, {}) appears twice", file, r.x, r.y));
    seen(i, j) = 1;
    f.u(i, j) = r.u;
    f.v(i, j) = r.v;
    f.solid(i, j) = r.solid;
  }
  return f;
}

std::string walls_closure_problem(const Walls& walls, const NodalField& field) {
  const double x0 = field.x.front(), x1 = field.x.back();
  const double y0 = field.y.front(), y1 = field.y.back();
  double dx = 0.0, dy = 0.0;  // the largest spacings: a cell's diagonal bounds a gap
  for (std::size_t i = 0; i + 1 < field.x.size(); ++i)
    dx = std::max(dx, field.x[i + 1] - field.x[i]);
  for (std::size_t j = 0; j + 1 < field.y.size(); ++j)
    dy = std::max(dy, field.y[j + 1] - field.y[j]);
  const double cell = std::hypot(dx, dy);
  const double join = 1e-6 * std::max(x1 - x0, y1 - y0);
  const auto& segments = walls.segments;
  for (std::size_t a = 0; a < segments.size(); ++a) {
    for (const Eigen::Vector2d& end : {segments[a].start, segments[a].end}) {
      bool joined = std::abs(end.x() - x0) <= join || std::abs(end.x() - x1) <= join ||
                    std::abs(end.y() - y0) <= join || std::abs(end.y() - y1) <= join;
      for (std::size_t b = 0; b < segments.size() && !joined; ++b) {
        if (b == a) continue;
        joined = (closest_point(segments[b].start, segments[b].end, end) - end).norm() <= join;
      }
      if (!joined)
        return fmt::format(
            "the walls do not close the fluid region: wall {} ends at ({:.6g}, {:.6g}) m, "
            "neither on another wall nor on the edge of the flow field",
            a + 1, end.x(), end.y());
    }
  }
  if (field.solid.size() == 0) return {};
  const auto nx = static_cast<Eigen::Index>(field.x.size());
  const auto ny = static_cast<Eigen::Index>(field.y.size());
  auto nearest_wall = [&](const Eigen::Vector2d& p) {
    double best = std::numeric_limits<double>::infinity();
    for (const WallSegment& w : segments)
      best = std::min(best, (closest_point(w.start, w.end, p) - p).norm());
    return best;
  };
  for (Eigen::Index i = 0; i < nx; ++i) {
    for (Eigen::Index j = 0; j < ny; ++j) {
      if (field.solid(i, j)) continue;
      const Eigen::Vector2d p(field.x[i], field.y[j]);
      const Eigen::Index di[] = {1, -1, 0, 0}, dj[] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const Eigen::Index a = i + di[k], b = j + dj[k];
        if (a < 0 || b < 0 || a >= nx || b >= ny || !field.solid(a, b)) continue;
        const Eigen::Vector2d q(field.x[a], field.y[b]);
        const Eigen::Vector2d middle = 0.5 * (p + q);
        const double distance = nearest_wall(middle);
        if (distance > cell)
          return fmt::format(
              "the walls do not close the fluid region: the solid boundary between the fluid "
              "node ({:.6g}, {:.6g}) m and the solid node ({:.6g}, {:.6g}) m is {:.3g} m from "
              "the nearest wall (more than a cell, {:.3g} m)",
              p.x(), p.y(), q.x(), q.y(), distance, cell);
      }
    }
  }
  return {};
}

}  // namespace fibreflow
