// First contact of a fibre with the walls (docs/slot.md#contact): the
// clearance between the deflected fibre (its radius included) and the wall
// segments, located in time by root finding on the integrator's step
// interpolant, and classified as a screen would.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include "fibreflow/base/names.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/geometry/walls.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow {

/// `stalled`: a continued-contact run whose steps collapsed (a fibre pinned
/// on a corner, its contacts switching on and off) before the screen
/// decided; a screen would call it stapled.
/// `stapled`: held across the slot's downstream edge by the flow (the
/// continued rule; docs/passage.md).
enum class ContactOutcome {
  enters,
  passes,
  corner,
  other_wall,
  left_domain,
  out_of_time,
  stalled,
  stapled,
  cleared,    // held across the downstream edge, released by a backflush, then passes
  re_entered  // held across the downstream edge, released by a backflush, then enters
};
std::string to_string(ContactOutcome outcome);
/// Whether the outcome puts the fibre into the slot (enters, re-entered).
inline bool enters_slot(ContactOutcome outcome) {
  return outcome == ContactOutcome::enters || outcome == ContactOutcome::re_entered;
}

/// How a run over the slot ends (docs/slot.md#contact): at the first touch
/// of a deciding wall (the thesis's rule), or with contact forces keeping
/// the fibre out of the walls until the screen decides.
enum class ContactRule { first_contact, continued };
inline constexpr std::array<EnumName<ContactRule>, 2> contact_rule_names{
    {{ContactRule::first_contact, "first-contact"}, {ContactRule::continued, "continued"}}};
inline std::string to_string(ContactRule rule) {
  return name_of(contact_rule_names, rule);
}

/// The fibre point whose height above the slotted wall is a starting
/// height H_f: the undeflected arc's midpoint, the lowest centreline point,
/// the centroid, or the downstream end.
enum class HeightReference { midpoint, lowest, centroid, leading_end };
inline constexpr std::array<EnumName<HeightReference>, 4> height_reference_names{
    {{HeightReference::midpoint, "midpoint"},
     {HeightReference::lowest, "lowest"},
     {HeightReference::centroid, "centroid"},
     {HeightReference::leading_end, "leading-end"}}};
inline std::string to_string(HeightReference reference) {
  return name_of(height_reference_names, reference);
}

struct Clearance {
  double value = 0.0;      // smallest wall distance minus d/2 (m); or outlet margin
  bool at_outlet = false;  // the smallest is the outlet margin, not a wall
  int segment = -1;
  Eigen::Vector2d wall_point = Eigen::Vector2d::Zero();
  Eigen::Vector2d fibre_point = Eigen::Vector2d::Zero();
};

struct ContactEvent {
  ContactOutcome outcome = ContactOutcome::out_of_time;
  double time = 0.0;
  Clearance clearance;
  WallRole role = WallRole::other;
  /// left_domain: the boundary crossed ("channel-outlet", "slot-outlet",
  /// "inlet", "domain-bottom", "domain-top").
  std::string boundary;
};

/// How far a point of the fibre can be, along x and along y, from where it
/// is at the step's end during the step: twice the model's
/// axis_displacement_bounds for the largest distance of each state
/// component from its end value at the step's start and at its thirds (for
/// a cubic interpolant the distance anywhere in the step is at most 1.63
/// times that; the samples inside guard a path that returns to its start's
/// x or y). `start` and `end` are the physical states at the step's ends.
/// Holds its buffers, so that a step's bound allocates nothing.
class AxisReach {
 public:
  Eigen::Vector2d operator()(const FibreModel& model, const StepInterpolant& step,
                             const FibreOdeSystem& system, const Eigen::VectorXd& start,
                             const Eigen::VectorXd& end);

 private:
  std::vector<double> y_;
  Eigen::VectorXd q_, spread_;
};

class ContactMonitor {
 public:
  /// `polyline_points` samples the fibre's centreline (equally in s; every
  /// joint of a polygonal model, FibreModel::contact_samples);
  /// `time_tolerance` (s) bounds the located contact time's error.
  ContactMonitor(std::shared_ptr<const FibreModel> model, Walls walls, int polyline_points = 65,
                 double time_tolerance = 1e-9);

  /// Walls of these roles are not watched (the thesis's first-contact rule
  /// looks only at the downstream walls; docs/slot.md).
  void ignore(std::vector<WallRole> roles);

  Clearance clearance(const Eigen::VectorXd& q) const;
  /// A lower bound on clearance(q).value from the model's bounding box,
  /// without the fibre's points.
  double placement_lower_bound(const Eigen::VectorXd& q) const;
  /// How many exact clearances locate() has evaluated (a measure of the
  /// watch's work, for tests and benchmarks).
  long clearance_evaluations() const { return clearance_evaluations_; }

  /// Event location over one step of `system`'s scaled state: the first
  /// time the clearance reaches zero (8 samples per step, then bisection to
  /// the tolerance), or -1. Records the event. One monitor watches one run:
  /// a step that begins where the last one located ended starts from it.
  double locate(const StepInterpolant& step, const FibreOdeSystem& system);

