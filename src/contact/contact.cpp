#include "fibreflow/contact/contact.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <bit>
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
    case ContactOutcome::stalled:
      return "stalled";
    case ContactOutcome::stapled:
      return "stapled";
    case ContactOutcome::cleared:
      return "cleared";
    case ContactOutcome::re_entered:
      return "re-entered";
  }
  return "unknown";
}

ContactMonitor::ContactMonitor(std::shared_ptr<const FibreModel> model, Walls walls,
                               int polyline_points, double time_tolerance)
    : model_(std::move(model)),
      walls_(std::move(walls)),
      samples_(*model_, model_->contact_samples(polyline_points)),
      radius_(0.5 * model_->diameter()),
      time_tolerance_(time_tolerance) {
  ignore({});
}

namespace {

// Gaps along x and along y between two axis-aligned boxes (x0, x1, y0,
// y1), 0 where they overlap: lower bounds on those distances between
// anything inside them.
Eigen::Vector2d box_gaps(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  return {std::max({0.0, a(0) - b(1), b(0) - a(1)}), std::max({0.0, a(2) - b(3), b(2) - a(3)})};
}

// Gap between two such boxes: a lower bound on the distance between
// anything inside them.
double box_gap(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Eigen::Vector2d d = box_gaps(a, b);
  return std::sqrt(d.x() * d.x() + d.y() * d.y());
}

Eigen::Vector4d segment_box(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return {std::min(p.x(), q.x()), std::max(p.x(), q.x()), std::min(p.y(), q.y()),
          std::max(p.y(), q.y())};
}

Eigen::Vector4d points_box(const Eigen::Matrix2Xd& points) {
  return {points.row(0).minCoeff(), points.row(0).maxCoeff(), points.row(1).minCoeff(),
          points.row(1).maxCoeff()};
}

}  // namespace

Eigen::Vector2d AxisReach::operator()(const FibreModel& model, const StepInterpolant& step,
                                      const FibreOdeSystem& system, const Eigen::VectorXd& start,
                                      const Eigen::VectorXd& end) {
  // Each state component's largest distance from its end value at the
  // step's start and thirds: for a cubic interpolant (rodas4's Hermite
  // output, ros4's) the distance anywhere in the step is at most 1.63
  // times that (the Lebesgue constant of the four equally spaced nodes),
  // within the factor 2.
  spread_ = (start - end).cwiseAbs();
  for (const double third : {1.0 / 3.0, 2.0 / 3.0}) {
    step.state(step.t_begin() + third * (step.t_end() - step.t_begin()), y_);
    system.to_physical(y_, q_);
    spread_ = spread_.cwiseMax((q_ - end).cwiseAbs());
  }
  q_ = end + spread_;
  return 2.0 * model.axis_displacement_bounds(q_, end);
}

void ContactMonitor::ignore(std::vector<WallRole> roles) {
  ignored_ = std::move(roles);
  watched_.clear();
  watched_boxes_.clear();
  for (std::size_t w = 0; w < walls_.segments.size(); ++w) {
    const WallSegment& wall = walls_.segments[w];
    if (std::find(ignored_.begin(), ignored_.end(), wall.role) != ignored_.end()) continue;
    watched_.push_back(static_cast<int>(w));
    watched_boxes_.push_back(segment_box(wall.start, wall.end));
  }
}

// The smallest distance over every (fibre piece, wall) pair, found in the
// pairs' order; a pair is skipped when the gap between its bounding boxes
// already rules it out (gap - radius >= the best so far, or > an upper
// bound from three fibre points), which leaves the minimum and the pair
// chosen among equal distances exactly as the full scan's.
Clearance ContactMonitor::clearance(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  return clearance_of(points);
}

