#include "fibreflow/flow/periodic_flow.hpp"

#include <fmt/format.h>

#include <cmath>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {

namespace {

bool same_grid(const NodalField& a, const NodalField& b) {
  return a.x == b.x && a.y == b.y && a.solid.rows() == b.solid.rows() &&
         a.solid.cols() == b.solid.cols() && (a.solid == b.solid).all();
}

}  // namespace

NodalField snapshots_mean(const std::vector<NodalField>& snapshots) {
  NodalField mean = snapshots.front();
  for (std::size_t k = 1; k < snapshots.size(); ++k) {
    mean.u += snapshots[k].u;
    mean.v += snapshots[k].v;
  }
  mean.u /= static_cast<double>(snapshots.size());
  mean.v /= static_cast<double>(snapshots.size());
  return mean;
}

namespace {

// Scratch of the batched lookups, one set per thread (a flow is shared).
struct Scratch {
  Eigen::Matrix2Xd u, c;
  Eigen::Matrix4Xd g;
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

SnapshotFlowField::SnapshotFlowField(std::vector<NodalField> snapshots, double period,
                                     double period_start, GriddedFlowField steady,
                                     std::string description, GridInterpolation interpolation)
    : period_(period),
      start_(period_start),
      steady_(std::move(steady)),
      mean_(snapshots.empty() ? steady_.field() : snapshots_mean(snapshots), "period mean",
            interpolation),
      description_(std::move(description)) {
  if (snapshots.size() < 4)
    throw InputError(fmt::format(
        "a periodic field needs at least 4 snapshots over its period, got {}", snapshots.size()));
  if (!(period > 0.0) || !std::isfinite(period))
    throw InputError(fmt::format("a periodic field's period must be positive, got {:g}", period));
  for (std::size_t k = 0; k < snapshots.size(); ++k)
    if (!same_grid(snapshots[k], snapshots.front()))
      throw InputError(fmt::format(
          "the periodic field's snapshot {} is not on the grid (or solid mask) of snapshot 0", k));
  snapshots_.reserve(snapshots.size());
  for (std::size_t k = 0; k < snapshots.size(); ++k)
    snapshots_.emplace_back(std::move(snapshots[k]), fmt::format("snapshot {}", k), interpolation);
}

SnapshotFlowField::Weights SnapshotFlowField::weights(double t) const {
  const int n = static_cast<int>(snapshots_.size());
  const double spacing = period_ / n;
  double phase = (t - start_) / period_;
  phase = (phase - std::floor(phase)) * n;
  int k = static_cast<int>(std::floor(phase));
  double s = phase - k;
  if (k >= n) {  // rounding at the period's end
    k = n - 1;
    s = 1.0;
  }
  const double s2 = s * s, s3 = s2 * s;
  Weights w;
  for (int m = 0; m < 4; ++m) w.index[m] = ((k - 1 + m) % n + n) % n;
  w.value[0] = 0.5 * (-s3 + 2.0 * s2 - s);
  w.value[1] = 0.5 * (3.0 * s3 - 5.0 * s2 + 2.0);
  w.value[2] = 0.5 * (-3.0 * s3 + 4.0 * s2 + s);
  w.value[3] = 0.5 * (s3 - s2);
  w.rate[0] = 0.5 * (-3.0 * s2 + 4.0 * s - 1.0) / spacing;
  w.rate[1] = 0.5 * (9.0 * s2 - 10.0 * s) / spacing;
  w.rate[2] = 0.5 * (-9.0 * s2 + 8.0 * s + 1.0) / spacing;
  w.rate[3] = 0.5 * (3.0 * s2 - 2.0 * s) / spacing;
  return w;
}

Vec2 SnapshotFlowField::velocity(const Vec2& x, double t) const {
  const Weights w = weights(t);
  Vec2 u = Vec2::Zero();
  for (int m = 0; m < 4; ++m) u += w.value[m] * snapshots_[w.index[m]].velocity(x, t);
  return u;
}

FlowSample SnapshotFlowField::sample(const Vec2& x, double t) const {
  const Weights w = weights(t);
  FlowSample out;
  for (int m = 0; m < 4; ++m) {
    const FlowSample s = snapshots_[w.index[m]].sample(x, t);
    out.velocity += w.value[m] * s.velocity;
    out.gradient += w.value[m] * s.gradient;
  }
  return out;
}

void SnapshotFlowField::velocities(const Eigen::Matrix2Xd& points, double t,
                                   Eigen::Matrix2Xd& out) const {
  tracked_velocities(points, t, out, nullptr);
}

// The snapshots share one grid, so one set of hints serves all four.
void SnapshotFlowField::tracked_velocities(const Eigen::Matrix2Xd& points, double t,
                                           Eigen::Matrix2Xd& out, LookupHints* hints) const {
  const Weights w = weights(t);
  Scratch& s = scratch();
  out.setZero(2, points.cols());
  for (int m = 0; m < 4; ++m) {
    snapshots_[w.index[m]].tracked_velocities(points, t, s.u, hints);
    out += w.value[m] * s.u;
  }
}

void SnapshotFlowField::samples(const Eigen::Matrix2Xd& points, double t,
                                Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient) const {
  tracked_samples(points, t, velocity, gradient, nullptr);
}

void SnapshotFlowField::tracked_samples(const Eigen::Matrix2Xd& points, double t,
                                        Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient,
                                        LookupHints* hints) const {
  const Weights w = weights(t);
  Scratch& s = scratch();
  velocity.setZero(2, points.cols());
  gradient.setZero(4, points.cols());
  for (int m = 0; m < 4; ++m) {
    snapshots_[w.index[m]].tracked_samples(points, t, s.u, s.g, hints);
    velocity += w.value[m] * s.u;
    gradient += w.value[m] * s.g;
  }
}

void SnapshotFlowField::accelerations(const Eigen::Matrix2Xd& points, double t,
                                      Eigen::Matrix2Xd& velocity,
                                      Eigen::Matrix2Xd& acceleration) const {
  const Weights w = weights(t);
  Scratch& s = scratch();
  velocity.setZero(2, points.cols());
  acceleration.setZero(2, points.cols());
  for (int m = 0; m < 4; ++m) {
    // A snapshot's own DU/Dt is its (U . grad) U.
    snapshots_[w.index[m]].accelerations(points, t, s.u, s.c);
    velocity += w.value[m] * s.u;
    acceleration += w.rate[m] * s.u + w.value[m] * s.c;
  }
}

}  // namespace fibreflow
