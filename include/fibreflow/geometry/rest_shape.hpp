// Rest shape of the fibre: a circular arc (model.md section 1).
#pragma once

#include <Eigen/Core>

namespace fibreflow {

/// Circular arc of length L and curvature kappa (1/m), 0 <= kappa L <= pi,
/// in the body frame: midpoint at the origin, tangent at the midpoint along
/// +x, centre of curvature at (0, 1/kappa). s in [-L/2, L/2].
///
///   rho(s) = (sin(kappa s)/kappa, (1 - cos(kappa s))/kappa)  -> (s, 0) as kappa -> 0
///   tau(s) = (cos(kappa s), sin(kappa s))
///   nu(s)  = (sin(kappa s), -cos(kappa s))   (away from the centre of curvature)
///
/// kappa = 0 is exact: both expressions are evaluated without cancellation.
class CircularArc {
 public:
  /// Throws std::invalid_argument unless L > 0 and 0 <= kappa L <= pi.
  CircularArc(double length, double curvature);
  static CircularArc straight(double length) { return {length, 0.0}; }
  static CircularArc from_arc_angle(double length, double arc_angle) {
    return {length, arc_angle / length};
  }

  double length() const { return length_; }
  double curvature() const { return curvature_; }
  double arc_angle() const { return curvature_ * length_; }

  Eigen::Vector2d position(double s) const;
  Eigen::Vector2d tangent(double s) const;
  Eigen::Vector2d normal(double s) const;

 private:
  double length_;
  double curvature_;
};

}  // namespace fibreflow
