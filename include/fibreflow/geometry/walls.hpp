// Walls as line segments (docs/slot.md): the geometry a fibre must stay
// out of. The slot-channel geometry generates its own; each segment has a
// role that names what touching it means for screening.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace fibreflow {

enum class WallRole {
  slot_downstream,     // the slot's downstream wall: a fibre touching it enters
  slot_upstream,       // the slot's upstream wall
  channel_downstream,  // the slotted wall beyond the slot: a fibre touching it passes
  channel_upstream,    // the slotted wall before the slot
  channel_upper,       // the opposite wall
  other,
};

std::string to_string(WallRole role);

/// A wall is one-sided: the fluid lies on its left, going from start to
/// end (its normal, pointing into the fluid, is the direction turned a
/// quarter turn anticlockwise). Contact forces push only toward that side.
struct WallSegment {
  Eigen::Vector2d start;
  Eigen::Vector2d end;
  WallRole role = WallRole::other;
};

struct Walls {
  std::vector<WallSegment> segments;
  /// The slot's downstream corner (where slot_downstream meets
  /// channel_downstream), if there is a slot.
  bool has_corner = false;
  Eigen::Vector2d corner = Eigen::Vector2d::Zero();
  /// Downstream end of the domain: a fibre whose every point is beyond
  /// it has left (infinite when there is none).
  double outlet_x = std::numeric_limits<double>::infinity();
  /// The rest of the computed domain's box (infinite when unbounded): a
  /// fibre that reaches its edge has left the domain (the slot-channel's
  /// bottom is the accept chamber's outlet below the slot).
  double inlet_x = -std::numeric_limits<double>::infinity();
  double bottom_y = -std::numeric_limits<double>::infinity();
  double top_y = std::numeric_limits<double>::infinity();
};

/// The channel's top: the lowest point of its channel-upper walls, or the
/// domain's top edge when it has none.
double channel_top(const Walls& walls);

/// Walls given as segments (a case's [walls]): the corner is found where a
/// channel-downstream segment meets the top of the slot-downstream one.
Walls walls_from_segments(std::vector<WallSegment> segments,
                          double outlet_x = std::numeric_limits<double>::infinity());

/// WallRole from its case-file name ("slot-downstream", ..., "other").
std::optional<WallRole> wall_role_from_name(const std::string& name);

/// Where a screen decides, read off the walls' roles: the slot entrance is
/// the top end of the slot-downstream wall, its depth that wall's height.
struct ScreenGeometry {
  double entrance_y = 0.0;         // the slotted wall's level (m)
  double downstream_edge_x = 0.0;  // the slot's downstream edge (m)
  /// The slot's upstream edge: the downstream-most point of the
  /// slot-upstream wall (NaN when the walls have none).
  double upstream_edge_x = std::numeric_limits<double>::quiet_NaN();
  double depth = 0.0;  // the slot-downstream wall's height (m)
  double outlet_x = std::numeric_limits<double>::infinity();  // end of the domain (m)
  /// The slot's width, downstream_edge_x - upstream_edge_x (NaN without an
  /// upstream wall).
  double width() const { return downstream_edge_x - upstream_edge_x; }
};
/// Empty when no wall has the slot-downstream role.
std::optional<ScreenGeometry> screen_geometry(const Walls& walls);

/// Closest point of segment [a, b] to p, and its parameter in [0, 1].
Eigen::Vector2d closest_point(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                              const Eigen::Vector2d& p, double* parameter = nullptr);

/// Smallest distance between segments [p0, p1] and [q0, q1], with the two
/// closest points.
double segment_distance(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                        const Eigen::Vector2d& q0, const Eigen::Vector2d& q1,
                        Eigen::Vector2d* on_p = nullptr, Eigen::Vector2d* on_q = nullptr);

}  // namespace fibreflow
