// Rest shapes of the fibre: the circular arc of the modal model (docs/model.md
// section 1) and any planar shape for the rod model.
#pragma once

#include <Eigen/Core>
#include <vector>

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
  /// Throws InputError unless L > 0 and 0 <= kappa L <= pi.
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

namespace fibreflow {

/// A planar rest shape of any curvature, for the rod model: the rest
/// tangent angle theta0(s) along the arc length, s in [-L/2, L/2].
/// Given either as arcs and kinks or as a polyline.
struct RestShapeSpec {
  struct Arc {
    double length = 0.0;     // m
    double curvature = 0.0;  // 1/m, positive turning left (counter-clockwise)
  };
  struct Kink {
    double arc_length = 0.0;  // s of the kink (m), measured from the middle
    double angle = 0.0;       // concentrated turn of the tangent (rad), positive left
  };
  double length = 0.0;                    // L (m)
  double curvature = 0.0;                 // uniform curvature when `arcs` is empty (1/m)
  std::vector<Arc> arcs;                  // consecutive arcs from s = -L/2; their lengths sum to L
  std::vector<Kink> kinks;                // in addition to the arcs' curvature
  std::vector<Eigen::Vector2d> polyline;  // if given: the shape itself, scaled to length L
};

/// The rest tangent angles of `segments` equal straight segments of the
/// shape (the directions of its chords between s_k and s_k + L/N: for an
/// arc, its tangent at each segment's middle), less their mean, so that
/// the body frame of a symmetric shape has its chord along +x; a kink turns
/// the segments beyond the joint nearest to it. Throws
/// InputError for an inconsistent spec, a traced shape that
/// turns by more than 90 degrees at a joint after resampling, or a shape
/// that crosses itself.
Eigen::VectorXd segment_rest_angles(const RestShapeSpec& shape, int segments);

/// Throws InputError when the chain of segments of length h
/// at angles theta crosses or touches itself (neighbours excepted).
void check_no_self_crossing(const Eigen::VectorXd& theta, double h);

}  // namespace fibreflow
