// First contact of a fibre with the walls (docs/slot.md#contact): the
// clearance between the deflected fibre (its radius included) and the wall
// segments, located in time by root finding on the integrator's step
// interpolant, and classified as a screen would.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "fibreflow/fibre_dynamics.hpp"
#include "fibreflow/fibre_model.hpp"
#include "fibreflow/integrator.hpp"
#include "fibreflow/walls.hpp"

namespace fibreflow {

enum class ContactOutcome { enters, passes, corner, other_wall, left_domain, out_of_time };
std::string to_string(ContactOutcome outcome);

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
};

class ContactMonitor {
 public:
  /// `polyline_points` samples the fibre's centreline (equally in s);
  /// `time_tolerance` (s) bounds the located contact time's error.
  ContactMonitor(std::shared_ptr<const FibreModel> model, Walls walls, int polyline_points = 65,
                 double time_tolerance = 1e-9);

  /// Walls of these roles are not watched (the thesis's first-contact rule
  /// looks only at the downstream walls; docs/slot.md).
  void ignore(std::vector<WallRole> roles) { ignored_ = std::move(roles); }

  Clearance clearance(const Eigen::VectorXd& q) const;

  /// Event location over one step of `system`'s scaled state: the first
  /// time the clearance reaches zero (8 samples per step, then bisection to
  /// the tolerance), or -1. Records the event.
  double locate(const StepInterpolant& step, const FibreOdeSystem& system);

  const std::optional<ContactEvent>& event() const { return event_; }
  ContactEvent classify(double time, const Clearance& clearance) const;
  const Walls& walls() const { return walls_; }

 private:
  std::shared_ptr<const FibreModel> model_;
  Walls walls_;
  Eigen::VectorXd arc_lengths_;
  double radius_;
  double time_tolerance_;
  std::optional<ContactEvent> event_;
  std::vector<WallRole> ignored_;
};

}  // namespace fibreflow
