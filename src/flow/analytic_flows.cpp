#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/base/errors.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace fibreflow {

void FlowField::velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const {
  out.resize(2, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k) out.col(k) = velocity(points.col(k), t);
}

void FlowField::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                        Eigen::Matrix4Xd& gradient) const {
  velocity.resize(2, points.cols());
  gradient.resize(4, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const FlowSample one = sample(points.col(k), t);
    velocity.col(k) = one.velocity;
    gradient.col(k) = Eigen::Map<const Eigen::Vector4d>(one.gradient.data());
  }
}

void FlowField::accelerations(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                              Eigen::Matrix2Xd& acceleration) const {
  Eigen::Matrix4Xd gradient;
  samples(points, t, velocity, gradient);
  acceleration.resize(2, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k)
    acceleration.col(k) = Eigen::Map<const Mat2>(gradient.col(k).data()) * velocity.col(k);
  if (!is_steady()) {
    // dU/dt by central differences over a step small against any flow's
    // time scale and large against rounding.
    const double dt = 1e-7 * (1.0 + std::abs(t));
    Eigen::Matrix2Xd later, earlier;
    velocities(points, t + dt, later);
    velocities(points, t - dt, earlier);
    acceleration += (later - earlier) / (2.0 * dt);
  }
}

namespace {

// U at each column of `points` with the flow's own velocity(), called
// without virtual dispatch so the loop inlines.
template <class Flow>
void velocities_at(const Flow& flow, const Eigen::Matrix2Xd& points, double t,
                   Eigen::Matrix2Xd& out) {
  out.resize(2, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k)
    out.col(k) = flow.Flow::velocity(points.col(k), t);
}

template <class Flow>
void samples_at(const Flow& flow, const Eigen::Matrix2Xd& points, double t,
                Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient) {
  velocity.resize(2, points.cols());
  gradient.resize(4, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const FlowSample one = flow.Flow::sample(points.col(k), t);
    velocity.col(k) = one.velocity;
    gradient.col(k) = Eigen::Map<const Eigen::Vector4d>(one.gradient.data());
  }
}

}  // namespace

void UniformFlow::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                          Eigen::Matrix4Xd& gradient) const {
  samples_at(*this, points, t, velocity, gradient);
}
void UniformFlow::velocities(const Eigen::Matrix2Xd& points, double t,
                             Eigen::Matrix2Xd& out) const {
  velocities_at(*this, points, t, out);
}
void SimpleShearFlow::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                              Eigen::Matrix4Xd& gradient) const {
  velocities(points, t, velocity);
  gradient.setZero(4, points.cols());
  gradient.row(2).setConstant(shear_rate_);  // G_xy
}
void SimpleShearFlow::velocities(const Eigen::Matrix2Xd& points, double,
                                 Eigen::Matrix2Xd& out) const {
  out.resize(2, points.cols());
  const double* x = points.data();
  double* u = out.data();
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    u[2 * k] = shear_rate_ * (x[2 * k + 1] - reference_height_);
    u[2 * k + 1] = 0.0;
  }
}
void PlanarExtensionFlow::samples(const Eigen::Matrix2Xd& points, double t,
                                  Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient) const {
  samples_at(*this, points, t, velocity, gradient);
}
void PlanarExtensionFlow::velocities(const Eigen::Matrix2Xd& points, double t,
                                     Eigen::Matrix2Xd& out) const {
  velocities_at(*this, points, t, out);
}
void PoiseuilleChannelFlow::samples(const Eigen::Matrix2Xd& points, double t,
                                    Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient) const {
  samples_at(*this, points, t, velocity, gradient);
}
void PoiseuilleChannelFlow::velocities(const Eigen::Matrix2Xd& points, double t,
                                       Eigen::Matrix2Xd& out) const {
  velocities_at(*this, points, t, out);
}
void ValidationFlow::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                             Eigen::Matrix4Xd& gradient) const {
  velocities(points, t, velocity);
  gradient.setZero(4, points.cols());
  for (Eigen::Index k = 0; k < points.cols(); ++k)
    gradient(2, k) = points(1, k) >= centre_height_ ? slope_ : -slope_;  // G_xy
}
void ValidationFlow::velocities(const Eigen::Matrix2Xd& points, double,
                                Eigen::Matrix2Xd& out) const {
  out.resize(2, points.cols());
  const double* x = points.data();
  double* u = out.data();
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    u[2 * k] = slope_ * std::abs(x[2 * k + 1] - centre_height_) - peak_velocity_;
    u[2 * k + 1] = 0.0;
  }
}
void TransformedFlow::velocities(const Eigen::Matrix2Xd& points, double t,
                                 Eigen::Matrix2Xd& out) const {
  const Eigen::Matrix2Xd local = rotation_.transpose() * (points.colwise() - translation_);
  original_->velocities(local, t, out);
  out = rotation_ * out;
}