  const std::optional<ContactEvent>& event() const { return event_; }
  ContactEvent classify(double time, const Clearance& clearance) const;
  const Walls& walls() const { return walls_; }

 private:
  std::shared_ptr<const FibreModel> model_;
  Walls walls_;
  FibreSamples samples_;
  double radius_;
  double time_tolerance_;
  std::optional<ContactEvent> event_;
  std::vector<WallRole> ignored_;
  // The watched walls (not ignored), in the walls' order, with their
  // bounding boxes (x0, x1, y0, y1).
  std::vector<int> watched_;
  std::vector<Eigen::Vector4d> watched_boxes_;
  // The fibre's points at the end of the last step located: the next
  // step's start within the same run, so they are not made twice.
  double last_time_ = 0.0;
  bool have_last_ = false;         // last_q_ holds the state at last_time_
  bool have_last_points_ = false;  // ... and end_points_ its points
  Eigen::VectorXd last_q_, q_;
  Eigen::Matrix2Xd start_points_, end_points_, probe_points_;
  AxisReach axis_reach_;
  long clearance_evaluations_ = 0;
  std::vector<double> state_;

  Clearance clearance_of(const Eigen::Matrix2Xd& points) const;
  /// A lower bound on clearance_of(points) from their bounding box.
  double clearance_lower_bound(const Eigen::Matrix2Xd& points) const;
  /// True when a fibre in `box` (x0, x1, y0, y1) at a step's end cannot
  /// have touched a watched wall or reached the outlet during the step:
  /// each wall's box, less a radius, is farther than `reach` (the points'
  /// largest move doubled, plus a radius) or, along x or y, than `axis`
  /// (AxisReach) plus a radius; the radius added keeps the margin of the
  /// whole-move test.
  bool out_of_reach(const Eigen::Vector4d& box, double reach, const Eigen::Vector2d& axis) const;
  /// A time over which a fibre in `box` (x0, x1, y0, y1) cannot touch a
  /// watched wall or reach the outlet, its points moving along x and y no
  /// faster than `axis_speed`: a touch needs the box's gaps to a wall's box
  /// along x and along y both within a radius.
  double clear_time(const Eigen::Vector4d& box, const Eigen::Vector2d& axis_speed) const;
};

/// First time in the step where g(t) <= 0 (g > 0 at its start): the step
/// scanned in `pieces`, then bisection to `tolerance`; -1 when none.
///
/// An unsigned g (a distance to finite walls) can go to zero and back
/// between two samples: a point passing through a wall. With `speed`, a
/// bound on |dg/dt| over the step, the samples advance conservatively
/// instead (the next at t + g(t) / speed, no zero being possible before
/// it), and every piece [a, b] over which g could reach zero
/// (speed (b - a) >= g(a) + g(b)) is halved until it could not or is
/// shorter than `tolerance`, so no such crossing is missed.
double first_zero(const StepInterpolant& step, const std::function<double(double)>& g,
                  double tolerance, int pieces = 8, double speed = 0.0);

/// g at a time, with a time over which g cannot reach zero from there,
/// forward or back (from a bound other than g / speed, such as the fibre
/// moving slowly toward the walls near it); 0 when there is none.
struct ZeroProbe {
  double value = 0.0;
  double clear_for = 0.0;
};

/// first_zero with the clear time of each sample: the next sample goes to
/// t + max(g(t) / speed, clear_for(t)), and a piece [a, b] is halved only
/// while neither bound rules a zero out (the spans from a forward and from
/// b back together short of b - a).
double first_zero(const StepInterpolant& step, const std::function<ZeroProbe(double)>& probe,
                  double tolerance, int pieces, double speed);

/// Frictionless, non-penetrating wall contact (the continued-contact rule,
/// docs/model.md 5): point forces P_c = lambda_c n_c, n_c the wall's normal at
/// contact c, with lambda_c >= 0 and g_c . qdot >= -k gap_c, complementary
/// (a linear complementarity problem solved by projected Gauss-Seidel),
/// g_c = J(s_c)^T n_c. The fibre may slide along a wall and pivot on a
/// corner. Contacts are, for each wall, the local minima of the clearance
/// along the fibre and the fibre's two ends, and the fibre's closest point
/// to each wall end (corner), within `band` of touching.
class ContactConstraint final : public VelocityConstraint {
 public:
  ContactConstraint(const FibreModel& model, Walls walls, double radius, double band,
                    double approach_rate, int samples = 65);
  void apply(const FibreModel& model, const Eigen::VectorXd& q,
             const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>& solve,
             Eigen::VectorXd& qdot) const override;

  struct Contact {
    double arc_length;       // s_c on the fibre (m)
    Eigen::Vector2d normal;  // from the wall toward the fibre
    double gap;              // distance - radius (m)
  };
  std::vector<Contact> contacts(const FibreModel& model, const Eigen::VectorXd& q) const;

 private:
  Walls walls_;
  double radius_, band_, rate_;
  bool polygonal_;
  FibreSamples samples_;
};

