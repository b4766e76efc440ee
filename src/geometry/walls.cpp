#include "fibreflow/geometry/walls.hpp"

#include <fmt/format.h>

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

double channel_top(const Walls& walls) {
  double top = walls.top_y;
  for (const WallSegment& wall : walls.segments)
    if (wall.role == WallRole::channel_upper) top = std::min({top, wall.start.y(), wall.end.y()});
  return top;
}

Walls walls_from_segments(std::vector<WallSegment> segments, double outlet_x) {
  Walls walls;
  walls.segments = std::move(segments);
  walls.outlet_x = outlet_x;
  double scale = 0.0;
  for (const WallSegment& w : walls.segments) scale = std::max(scale, (w.end - w.start).norm());
  const double tolerance = 1e-9 * scale;
  for (const WallSegment& slot : walls.segments) {
    if (slot.role != WallRole::slot_downstream) continue;
    const Eigen::Vector2d top = slot.start.y() > slot.end.y() ? slot.start : slot.end;
    for (const WallSegment& beyond : walls.segments) {
      if (beyond.role != WallRole::channel_downstream) continue;
      for (const Eigen::Vector2d& end : {beyond.start, beyond.end}) {
        if ((end - top).norm() <= tolerance) {
          walls.has_corner = true;
          walls.corner = top;
        }
      }
    }
  }
  return walls;
}

std::optional<WallRole> wall_role_from_name(const std::string& name) {
  for (WallRole role :
       {WallRole::slot_downstream, WallRole::slot_upstream, WallRole::channel_downstream,
        WallRole::channel_upstream, WallRole::channel_upper}) {
    std::string full = to_string(role);  // "slot-downstream-wall"
    if (name == full.substr(0, full.size() - 5)) return role;
  }
  if (name == "other") return WallRole::other;
  return std::nullopt;
}

std::optional<ScreenGeometry> screen_geometry(const Walls& walls) {
  for (const WallSegment& w : walls.segments) {
    if (w.role != WallRole::slot_downstream) continue;
    const Eigen::Vector2d top = w.start.y() > w.end.y() ? w.start : w.end;
    const Eigen::Vector2d bottom = w.start.y() > w.end.y() ? w.end : w.start;
    ScreenGeometry g;
    g.entrance_y = top.y();
    g.downstream_edge_x = top.x();
    g.depth = top.y() - bottom.y();
    g.outlet_x = walls.outlet_x;
    double upstream = -std::numeric_limits<double>::infinity();
    for (const WallSegment& u : walls.segments)
      if (u.role == WallRole::slot_upstream)
        upstream = std::max({upstream, u.start.x(), u.end.x()});
    if (std::isfinite(upstream) && upstream < g.downstream_edge_x) g.upstream_edge_x = upstream;
    return g;
  }
  return std::nullopt;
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
  // Parallel to rounding (collinear pieces of one straight line, say): t
  // and u would be rounding noise over rounding noise, and could call two
  // segments a gap apart crossed. Such segments meet only end-on, which
  // the end points below find.
  if (std::abs(denominator) > 1e-12 * r.norm() * s.norm()) {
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
