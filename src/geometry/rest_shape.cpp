#include "fibreflow/geometry/rest_shape.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fibreflow {

CircularArc::CircularArc(double length, double curvature) : length_(length), curvature_(curvature) {
  if (!(length > 0.0) || !std::isfinite(length))
    throw std::invalid_argument("arc length must be positive and finite");
  if (!(curvature >= 0.0) || !(curvature * length <= std::numbers::pi * (1.0 + 1e-12)))
    throw std::invalid_argument("arc angle kappa L must lie in [0, pi]");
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