FlowSample UniformFlow::sample(const Vec2& x, double t) const {
  return {velocity(x, t), Mat2::Zero()};
}
std::string UniformFlow::describe() const {
  return fmt::format("uniform flow U = ({:g}, {:g}) m/s", velocity_.x(), velocity_.y());
}

FlowSample SimpleShearFlow::sample(const Vec2& x, double t) const {
  FlowSample s{velocity(x, t), Mat2::Zero()};
  s.gradient(0, 1) = shear_rate_;
  return s;
}
std::string SimpleShearFlow::describe() const {
  return fmt::format("simple shear U = ({:g} 1/s (y - {:g} m), 0)", shear_rate_, reference_height_);
}

FlowSample PlanarExtensionFlow::sample(const Vec2& x, double t) const {
  FlowSample s{velocity(x, t), Mat2::Zero()};
  s.gradient(0, 0) = strain_rate_;
  s.gradient(1, 1) = -strain_rate_;
  return s;
}
std::string PlanarExtensionFlow::describe() const {
  return fmt::format("planar extension, strain rate {:g} 1/s about ({:g}, {:g}) m", strain_rate_,
                     stagnation_point_.x(), stagnation_point_.y());
}

PoiseuilleChannelFlow::PoiseuilleChannelFlow(double centreline_velocity, double half_height,
                                             double centre_height)
    : centreline_velocity_(centreline_velocity),
      half_height_(half_height),
      centre_height_(centre_height) {
  if (!(half_height > 0.0)) throw InputError("Poiseuille half height must be > 0");
}
Vec2 PoiseuilleChannelFlow::velocity(const Vec2& x, double) const {
  const double eta = (x.y() - centre_height_) / half_height_;
  if (std::abs(eta) >= 1.0) return Vec2::Zero();
  return {centreline_velocity_ * (1.0 - eta * eta), 0.0};
}
FlowSample PoiseuilleChannelFlow::sample(const Vec2& x, double t) const {
  FlowSample s{velocity(x, t), Mat2::Zero()};
  const double eta = (x.y() - centre_height_) / half_height_;
  if (std::abs(eta) < 1.0) s.gradient(0, 1) = -2.0 * centreline_velocity_ * eta / half_height_;
  return s;
}
std::string PoiseuilleChannelFlow::describe() const {
  return fmt::format("plane Poiseuille channel, centreline {:g} m/s, walls at y = {:g} -+ {:g} m",
                     centreline_velocity_, centre_height_, half_height_);
}

ValidationFlow::ValidationFlow(double peak_velocity, double centre_height, double reference_length)
    : peak_velocity_(peak_velocity),
      centre_height_(centre_height),
      reference_length_(reference_length) {
  if (!(reference_length > 0.0)) throw InputError("validation flow reference length must be > 0");
  slope_ = 4.0 * peak_velocity / reference_length;
}
FlowSample ValidationFlow::sample(const Vec2& x, double t) const {
  FlowSample s{velocity(x, t), Mat2::Zero()};
  const double sign = (x.y() >= centre_height_) ? 1.0 : -1.0;
  s.gradient(0, 1) = 4.0 * peak_velocity_ * sign / reference_length_;
  return s;
}
std::string ValidationFlow::describe() const {
  return fmt::format("validation flow U = ({:g} m/s (4|y - {:g} m|/{:g} m - 1), 0)", peak_velocity_,
                     centre_height_, reference_length_);
}

TransformedFlow::TransformedFlow(FlowPtr original, double rotation, Vec2 translation)
    : original_(std::move(original)), translation_(translation) {
  if (!original_) throw std::invalid_argument("TransformedFlow needs a flow");
  const double c = std::cos(rotation);
  const double s = std::sin(rotation);
  rotation_ << c, -s, s, c;
}
Vec2 TransformedFlow::velocity(const Vec2& x, double t) const {
  return rotation_ * original_->velocity(rotation_.transpose() * (x - translation_), t);
}
void TransformedFlow::accelerations(const Eigen::Matrix2Xd& points, double t,
                                    Eigen::Matrix2Xd& velocity,
                                    Eigen::Matrix2Xd& acceleration) const {
  // A rigid, steady change of frame: DU/Dt turns as U does.
  const Eigen::Matrix2Xd local = rotation_.transpose() * (points.colwise() - translation_);
  original_->accelerations(local, t, velocity, acceleration);
  velocity = rotation_ * velocity;
  acceleration = rotation_ * acceleration;
}
FlowSample TransformedFlow::sample(const Vec2& x, double t) const {
  const FlowSample s = original_->sample(rotation_.transpose() * (x - translation_), t);
  return {rotation_ * s.velocity, rotation_ * s.gradient * rotation_.transpose()};
}
std::string TransformedFlow::describe() const {
  return fmt::format("{} (rotated by {:g} rad, translated by ({:g}, {:g}) m)",
                     original_->describe(), std::atan2(rotation_(1, 0), rotation_(0, 0)),
                     translation_.x(), translation_.y());
}

}  // namespace fibreflow
