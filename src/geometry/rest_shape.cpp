#include "fibreflow/geometry/rest_shape.hpp"
#include "fibreflow/base/errors.hpp"

#include "fibreflow/geometry/walls.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace fibreflow {

CircularArc::CircularArc(double length, double curvature) : length_(length), curvature_(curvature) {
  if (!(length > 0.0) || !std::isfinite(length))
    throw InputError("arc length must be positive and finite");
  if (!(curvature >= 0.0) || !(curvature * length <= std::numbers::pi * (1.0 + 1e-12)))
    throw InputError("arc angle kappa L must lie in [0, pi]");
}

Eigen::Vector2d CircularArc::position(double s) const {
  if (curvature_ == 0.0) return {s, 0.0};
  const double angle = curvature_ * s;
  // 1 - cos(a) = 2 sin^2(a/2) avoids cancellation for small a.
  const double half_sine = std::sin(0.5 * angle);
  return {std::sin(angle) / curvature_, 2.0 * half_sine * half_sine / curvature_};
}

Eigen::Vector2d CircularArc::tangent(double s) const {
  const double angle = curvature_ * s;
  return {std::cos(angle), std::sin(angle)};
}

Eigen::Vector2d CircularArc::normal(double s) const {
  const double angle = curvature_ * s;
  return {std::sin(angle), -std::cos(angle)};
}

}  // namespace fibreflow

