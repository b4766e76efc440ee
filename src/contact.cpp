#include "fibreflow/contact.hpp"

#include <algorithm>
#include <cmath>

namespace fibreflow {

std::string to_string(ContactOutcome outcome) {
  switch (outcome) {
    case ContactOutcome::enters:
      return "enters";
    case ContactOutcome::passes:
      return "passes";
    case ContactOutcome::corner:
      return "corner";
    case ContactOutcome::other_wall:
      return "other-wall";
    case ContactOutcome::left_domain:
      return "left-domain";
    case ContactOutcome::out_of_time:
      return "out-of-time";
  }
  return "unknown";
}

ContactMonitor::ContactMonitor(std::shared_ptr<const FibreModel> model, Walls walls,
                               int polyline_points, double time_tolerance)
    : model_(std::move(model)),
      walls_(std::move(walls)),
      radius_(0.5 * model_->properties().diameter),
      time_tolerance_(time_tolerance) {
  arc_lengths_ =
      Eigen::VectorXd::LinSpaced(polyline_points, -0.5 * model_->length(), 0.5 * model_->length());
}

Clearance ContactMonitor::clearance(const Eigen::VectorXd& q) const {
  Clearance best;
  best.value = std::numeric_limits<double>::infinity();
  const Eigen::Index n = arc_lengths_.size();
  std::vector<Eigen::Vector2d> points(n);
  double leading_x = -std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < n; ++k) {
    points[k] = model_->point(q, arc_lengths_(k));
    leading_x = std::max(leading_x, points[k].x());
  }
  for (std::size_t w = 0; w < walls_.segments.size(); ++w) {
    const WallSegment& wall = walls_.segments[w];
    if (std::find(ignored_.begin(), ignored_.end(), wall.role) != ignored_.end()) continue;
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
      Eigen::Vector2d on_fibre, on_wall;
      const double d =
          segment_distance(points[k], points[k + 1], wall.start, wall.end, &on_fibre, &on_wall);
      if (d - radius_ < best.value) {
        best.value = d - radius_;
        best.segment = static_cast<int>(w);
        best.wall_point = on_wall;
        best.fibre_point = on_fibre;
        best.at_outlet = false;
      }
    }
  }
  const double outlet_margin = walls_.outlet_x - leading_x;
  if (outlet_margin < best.value) {
    best.value = outlet_margin;
    best.at_outlet = true;
    best.segment = -1;
  }
  return best;
}

ContactEvent ContactMonitor::classify(double time, const Clearance& c) const {
  ContactEvent event;
  event.time = time;
  event.clearance = c;
  if (c.at_outlet) {
    event.outcome = ContactOutcome::left_domain;
    return event;
  }
  event.role = walls_.segments[c.segment].role;
  // Touching the corner point itself (the closest wall point is the corner,
  // to within a thousandth of the fibre radius) is its own outcome.
  if (walls_.has_corner && (c.wall_point - walls_.corner).norm() <= 1e-3 * radius_) {
    event.outcome = ContactOutcome::corner;
  } else if (event.role == WallRole::slot_downstream) {
    event.outcome = ContactOutcome::enters;
  } else if (event.role == WallRole::channel_downstream) {
    event.outcome = ContactOutcome::passes;
  } else {
    event.outcome = ContactOutcome::other_wall;
  }
  return event;
}

double ContactMonitor::locate(const StepInterpolant& step, const FibreOdeSystem& system) {
  std::vector<double> y;
  auto clearance_at = [&](double t) {
    step.state(t, y);
    return clearance(system.to_physical(y));
  };
  // Far from every wall the step cannot reach one: when the clearance at
  // the step's end exceeds twice the largest displacement of a fibre point
  // over the step, skip the scan (the motion within one accepted step is
  // close to its chord).
  {
    std::vector<double> y_begin, y_end;
    step.state(step.t_begin(), y_begin);
    step.state(step.t_end(), y_end);
    const Eigen::VectorXd q0 = system.to_physical(y_begin), q1 = system.to_physical(y_end);
    double displacement = 0.0;
    for (Eigen::Index k = 0; k < arc_lengths_.size(); k += 8)
      displacement = std::max(displacement, (model_->point(q1, arc_lengths_(k)) - model_->point(q0, arc_lengths_(k))).norm());
    displacement = std::max(displacement, (model_->point(q1, arc_lengths_(arc_lengths_.size() - 1)) -
                                           model_->point(q0, arc_lengths_(arc_lengths_.size() - 1)))
                                              .norm());
    if (clearance(q1).value > 2.0 * displacement + radius_) return -1.0;
  }
  // Scan the step in 8 pieces so a brief graze inside it is not missed.
  const int pieces = 8;
  double lo = step.t_begin();
  double hi = -1.0;
  for (int k = 1; k <= pieces; ++k) {
    const double t = step.t_begin() + (step.t_end() - step.t_begin()) * k / pieces;
    if (clearance_at(t).value <= 0.0) {
      hi = t;
      break;
    }
    lo = t;
  }
  if (hi < 0.0) return -1.0;
  // Bisection: clearance > 0 at lo, <= 0 at hi.
  while (hi - lo > time_tolerance_) {
    const double mid = 0.5 * (lo + hi);
    if (clearance_at(mid).value <= 0.0) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  event_ = classify(hi, clearance_at(hi));
  return hi;
}

}  // namespace fibreflow