Clearance ContactMonitor::clearance_of(const Eigen::Matrix2Xd& points) const {
  Clearance best;
  best.value = std::numeric_limits<double>::infinity();
  const Eigen::Index n = points.cols();
  const Eigen::Vector4d fibre_box = points_box(points);
  const double leading_x = fibre_box(1);
  double upper = std::numeric_limits<double>::infinity();
  for (const int w : watched_) {
    const WallSegment& wall = walls_.segments[w];
    for (Eigen::Index k : {Eigen::Index{0}, n / 2, n - 1}) {
      const Eigen::Vector2d p = points.col(k);
      upper = std::min(upper, (p - closest_point(wall.start, wall.end, p)).norm() - radius_);
    }
  }
  for (std::size_t i = 0; i < watched_.size(); ++i) {
    const int w = watched_[i];
    const WallSegment& wall = walls_.segments[w];
    const Eigen::Vector4d& wall_box = watched_boxes_[i];
    const double wall_gap = box_gap(fibre_box, wall_box) - radius_;
    if (wall_gap >= best.value || wall_gap > upper) continue;
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
      const double gap = box_gap(segment_box(points.col(k), points.col(k + 1)), wall_box) - radius_;
      if (gap >= best.value || gap > upper) continue;
      Eigen::Vector2d on_fibre, on_wall;
      const double d = segment_distance(points.col(k), points.col(k + 1), wall.start, wall.end,
                                        &on_fibre, &on_wall);
      if (d - radius_ < best.value) {
        best.value = d - radius_;
        best.segment = w;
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

double ContactMonitor::clearance_lower_bound(const Eigen::Matrix2Xd& points) const {
  const Eigen::Vector4d fibre_box = points_box(points);
  double bound = walls_.outlet_x - fibre_box(1);
  for (const Eigen::Vector4d& wall_box : watched_boxes_)
    bound = std::min(bound, box_gap(fibre_box, wall_box) - radius_);
  return bound;
}

double ContactMonitor::placement_lower_bound(const Eigen::VectorXd& q) const {
  const Eigen::Vector4d box = model_->bounding_box(q);
  double bound = walls_.outlet_x - box(1);
  for (const Eigen::Vector4d& wall_box : watched_boxes_)
    bound = std::min(bound, box_gap(box, wall_box) - radius_);
  return bound;
}

double ContactMonitor::clear_time(const Eigen::Vector4d& box,
                                  const Eigen::Vector2d& axis_speed) const {
  // Gap over speed; a gap that cannot close (zero speed) clears the step.
  auto time_to_close = [](double gap, double speed) {
    return gap <= 0.0 ? 0.0 : speed > 0.0 ? gap / speed : HUGE_VAL;
  };
  double clear = time_to_close(walls_.outlet_x - box(1), axis_speed.x());
  for (const Eigen::Vector4d& wall_box : watched_boxes_) {
    const Eigen::Vector2d gaps = box_gaps(box, wall_box);
    clear = std::min(clear, std::max(time_to_close(gaps.x() - radius_, axis_speed.x()),
                                     time_to_close(gaps.y() - radius_, axis_speed.y())));
  }
  return clear;
}

bool ContactMonitor::out_of_reach(const Eigen::Vector4d& box, double reach,
                                  const Eigen::Vector2d& axis) const {
  // The box's gap to a wall's box along x (or y) shrinks by at most the
  // points' move along x (or y); a touch needs both gaps within a radius.
  const double reach_x = axis.x() + 2.0 * radius_, reach_y = axis.y() + 2.0 * radius_;
  const double outlet = walls_.outlet_x - box(1);
  if (!(outlet > reach || outlet > axis.x() + radius_)) return false;
  for (const Eigen::Vector4d& wall_box : watched_boxes_) {
    const Eigen::Vector2d gaps = box_gaps(box, wall_box);
    if (!(box_gap(box, wall_box) - radius_ > reach || gaps.x() > reach_x || gaps.y() > reach_y))
      return false;
  }
  return true;
}

ContactEvent ContactMonitor::classify(double time, const Clearance& c) const {
  ContactEvent event;
  event.time = time;
  event.clearance = c;
  if (c.at_outlet) {
    event.outcome = ContactOutcome::left_domain;
    event.boundary = "channel-outlet";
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
    ++clearance_evaluations_;
    return clearance(system.to_physical(y));
  };
  // Far from every wall the step cannot reach one: when the clearance at
  // the step's end exceeds twice the largest displacement of a fibre point
  // over the step, skip the scan (the motion within one accepted step is
  // close to its chord).
  double displacement = 0.0;  // the largest chord of a fibre point over the step
  Eigen::Vector2d axis;       // how far a point may be from its end, along x and y
  {
    // The step's two end states; its start is the last step's end.
    const bool continues = have_last_ && last_time_ == step.t_begin();
    if (!continues) {
      step.state(step.t_begin(), state_);
      last_q_ = system.to_physical(state_);
    }
    step.state(step.t_end(), state_);
    q_ = system.to_physical(state_);
    // First a bound from the state alone: the model's bound on how far a
    // fibre point moves over the step.
    const double largest_move = model_->displacement_bound(last_q_, q_);
    const double iso_reach = 2.0 * largest_move + radius_;
    bool far = placement_lower_bound(q_) > iso_reach;
    if (!far) {
      // Along each axis too: a fibre carried fast along a wall is far
      // from it when its move toward the wall is small.
      axis = axis_reach_(*model_, step, system, last_q_, q_);
      far = out_of_reach(model_->bounding_box(q_), iso_reach, axis);
    }
    const bool had_points = continues && have_last_points_;
    last_q_.swap(q_);
    last_time_ = step.t_end();
    have_last_ = true;
    if (far) {
      have_last_points_ = false;
      return -1.0;
    }
    // Then the points: the largest displacement of a fibre point, the box
    // bound, and the exact clearance only when neither decides.
    if (had_points) {
      start_points_.swap(end_points_);
    } else {
      samples_.points(q_, start_points_);  // q_ now holds the step's start
    }
    samples_.points(last_q_, end_points_);
    have_last_points_ = true;
    displacement = (end_points_ - start_points_).colwise().norm().maxCoeff();
    const double reach = 2.0 * displacement + radius_;
    if (clearance_lower_bound(end_points_) > reach ||
        out_of_reach(points_box(end_points_), reach, axis))
      return -1.0;
    ++clearance_evaluations_;
    if (clearance_of(end_points_).value > reach) return -1.0;
  }
  // The clearance is a distance to finite walls, unsigned: a point could
  // pass through a wall between two samples. It changes no faster than a
  // point moves, at most twice the chord's rate (as above); and the gaps
  // to each wall along x and y no faster than the points move along x and
  // y, which keeps the samples far apart for a fibre carried along a wall
  // close to it.
  const double duration = step.t_end() - step.t_begin();
  const double speed = 2.0 * displacement / duration;
  const Eigen::Vector2d axis_speed = axis / duration;
  const double hit = first_zero(
      step,
      [&](double t) {
        step.state(t, y);
        samples_.points(system.to_physical(y), probe_points_);
        ++clearance_evaluations_;
        return ZeroProbe{clearance_of(probe_points_).value,
                         clear_time(points_box(probe_points_), axis_speed)};
      },
      time_tolerance_, 8, speed);
  if (hit < 0.0) return -1.0;
  event_ = classify(hit, clearance_at(hit));
  return hit;
}

namespace {

// How far g could fall from a sample before it could reach zero, as a
// change of g at `speed`: g itself, or the sample's clear time at that
// speed when it is longer (g > 0). With no clear time this is g, so the
// tests below are the speed bound's alone, bit for bit.
double clear_reach(const ZeroProbe& p, double speed) {
  return p.value > 0.0 ? std::max(p.value, speed * p.clear_for) : p.value;
}

// The first sample time in (a, b] where g <= 0, halving every piece over
// which g could reach zero and come back (g > 0 at a): where the spans
// that the speed bound and the clear times give from a forward and from b
// back do not cover it (speed (b - a) >= reach(a) + reach(b)); -1 when
// none. `lo` is left at the last sample with g > 0 before it.
double first_nonpositive(const std::function<ZeroProbe(double)>& probe, double a,
                         const ZeroProbe& pa, double b, const ZeroProbe& pb, double speed,
                         double tolerance, double& lo, int depth = 0) {
  if (pb.value > 0.0 && speed * (b - a) >= clear_reach(pa, speed) + clear_reach(pb, speed) &&
      b - a > tolerance && depth < 48) {
    const double mid = 0.5 * (a + b);
    const ZeroProbe pm = probe(mid);
    if (pm.value <= 0.0) return mid;
    const double hit = first_nonpositive(probe, a, pa, mid, pm, speed, tolerance, lo, depth + 1);
    if (hit >= 0.0) return hit;
    lo = mid;
    return first_nonpositive(probe, mid, pm, b, pb, speed, tolerance, lo, depth + 1);
  }
  return pb.value <= 0.0 ? b : -1.0;
}

// Bisection of a crossing bracketed by g > 0 at lo and g <= 0 at hi.
double bisect(const std::function<double(double)>& g, double lo, double hi, double tolerance) {
  while (hi - lo > tolerance) {
    const double mid = 0.5 * (lo + hi);
    if (g(mid) <= 0.0) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return hi;
}

}  // namespace

double first_zero(const StepInterpolant& step, const std::function<double(double)>& g,
                  double tolerance, int pieces, double speed) {
  if (speed > 0.0)
    return first_zero(
        step,
        [&](double t) {
          return ZeroProbe{g(t), 0.0};
        },
        tolerance, pieces, speed);
  // Scan so that a brief excursion inside the step is not missed.
  double lo = step.t_begin();
  for (int k = 1; k <= pieces; ++k) {
    const double t = step.t_begin() + (step.t_end() - step.t_begin()) * k / pieces;
    if (g(t) <= 0.0) return bisect(g, lo, t, tolerance);
    lo = t;
  }
  return -1.0;
}

double first_zero(const StepInterpolant& step, const std::function<ZeroProbe(double)>& probe,
                  double tolerance, int pieces, double speed) {
  if (!(speed > 0.0))
    return first_zero(
        step, [&](double t) { return probe(t).value; }, tolerance, pieces, 0.0);
  // Conservative advancement: g cannot reach zero before t + g(t) / speed
  // (nor within the sample's clear time), so the next sample goes there (at
  // least a `pieces`-th of the step on), and a piece over which g could
  // still dip to zero and back is halved.
  const double end = step.t_end(), shortest = (end - step.t_begin()) / pieces;
  double t = step.t_begin();
  ZeroProbe pt = probe(t);
  while (t < end) {
    const double reach = t + clear_reach(pt, speed) / speed;
    if (reach >= end) return -1.0;
    const double next = std::min(end, std::max(reach, t + shortest));
    const ZeroProbe pn = probe(next);
    double last_positive = t;
    const double hi = first_nonpositive(probe, t, pt, next, pn, speed, tolerance, last_positive);
    if (hi >= 0.0)
      return bisect([&](double time) { return probe(time).value; }, last_positive, hi, tolerance);
    t = next;
    pt = pn;
  }
  return -1.0;
}

// ---- continued contact -------------------------------------------------------

ContactConstraint::ContactConstraint(const FibreModel& model, Walls walls, double radius,
                                     double band, double approach_rate, int samples)
    : walls_(std::move(walls)),
      radius_(radius),
      band_(band),
      rate_(approach_rate),
      polygonal_(model.polygonal()),
      samples_(model, model.contact_samples(samples)) {}

std::vector<ContactConstraint::Contact> ContactConstraint::contacts(
    const FibreModel& model, const Eigen::VectorXd& q) const {
  std::vector<Contact> found;
  const Eigen::VectorXd& s = samples_.arc_lengths();
  const int count = static_cast<int>(samples_.size());
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  // No fibre point is farther than L/2 (along the fibre) from the middle
  // sample: a wall or corner farther than that plus the band is skipped.
  const Eigen::Vector2d middle = points.col(count / 2);
  const double reach = 0.5 * model.length() + radius_ + band_;
  // Walls are one-sided, the fluid on their left (walls.hpp): the gap is
  // the signed distance along the wall's normal, so a point that has
  // slipped behind a wall is pushed back out, never further in. Points
  // deeper behind a wall than a few radii are another wall's business.
  const double behind = -4.0 * radius_ - band_;
  std::vector<double> gap(count);
  for (const WallSegment& wall : walls_.segments) {
    if ((closest_point(wall.start, wall.end, middle) - middle).norm() > reach) continue;
    const Eigen::Vector2d along = (wall.end - wall.start).normalized();
    const Eigen::Vector2d normal(-along.y(), along.x());
    for (int k = 0; k < count; ++k) {
      double t = 0.0;
      const Eigen::Vector2d on_wall = closest_point(wall.start, wall.end, points.col(k), &t);
      const double signed_distance = (points.col(k) - on_wall).dot(normal);
      gap[k] = (t > 0.0 && t < 1.0 && signed_distance > behind)
                   ? signed_distance - radius_
                   : std::numeric_limits<double>::infinity();
    }
    const double h = s[1] - s[0];
    for (int k = 0; k < count; ++k) {
      if (gap[k] >= band_) continue;
      // A polygon's gap to a straight wall is smallest at joints: its local
      // minima there, ties included (a fibre lying flat on a wall rests on
      // all its joints, and a set chosen among equal gaps would flicker).
      if (polygonal_) {
        const double tie = 1e-9 * radius_;
        const bool end = k == 0 || k + 1 == count;
        if (!end && (gap[k - 1] < gap[k] - tie || gap[k + 1] < gap[k] - tie)) continue;
        found.push_back({s[k], normal, gap[k]});
        continue;
      }
      // Local minima of the gap, and both ends: a fibre nearly flat on a
      // wall has its minimum at one end but must not pivot the other end
      // into the wall.
      const bool end = k == 0 || k + 1 == count;
      if (!end && ((gap[k - 1] < gap[k]) || (gap[k + 1] < gap[k]))) continue;
      // An interior minimum is refined by a parabola through the three
      // samples, so that the contact point moves continuously along the
      // fibre (a jump from sample to sample would make qdot jump).
      double s_contact = s[k];
      Eigen::Vector2d point = points.col(k);
      if (!end && std::isfinite(gap[k - 1]) && std::isfinite(gap[k + 1])) {
        const double curvature = gap[k - 1] - 2.0 * gap[k] + gap[k + 1];
        if (curvature > 0.0) {
          const double shift = std::clamp(0.5 * h * (gap[k - 1] - gap[k + 1]) / curvature, -h, h);
          s_contact = s[k] + shift;
          point = model.point(q, s_contact);
        }
      }
      double t = 0.0;
      const Eigen::Vector2d on_wall = closest_point(wall.start, wall.end, point, &t);
      // Beyond a wall's end the contact is the corner's, found below.
      if (t <= 0.0 || t >= 1.0) continue;
      found.push_back({s_contact, normal, (point - on_wall).dot(normal) - radius_});
    }
  }
  // Wall ends (corners), each once: the fibre's closest point to it,
  // between samples, when that point lies beyond the end of every wall
  // that meets there (the corner's own region; elsewhere a wall contact
  // holds the fibre).
  std::vector<Eigen::Vector2d> corners;
  for (const WallSegment& wall : walls_.segments) {
    for (const Eigen::Vector2d& end : {wall.start, wall.end}) {
      const bool seen = std::any_of(corners.begin(), corners.end(), [&](const Eigen::Vector2d& c) {
        return (c - end).norm() <= 1e-12 * (1.0 + end.norm());
      });
      if (!seen) corners.push_back(end);
    }
  }
  for (const Eigen::Vector2d& corner : corners) {
    if ((corner - middle).norm() > reach) continue;
    double best = std::numeric_limits<double>::infinity(), best_s = 0.0;
    Eigen::Vector2d best_point = corner;
    for (int k = 0; k + 1 < count; ++k) {
      double t = 0.0;
      const Eigen::Vector2d p = closest_point(points.col(k), points.col(k + 1), corner, &t);
      const double d = (p - corner).norm();
      if (d < best) {
        best = d;
        best_s = s[k] + t * (s[k + 1] - s[k]);
        best_point = p;
      }
    }
    if (!(best - radius_ < band_ && best > 1e-15)) continue;
    bool in_region = true;
    for (const WallSegment& wall : walls_.segments) {
      const bool at_start = (wall.start - corner).norm() <= 1e-12 * (1.0 + corner.norm());
      const bool at_end = (wall.end - corner).norm() <= 1e-12 * (1.0 + corner.norm());
      if (!at_start && !at_end) continue;
      const Eigen::Vector2d outward = at_start ? wall.start - wall.end : wall.end - wall.start;
      if ((best_point - corner).dot(outward) < 0.0) in_region = false;
    }
    if (in_region) found.push_back({best_s, (best_point - corner) / best, best - radius_});
  }
  return found;
}

namespace {

// min 1/2 l.A l + b.l over l >= 0 (A symmetric positive semidefinite), by
// the active-set method of Lawson and Hanson's NNLS carried over to a
// quadratic: constraints are freed one at a time, most violated first, and
// each free set's equality-constrained minimum is stepped toward until a
// multiplier would turn negative. Finite and exact to rounding; false if a
// free set's matrix is singular or the iterations run out.
bool nonnegative_qp(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double tolerance,
                    Eigen::VectorXd& lambda) {
  const int n = static_cast<int>(b.size());
  lambda.setZero(n);
  std::vector<bool> free(n, false);
  for (int outer = 0; outer < 3 * n + 10; ++outer) {
    const Eigen::VectorXd w = A * lambda + b;
    int most = -1;
    for (int i = 0; i < n; ++i)
      if (!free[i] && w(i) < -tolerance && (most < 0 || w(i) < w(most))) most = i;
    if (most < 0) {
      // The free multipliers must also be complementary: w = 0 where l > 0.
      for (int i = 0; i < n; ++i)
        if (lambda(i) < 0.0 || (lambda(i) > 0.0 && std::abs(w(i)) > 1e3 * tolerance)) return false;
      return true;
    }
    free[most] = true;
    for (int inner = 0; inner < n + 1; ++inner) {
      std::vector<int> members;
      for (int i = 0; i < n; ++i)
        if (free[i]) members.push_back(i);
      const int m = static_cast<int>(members.size());
      Eigen::MatrixXd As(m, m);
      Eigen::VectorXd bs(m);
      for (int i = 0; i < m; ++i) {
        bs(i) = -b(members[i]);
        for (int j = 0; j < m; ++j) As(i, j) = A(members[i], members[j]);
      }
      const Eigen::LDLT<Eigen::MatrixXd> factor(As);
      if (factor.info() != Eigen::Success) return false;
      const Eigen::VectorXd z = factor.solve(bs);
      if (!z.allFinite() ||
          (As * z - bs).cwiseAbs().maxCoeff() > 1e-8 * (bs.cwiseAbs().maxCoeff() + tolerance))
        return false;
      if ((z.array() > 0.0).all()) {
        for (int i = 0; i < m; ++i) lambda(members[i]) = z(i);
        break;
      }
      // Step from lambda toward z until the first free multiplier reaches 0.
      double step = 1.0;
      for (int i = 0; i < m; ++i)
        if (z(i) <= 0.0) {
          const double current = lambda(members[i]);
          step = std::min(step, current / (current - z(i)));
        }
      for (int i = 0; i < m; ++i) {
        double& value = lambda(members[i]);
        value += step * (z(i) - value);
        if (value <= 1e-15 * (std::abs(z(i)) + 1e-300) || (z(i) <= 0.0 && value <= 0.0)) {
          value = 0.0;
          free[members[i]] = false;
        }
      }
    }
  }
  return false;
}

}  // namespace

void ContactConstraint::apply(
    const FibreModel& model, const Eigen::VectorXd& q,
    const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>& solve,
    Eigen::VectorXd& qdot) const {
  const std::vector<Contact> active = contacts(model, q);
  if (active.empty()) return;
  const int nc = static_cast<int>(active.size());
  std::vector<Eigen::VectorXd> g(nc), h(nc);
  for (int c = 0; c < nc; ++c) {
    g[c] = model.generalized_point_force(q, active[c].arc_length, active[c].normal);
    solve(g[c], h[c]);  // h = M^{-1} g
  }
  Eigen::MatrixXd A(nc, nc);
  Eigen::VectorXd b(nc);
  for (int i = 0; i < nc; ++i) {
    for (int j = 0; j < nc; ++j) A(i, j) = g[i].dot(h[j]);
    b(i) = g[i].dot(qdot) + rate_ * active[i].gap;
  }
  // w = A lambda + b >= 0, lambda >= 0, lambda . w = 0. Few contacts: the
  // exact solution, by trying active sets smallest first (a smooth,
  // deterministic qdot; an iterative solver's residue would make the
  // adaptive step chatter). Many (a polygon lying on a wall): the same
  // exact solution by an active-set method (nonnegative_qp); projected
  // Gauss-Seidel only if that fails.
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(nc);
  const double scale = b.cwiseAbs().maxCoeff() + 1e-300;
  bool solved = (b.array() >= 0.0).all();
  if (!solved && nc <= 10) {
    // Active sets by increasing size, without building or sorting a list.
    const unsigned all = 1u << nc;
    for (int size = 1; size <= nc && !solved; ++size) {
      for (unsigned set = 1; set < all && !solved; ++set) {
        if (std::popcount(set) != size) continue;
        std::vector<int> members;
        for (int i = 0; i < nc; ++i)
          if (set & (1u << i)) members.push_back(i);
        const int na = static_cast<int>(members.size());
        Eigen::MatrixXd As(na, na);
        Eigen::VectorXd bs(na);
        for (int i = 0; i < na; ++i) {
          bs(i) = -b(members[i]);
          for (int j = 0; j < na; ++j) As(i, j) = A(members[i], members[j]);
        }
        const Eigen::LDLT<Eigen::MatrixXd> factor(As);
        if (factor.info() != Eigen::Success) continue;
        const Eigen::VectorXd ls = factor.solve(bs);
        if (!ls.allFinite() || (ls.array() < 0.0).any()) continue;
        if ((As * ls - bs).cwiseAbs().maxCoeff() > 1e-10 * scale) continue;  // singular set
        Eigen::VectorXd trial = Eigen::VectorXd::Zero(nc);
        for (int i = 0; i < na; ++i) trial(members[i]) = ls(i);
        if (((A * trial + b).array() >= -1e-12 * scale).all()) {
          lambda = trial;
          solved = true;
        }
      }
    }
  }
  if (!solved && nc > 10) solved = nonnegative_qp(A, b, 1e-12 * scale, lambda);
  for (int iteration = 0; !solved && iteration < 500; ++iteration) {
    double change = 0.0;
    for (int i = 0; i < nc; ++i) {
      if (!(A(i, i) > 0.0)) continue;
      const double w = A.row(i).dot(lambda) + b(i);
      const double updated = std::max(0.0, lambda(i) - w / A(i, i));
      change = std::max(change, std::abs(updated - lambda(i)) * A(i, i));
      lambda(i) = updated;
    }
    if (change <= 1e-14 * scale) break;
  }
  for (int c = 0; c < nc; ++c) qdot += lambda(c) * h[c];
}

DomainMonitor::DomainMonitor(std::shared_ptr<const FibreModel> model, const Walls& box,
                             double time_tolerance)
    : model_(std::move(model)),
      box_(box),
      samples_(*model_, model_->contact_samples(33)),
      time_tolerance_(time_tolerance) {}

double DomainMonitor::margin(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  return std::min(
      {points.row(0).minCoeff() - box_.inlet_x, box_.outlet_x - points.row(0).maxCoeff(),
       points.row(1).minCoeff() - box_.bottom_y, box_.top_y - points.row(1).maxCoeff()});
}

double DomainMonitor::locate(const StepInterpolant& step, const FibreOdeSystem& system) {
  std::vector<double> y;
  auto margin_at = [&](double time) {
    step.state(time, y);
    return margin(system.to_physical(y));
  };
  const double hit = first_zero(step, margin_at, time_tolerance_);
  if (hit < 0.0) return -1.0;
  step.state(hit, y);
  Eigen::Matrix2Xd points;
  samples_.points(system.to_physical(y), points);
  const double margins[4] = {
      points.row(0).minCoeff() - box_.inlet_x, box_.outlet_x - points.row(0).maxCoeff(),
      points.row(1).minCoeff() - box_.bottom_y, box_.top_y - points.row(1).maxCoeff()};
  static const char* const names[4] = {"x-min", "x-max", "y-min", "y-max"};
  ContactEvent event;
  event.outcome = ContactOutcome::left_domain;
  event.time = hit;
  event.boundary = names[std::min_element(margins, margins + 4) - margins];
  event_ = event;
  return hit;
}

ScreeningMonitor::ScreeningMonitor(std::shared_ptr<const FibreModel> model, const Walls& walls,
                                   const ScreenGeometry& screen, const ScreenDecision& decision,
                                   double time_tolerance)
    : model_(std::move(model)),
      walls_(walls),
      screen_(screen),
      decision_(decision),
      samples_(*model_, model_->contact_samples(33)),
      radius_(0.5 * model_->diameter()),
      time_tolerance_(time_tolerance) {
  const double upstream_edge =
      std::isnan(screen_.upstream_edge_x) ? screen_.downstream_edge_x : screen_.upstream_edge_x;
  arrival_x_ = upstream_edge - model_->length();
}

Eigen::Vector3d ScreeningMonitor::margins_of(const Eigen::Matrix2Xd& points) const {
  const double rearmost = points.row(0).minCoeff(), leading = points.row(0).maxCoeff();
  const double lowest = points.row(1).minCoeff(), highest = points.row(1).maxCoeff();
  const double domain = std::min({rearmost - walls_.inlet_x, walls_.outlet_x - leading,
                                  lowest - walls_.bottom_y, walls_.top_y - highest});
  return {highest - (screen_.entrance_y - decision_.entry_depth),
          screen_.downstream_edge_x + decision_.pass_distance - rearmost, domain};
}

bool ScreeningMonitor::margins_out_of_reach(const Eigen::Matrix2Xd& points, double reach,
                                            const Eigen::Vector2d& axis) const {
  // The margins are each along one axis: one along x changes by at most
  // the points' move along x, one along y by their move along y.
  const double rearmost = points.row(0).minCoeff(), leading = points.row(0).maxCoeff();
  const double lowest = points.row(1).minCoeff(), highest = points.row(1).maxCoeff();
  const double along_x = std::min({screen_.downstream_edge_x + decision_.pass_distance - rearmost,
                                   rearmost - walls_.inlet_x, walls_.outlet_x - leading});
  const double along_y = std::min({highest - (screen_.entrance_y - decision_.entry_depth),
                                   lowest - walls_.bottom_y, walls_.top_y - highest});
  return (along_x > reach || along_x > axis.x()) && (along_y > reach || along_y > axis.y());
}

Eigen::Vector3d ScreeningMonitor::margins(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  return margins_of(points);
}

std::string ScreeningMonitor::boundary(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  const double rearmost = points.row(0).minCoeff(), leading = points.row(0).maxCoeff();
  const double highest = points.row(1).maxCoeff();
  Eigen::Index low = 0;
  const double lowest = points.row(1).minCoeff(&low);
  const double margin[4] = {rearmost - walls_.inlet_x, walls_.outlet_x - leading,
                            lowest - walls_.bottom_y, walls_.top_y - highest};
  const int which = static_cast<int>(std::min_element(margin, margin + 4) - margin);
  if (which == 0) return "inlet";
  if (which == 1) return "channel-outlet";
  if (which == 3) return "domain-top";
  // The bottom below the slot is the slot's outlet (accepted fibres leave
  // there); elsewhere it is the domain's edge.
  const double x = points(0, low);
  const bool below_slot = x <= screen_.downstream_edge_x &&
                          (std::isnan(screen_.upstream_edge_x) || x >= screen_.upstream_edge_x);
  return below_slot ? "slot-outlet" : "domain-bottom";
}

bool ScreeningMonitor::across_the_edge(const Eigen::VectorXd& q) const {
  if (!walls_.has_corner) return false;
  Eigen::Matrix2Xd points;
  samples_.points(q, points);
  const Eigen::Vector2d corner = walls_.corner;
  bool in_slot = false, beyond = false;
  double distance = HUGE_VAL;
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const Eigen::Vector2d p = points.col(k);
    // Over the slot's mouth at the height of a fibre resting on the edges,
    // or inside the slot: a fibre bridging the slot, pressed onto both
    // edges by the suction, is held too.
    const bool over_mouth = p.x() < corner.x() - radius_ && (std::isnan(screen_.upstream_edge_x) ||
                                                             p.x() > screen_.upstream_edge_x);
    in_slot = in_slot || (over_mouth && p.y() < screen_.entrance_y + 1.5 * radius_) ||
              (p.x() < corner.x() && p.y() < screen_.entrance_y - radius_);
    beyond = beyond || p.x() > corner.x() + radius_;
    if (k + 1 < points.cols())
      distance = std::min(distance,
                          (closest_point(p, points.col(k + 1), corner) - corner).norm() - radius_);
  }
  return in_slot && beyond && distance <= 0.5 * radius_;
}

void ScreeningMonitor::finish(double time, const Eigen::VectorXd& q) {
  if (event_ || !across_the_edge(q)) return;
  ContactEvent event;
  event.outcome = ContactOutcome::stapled;
  event.time = time;
  event_ = event;
}

double ScreeningMonitor::locate(const StepInterpolant& step, const FibreOdeSystem& system) {
  std::vector<double> y;
  auto margins_at = [&](double time) {
    step.state(time, y);
    return margins(system.to_physical(y));
  };
  // The step's two ends; a step far from every decision is skipped (its
  // margins at the end exceed twice the model's bound on a point's move,
  // the margins being 1-Lipschitz in the points, or each the move along
  // its own axis).
  if (!(have_last_ && last_time_ == step.t_begin())) {
    step.state(step.t_begin(), y);
    last_q_ = system.to_physical(y);
  }
  step.state(step.t_end(), y);
  const Eigen::VectorXd q_end = system.to_physical(y);
  if (std::isnan(arrival_height_) && model_->centroid(q_end).x() >= arrival_x_) {
    // The arrival: the crossing bisected on the centroid's x.
    double lo = step.t_begin(), hi = step.t_end();
    if (model_->centroid(last_q_).x() >= arrival_x_) hi = lo;  // crossed before the watch
    while (hi - lo > time_tolerance_) {
      const double mid = 0.5 * (lo + hi);
      step.state(mid, y);
      (model_->centroid(system.to_physical(y)).x() >= arrival_x_ ? hi : lo) = mid;
    }
    step.state(hi, y);
    arrival_height_ = model_->centroid(system.to_physical(y)).y() - screen_.entrance_y;
    step.state(step.t_end(), y);
  }
  const double move = 2.0 * model_->displacement_bound(last_q_, q_end);
  Eigen::Matrix2Xd end_points;
  samples_.points(q_end, end_points);
  const bool beyond_reach =
      margins_of(end_points).minCoeff() > move ||
      margins_out_of_reach(end_points, move, axis_reach_(*model_, step, system, last_q_, q_end));
  last_q_ = q_end;
  last_time_ = step.t_end();
  have_last_ = true;
  double earliest = -1.0;
  int decided = -1;
  if (!beyond_reach) {
    earliest = first_zero(
        step, [&](double time) { return margins_at(time).minCoeff(); }, time_tolerance_);
    if (earliest >= 0.0) margins_at(earliest).minCoeff(&decided);
  }
  if (earliest < 0.0) {
    // Stapling is a state that lasts, not a crossing: the end of each step.
    if (std::isfinite(decision_.staple_time) && across_the_edge(q_end)) {
      if (held_since_ < 0.0) held_since_ = step.t_begin();
      if (step.t_end() - held_since_ >= decision_.staple_time) {
        ContactEvent event;
        event.outcome = ContactOutcome::stapled;
        event.time = step.t_end();
        event_ = event;
        return step.t_end();
      }
    } else {
      // A release: a hold long enough to be stapling that a backflush ended.
      if (held_since_ >= 0.0 && decision_.backflush &&
          step.t_end() - held_since_ >= decision_.min_hold && decision_.backflush(step.t_end())) {
        ++backflush_releases_;
        released_hold_time_ += step.t_end() - held_since_;
      }
      held_since_ = -1.0;
    }
    return -1.0;
  }
  ContactEvent event;
  event.time = earliest;
  const bool released = backflush_releases_ > 0;
  event.outcome = decided == 0   ? (released ? ContactOutcome::re_entered : ContactOutcome::enters)
                  : decided == 1 ? (released ? ContactOutcome::cleared : ContactOutcome::passes)
                                 : ContactOutcome::left_domain;
  if (decided == 2) {
    step.state(earliest, y);
    event.boundary = boundary(system.to_physical(y));
    event.clearance.at_outlet = event.boundary == "channel-outlet";
  }
  event_ = event;
  return earliest;
}

}  // namespace fibreflow
