#include "fibreflow/walls.hpp"

#include <algorithm>
#include <cmath>

namespace fibreflow {

std::string to_string(WallRole role) {
  switch (role) {
    case WallRole::slot_downstream:
      return "slot-downstream-wall";
    case WallRole::slot_upstream:
      return "slot-upstream-wall";
    case WallRole::channel_downstream:
      return "channel-downstream-wall";
    case WallRole::channel_upstream:
      return "channel-upstream-wall";
    case WallRole::channel_upper:
      return "channel-upper-wall";
    case WallRole::other:
      return "wall";
  }
  return "wall";
}

Walls slot_channel_walls(const SlotChannelSpec& s) {
  using V = Eigen::Vector2d;
  const double H = s.channel_height, w = 0.5 * s.slot_width, D = s.slot_depth;
  const double up = -s.upstream_length, down = s.downstream_length;
  Walls walls;
  walls.segments = {
      {V(up, 0.0), V(-w, 0.0), WallRole::channel_upstream},
      {V(-w, 0.0), V(-w, -D), WallRole::slot_upstream},
      {V(w, -D), V(w, 0.0), WallRole::slot_downstream},
      {V(w, 0.0), V(down, 0.0), WallRole::channel_downstream},
      {V(up, H), V(down, H), WallRole::channel_upper},
  };
  walls.has_corner = true;
  walls.corner = V(w, 0.0);
  walls.outlet_x = down;
  return walls;
}

Eigen::Vector2d closest_point(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                              const Eigen::Vector2d& p, double* parameter) {
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double t = length2 > 0.0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  if (parameter) *parameter = t;
  return a + t * ab;
}

double segment_distance(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                        const Eigen::Vector2d& q0, const Eigen::Vector2d& q1, Eigen::Vector2d* on_p,
                        Eigen::Vector2d* on_q) {
  // In 2-D the closest pair of two segments either crosses (distance 0) or
  // has one end point in it.
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  const Eigen::Vector2d r = p1 - p0, s = q1 - q0;
  const double denominator = cross(r, s);
  if (denominator != 0.0) {
    const double t = cross(q0 - p0, s) / denominator;
    const double u = cross(q0 - p0, r) / denominator;
    if (t >= 0.0 && t <= 1.0 && u >= 0.0 && u <= 1.0) {
      const Eigen::Vector2d hit = p0 + t * r;
      if (on_p) *on_p = hit;
      if (on_q) *on_q = hit;
      return 0.0;
    }
  }
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const double d = (a - b).norm();
    if (d < best) {
      best = d;
      if (on_p) *on_p = a;
      if (on_q) *on_q = b;
    }
  };
  consider(p0, closest_point(q0, q1, p0));
  consider(p1, closest_point(q0, q1, p1));
  consider(closest_point(p0, p1, q0), q0);
  consider(closest_point(p0, p1, q1), q1);
  return best;
}

}  // namespace fibreflow