namespace fibreflow {
namespace {

// theta0(s) of arcs and kinks, s in [-L/2, L/2], theta0(-L/2) = 0; kinks
// already snapped to joints are counted for s beyond them.
double arcs_angle(const RestShapeSpec& shape, double s) {
  const double from_start = s + 0.5 * shape.length;
  if (shape.arcs.empty()) return shape.curvature * from_start;
  double angle = 0.0, start = 0.0;
  for (const RestShapeSpec::Arc& arc : shape.arcs) {
    const double end = start + arc.length;
    angle += arc.curvature * (std::clamp(from_start, start, end) - start);
    start = end;
  }
  return angle;
}

// The polyline's points at arc lengths `at` (measured along it from its
// first point, scaled to the shape's length).
std::vector<Eigen::Vector2d> polyline_points(const std::vector<Eigen::Vector2d>& line,
                                             double length, const std::vector<double>& at) {
  std::vector<double> cumulative(line.size(), 0.0);
  for (std::size_t i = 1; i < line.size(); ++i)
    cumulative[i] = cumulative[i - 1] + (line[i] - line[i - 1]).norm();
  const double scale = cumulative.back() / length;
  std::vector<Eigen::Vector2d> out;
  std::size_t piece = 1;
  for (const double a : at) {
    const double target = a * scale;
    while (piece + 1 < line.size() && cumulative[piece] < target) ++piece;
    const double span = cumulative[piece] - cumulative[piece - 1];
    const double f =
        span > 0.0 ? std::clamp((target - cumulative[piece - 1]) / span, 0.0, 1.0) : 0.0;
    out.push_back(line[piece - 1] + f * (line[piece] - line[piece - 1]));
  }
  return out;
}

}  // namespace

Eigen::VectorXd segment_rest_angles(const RestShapeSpec& shape, int segments) {
  const double L = shape.length;
  if (!(L > 0.0) || !std::isfinite(L)) throw InputError("rest shape: length must be positive");
  if (segments < 2) throw InputError("rest shape: at least 2 segments");
  const double h = L / segments;
  Eigen::VectorXd theta(segments);
  if (!shape.polyline.empty()) {
    if (shape.polyline.size() < 2)
      throw InputError("rest shape: a polyline needs at least 2 points");
    // Relative to its first point and its extent: the shape is scaled to
    // the fibre's length anyway, and traced coordinates of 1e-300 or 1e300
    // must neither underflow nor overflow.
    std::vector<Eigen::Vector2d> line = shape.polyline;
    double extent = 0.0;
    for (const Eigen::Vector2d& p : line)
      extent = std::max(extent, (p - line.front()).cwiseAbs().maxCoeff());
    if (!(extent > 0.0) || !std::isfinite(extent))
      throw InputError(extent > 0.0 ? "rest shape: the polyline's coordinates are not finite"
                                    : "rest shape: the polyline's points all coincide");
    for (Eigen::Vector2d& p : line) p = (p - shape.polyline.front()) / extent;
    double total = 0.0;
    for (std::size_t i = 1; i < line.size(); ++i) total += (line[i] - line[i - 1]).norm();
    if (!(total > 0.0) || !std::isfinite(total))
      throw InputError("rest shape: the polyline has no length");
    std::vector<double> at(segments + 1);
    for (int k = 0; k <= segments; ++k) at[k] = k * h;
    const std::vector<Eigen::Vector2d> nodes = polyline_points(line, L, at);
    double previous = 0.0;
    for (int k = 0; k < segments; ++k) {
      const Eigen::Vector2d chord = nodes[k + 1] - nodes[k];
      if (!(chord.norm() > 1e-9 * total / segments))  // in the trace's own units
        throw InputError(
            "rest shape: the polyline doubles back on itself within one segment: use more "
            "segments or a smoother polyline");
      double angle = std::atan2(chord.y(), chord.x());
      // Unwrapped: the turn between neighbours is the one below pi.
      if (k > 0) angle = previous + std::remainder(angle - previous, 2.0 * std::numbers::pi);
      theta(k) = previous = angle;
    }
    // The same limit as an arc's after resampling: no joint turns by more
    // than a quarter turn (the chords no longer stand for the curve).
    for (int k = 1; k < segments; ++k)
      if (std::abs(theta(k) - theta(k - 1)) > 0.5 * std::numbers::pi)
        throw InputError("rest shape: the traced shape turns by " +
                         std::to_string(std::lround(std::abs(theta(k) - theta(k - 1)) * 180.0 /
                                                    std::numbers::pi)) +
                         " degrees at joint " + std::to_string(k) + " of " +
                         std::to_string(segments) +
                         " segments (at most 90): use more segments or a smoother trace");
  } else {
    // A segment must not turn by more than a quarter turn of rest curvature:
    // its chord would no longer stand for the curve (and beyond half a turn
    // the direction is lost).
    double sharpest = std::abs(shape.curvature);
    for (const RestShapeSpec::Arc& arc : shape.arcs)
      sharpest = std::max(sharpest, std::abs(arc.curvature));
    if (sharpest * h > 0.5 * std::numbers::pi)
      throw InputError(
          "rest shape: the curvature turns a segment by more than 90 degrees: use more segments "
          "(at least " +
          std::to_string(static_cast<long>(std::ceil(2.0 * sharpest * L / std::numbers::pi))) +
          ")");
    if (!shape.arcs.empty()) {
      double total = 0.0;
      for (const RestShapeSpec::Arc& arc : shape.arcs) {
        if (!(arc.length > 0.0) || !std::isfinite(arc.curvature))
          throw InputError("rest shape: each arc needs a positive length and a finite curvature");
        total += arc.length;
      }
      if (std::abs(total - L) > 1e-9 * L)
        throw InputError("rest shape: the arcs' lengths must add up to the fibre length");
    }
    for (int k = 0; k < segments; ++k) {
      // The segment's direction is that of the chord int_a^b (cos theta0,
      // sin theta0) ds of the curve over it, summed at 16 midpoints: exact
      // for a segment within one arc (the sum is symmetric about its
      // middle, as the chord is), approximate across an arc's end.
      const double a = -0.5 * L + k * h;
      Eigen::Vector2d chord = Eigen::Vector2d::Zero();
      constexpr int parts = 16;
      for (int p = 0; p < parts; ++p) {
        const double angle = arcs_angle(shape, a + (p + 0.5) * h / parts);
        chord += Eigen::Vector2d(std::cos(angle), std::sin(angle));
      }
      double angle = std::atan2(chord.y(), chord.x());
      const double middle = arcs_angle(shape, a + 0.5 * h);
      theta(k) = middle + std::remainder(angle - middle, 2.0 * std::numbers::pi);
    }
    // Kinks as turns at joints, then summed along the fibre (prefix sums).
    Eigen::VectorXd turn = Eigen::VectorXd::Zero(segments);
    for (const RestShapeSpec::Kink& kink : shape.kinks) {
      if (!(std::abs(kink.arc_length) < 0.5 * L) || !std::isfinite(kink.angle))
        throw InputError("rest shape: a kink must lie inside the fibre");
      const long joint = std::lround((kink.arc_length + 0.5 * L) / h);
      turn(std::clamp(joint, 1L, static_cast<long>(segments) - 1)) += kink.angle;
    }
    if (turn.cwiseAbs().maxCoeff() >= std::numbers::pi)
      throw InputError("rest shape: kinks at one joint turn the fibre by 180 degrees or more");
    double accumulated = 0.0;
    for (int k = 0; k < segments; ++k) theta(k) += (accumulated += turn(k));
  }
  theta.array() -= theta.mean();
  check_no_self_crossing(theta, h);
  return theta;
}

void check_no_self_crossing(const Eigen::VectorXd& theta, double h) {
  // The chain of segments from the angles; any two that are not neighbours
  // must not meet (a rest shape that crosses itself is no fibre).
  const int n = static_cast<int>(theta.size());
  std::vector<Eigen::Vector2d> nodes(n + 1, Eigen::Vector2d::Zero());
  for (int k = 0; k < n; ++k)
    nodes[k + 1] = nodes[k] + h * Eigen::Vector2d(std::cos(theta(k)), std::sin(theta(k)));
  const double tolerance = 1e-9 * h;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 2; j < n; ++j) {
      // Boxes first: segments are h long, so farther starts cannot meet.
      if ((nodes[i] - nodes[j]).cwiseAbs().maxCoeff() > 2.0 * h) continue;
      if (segment_distance(nodes[i], nodes[i + 1], nodes[j], nodes[j + 1]) <= tolerance)
        throw InputError("rest shape: the fibre crosses itself (segment " + std::to_string(i + 1) +
                         " meets segment " + std::to_string(j + 1) + " of " + std::to_string(n) +
                         ")");
    }
  }
}

}  // namespace fibreflow