/// Ends a run without a screen when a fibre point reaches an edge of a
/// finite domain (an imported field's grid): `left-domain`, naming the
/// edge ("x-min", "x-max", "y-min", "y-max"), never a fibre frozen where the
/// field ends.
class DomainMonitor {
 public:
  DomainMonitor(std::shared_ptr<const FibreModel> model, const Walls& box,
                double time_tolerance = 1e-9);
  double locate(const StepInterpolant& step, const FibreOdeSystem& system);
  const std::optional<ContactEvent>& event() const { return event_; }
  /// The smallest distance of a centreline point inside the box (m).
  double margin(const Eigen::VectorXd& q) const;

 private:
  std::shared_ptr<const FibreModel> model_;
  Walls box_;
  FibreSamples samples_;
  double time_tolerance_;
  std::optional<ContactEvent> event_;
};

/// What decides the screen (docs/passage.md#the-decision): where the fibre
/// is, whatever the rule and whether it touched a wall or not.
struct ScreenDecision {
  /// enters: every point of the fibre's centreline this far below the slot
  /// entrance (m).
  double entry_depth = 0.0;
  /// passes: its rearmost point this far beyond the slot's downstream edge
  /// (m).
  double pass_distance = 0.0;
  /// stapled: held across the slot's downstream edge (touching the corner
  /// with points in the slot and beyond the edge) this long without a break
  /// (s); infinite: only at the end of a run.
  double staple_time = std::numeric_limits<double>::infinity();
  /// In a pulsating flow: whether the slot's flow is reversed at t (a
  /// backflush), and the shortest hold across the edge (s) that counts as
  /// stapling. A hold of at least `min_hold` that ends in a backflush
  /// makes the later decision cleared (passes) or re-entered (enters).
  std::function<bool(double)> backflush;
  double min_hold = std::numeric_limits<double>::infinity();
};

/// Ends a run over a screen when the screen has decided: the fibre wholly
/// `entry_depth` below the slot entrance (enters), its rearmost point
/// `pass_distance` beyond the slot's downstream edge (passes), held across
/// the downstream edge for `staple_time` (stapled), or any point of it at an
/// edge of the computed domain (left the domain, the boundary named: the
/// slot's outlet accepts, the channel's outlet rejects).
class ScreeningMonitor {
 public:
  ScreeningMonitor(std::shared_ptr<const FibreModel> model, const Walls& walls,
                   const ScreenGeometry& screen, const ScreenDecision& decision,
                   double time_tolerance = 1e-9);
  double locate(const StepInterpolant& step, const FibreOdeSystem& system);
  const std::optional<ContactEvent>& event() const { return event_; }
  /// The three margins (m), all positive while undecided: entry, pass, and
  /// the domain's (the smallest distance of a point inside its edges).
  Eigen::Vector3d margins(const Eigen::VectorXd& q) const;
  /// Holds across the edge of at least `min_hold` ended by a backflush,
  /// and the time the fibre spent in such holds (s).
  int backflush_releases() const { return backflush_releases_; }
  double released_hold_time() const { return released_hold_time_; }
  /// True when the fibre is held across the slot's downstream edge: within
  /// half its radius of the corner, with centreline points inside the slot
  /// (upstream of the edge, below the entrance) or over its mouth at the
  /// height of a fibre resting on the edges (bridging it), and beyond the
  /// edge.
  bool across_the_edge(const Eigen::VectorXd& q) const;
  /// Records `stapled` at `time` when no decision was reached and the
  /// fibre `q` is across the edge (a run's end, a collapsed step).
  void finish(double time, const Eigen::VectorXd& q);
  /// The boundary a point beyond the domain's edge crossed.
  std::string boundary(const Eigen::VectorXd& q) const;
  /// The centroid's height above the slot entrance when it first crossed
  /// x = (the slot's upstream edge) - L, where the leading end reaches the
  /// slot: what arrives at the slot (docs/passage.md); NaN before.
  double arrival_height() const { return arrival_height_; }

 private:
  std::shared_ptr<const FibreModel> model_;
  Walls walls_;
  ScreenGeometry screen_;
  ScreenDecision decision_;
  FibreSamples samples_;
  double radius_, time_tolerance_;
  std::optional<ContactEvent> event_;
  double held_since_ = -1.0;  // the edge has held the fibre since (s), or -1
  int backflush_releases_ = 0;
  double released_hold_time_ = 0.0;
  double arrival_x_ = 0.0;
  double arrival_height_ = std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd last_q_;
  double last_time_ = 0.0;
  bool have_last_ = false;
  AxisReach axis_reach_;
  Eigen::Vector3d margins_of(const Eigen::Matrix2Xd& points) const;
  /// True when no margin of `points` (a step's end) can have reached zero
  /// during the step: each exceeds `reach` (twice the largest move) or the
  /// move along its own axis (AxisReach).
  bool margins_out_of_reach(const Eigen::Matrix2Xd& points, double reach,
                            const Eigen::Vector2d& axis) const;
};

}  // namespace fibreflow
