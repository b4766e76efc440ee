// Closed-form 2-D flows (docs/flows.md). All are steady.
#pragma once

#include "fibreflow/flow/flow.hpp"

namespace fibreflow {

/// U = U0 (constant).
class UniformFlow final : public FlowField {
 public:
  explicit UniformFlow(Vec2 velocity) : velocity_(velocity) {}
  Vec2 velocity(const Vec2&, double) const override { return velocity_; }
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  std::string describe() const override;

 private:
  Vec2 velocity_;
};

/// Simple shear U = (G (y - y0), 0), G the shear rate (1/s).
class SimpleShearFlow final : public FlowField {
 public:
  SimpleShearFlow(double shear_rate, double reference_height)
      : shear_rate_(shear_rate), reference_height_(reference_height) {}
  Vec2 velocity(const Vec2& x, double) const override {
    return {shear_rate_ * (x.y() - reference_height_), 0.0};
  }
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  std::string describe() const override;

 private:
  double shear_rate_;
  double reference_height_;
};

/// Planar extension U = (E (x - x0), -E (y - y0)), E the strain rate (1/s).
class PlanarExtensionFlow final : public FlowField {
 public:
  PlanarExtensionFlow(double strain_rate, Vec2 stagnation_point)
      : strain_rate_(strain_rate), stagnation_point_(stagnation_point) {}
  Vec2 velocity(const Vec2& x, double) const override {
    const Vec2 r = x - stagnation_point_;
    return {strain_rate_ * r.x(), -strain_rate_ * r.y()};
  }
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  std::string describe() const override;

 private:
  double strain_rate_;
  Vec2 stagnation_point_;
};

/// Plane Poiseuille flow between walls y = yc -+ h:
/// U = (Umax (1 - ((y - yc)/h)^2), 0) for |y - yc| <= h, zero outside.
class PoiseuilleChannelFlow final : public FlowField {
 public:
  PoiseuilleChannelFlow(double centreline_velocity, double half_height, double centre_height);
  Vec2 velocity(const Vec2& x, double) const override;
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  std::string describe() const override;

 private:
  double centreline_velocity_;
  double half_height_;
  double centre_height_;
};

/// The static-deflection validation flow of docs/model.md 7.1:
/// U = (U* (4 |y - yc| / Lref - 1), 0). Its gradient is discontinuous at
/// y = yc; sample() returns the one-sided value from above there.
class ValidationFlow final : public FlowField {
 public:
  ValidationFlow(double peak_velocity, double centre_height, double reference_length);
  Vec2 velocity(const Vec2& x, double) const override {
    return {slope_ * std::abs(x.y() - centre_height_) - peak_velocity_, 0.0};
  }
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  std::string describe() const override;

 private:
  double peak_velocity_;
  double slope_;  // 4 peak_velocity / reference_length (1/s)
  double centre_height_;
  double reference_length_;
};

/// Any flow seen in a rotated and translated frame: a point x of the new
/// frame is Q x0 + c for x0 in the original's, so
/// U'(x) = Q U(Q^T (x - c)), grad U' = Q grad U Q^T.
class TransformedFlow final : public FlowField {
 public:
  TransformedFlow(FlowPtr original, double rotation, Vec2 translation);
  Vec2 velocity(const Vec2& x, double t) const override;
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void accelerations(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                     Eigen::Matrix2Xd& acceleration) const override;
  bool is_steady() const override { return original_->is_steady(); }
  std::string describe() const override;

 private:
  FlowPtr original_;
  Mat2 rotation_;
  Vec2 translation_;
};

}  // namespace fibreflow
