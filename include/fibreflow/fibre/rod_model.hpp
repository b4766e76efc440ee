// The rod model (a FibreModel, fibre_model.hpp): a planar, inextensible,
// unshearable elastic fibre, exact in geometry (docs/rod-model.md).
//
// The centreline is N straight segments of length h = L/N (N even), segment
// k = 0..N-1 at angle theta_k covering s in [s_k, s_k + h], s_k = -L/2 + k h.
// Generalized coordinates q = (X, Y, theta_0..theta_{N-1}), n = N + 2, with
// (X, Y) the joint at s = 0:
//   R(s) = (X, Y) + sum_j a_j(s) t_j,   t_j = (cos theta_j, sin theta_j),
// a_j(s) the signed length of segment j between 0 and s. Inextensibility
// is exact. Bending energy, joint i between segments i-1 and i:
//   E = sum_i (EI / 2h) (theta_i - theta_{i-1} - Delta_i)^2,
// Delta_i the rest turn there (a kink is a large rest turn at one joint).
// Fluid force: local resistive-force theory on each segment, two Gauss
// points per segment.
//
// The resistance matrix M = J^T D J (J: qdot -> the segments' velocities
// and rates of turn, D block-diagonal) is never formed: M x = b is solved as
// the segments' force balance with the joint forces as Lagrange
// multipliers, a block-tridiagonal system of 2 x 2 blocks: O(N) per solve,
// no allocation. The Jacobian of the residual is analytic, O(N^2).
#pragma once

#include <Eigen/Core>

#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/geometry/rest_shape.hpp"

namespace fibreflow {

struct RodProperties {
  RestShapeSpec rest_shape;        // length L and rest shape
  double diameter = 0.0;           // d (m)
  double bending_stiffness = 0.0;  // EI (N m^2)
  int segments = 32;               // N, even, >= 2
};

class RodModel final : public FibreModel {
 public:
  /// Throws InputError for non-physical properties.
  RodModel(RodProperties properties, ResistanceCoefficients resistance);

  std::string kind() const override { return "rod"; }
  int dof() const override { return segments_ + 2; }
  double length() const override { return length_; }
  double diameter() const override { return properties_.diameter; }
  const ResistanceCoefficients& resistance() const override { return resistance_; }
  /// (L, L, 1, ..., 1).
  Eigen::VectorXd state_scale() const override;
  std::vector<int> orientation_coordinates() const override;
  /// X_m, Y_m, theta_1_rad .. theta_N_rad.
  std::vector<std::string> state_names() const override;
  /// theta_k = theta0_k + phi (the rest angles have mean zero).
  Eigen::VectorXd rest_state(const Eigen::Vector3d& placement) const override;
  /// phi = mean(theta_k - theta0_k).
  Eigen::Vector3d placement(const Eigen::VectorXd& q) const override;
  Eigen::VectorXd placed(const Eigen::VectorXd& q, const Eigen::Vector3d& placement) const override;
  Vec2 point(const Eigen::VectorXd& q, double s) const override;
  std::unique_ptr<PointSampler> make_sampler(const Eigen::VectorXd& arc_lengths) const override;
  Vec2 centroid(const Eigen::VectorXd& q) const override;
  double elastic_energy(const Eigen::VectorXd& q) const override;
  Eigen::VectorXd elastic_force(const Eigen::VectorXd& q) const override;
  std::shared_ptr<const FibreModel> reweighted(
      const ResistanceCoefficients& coefficients) const override;
  /// At each segment's two Gauss points: J_X = (1, 0), J_Y = (0, 1),
  /// J_theta_j = a_j(s) n_j; (dJ/dt) qdot = -sum_j a_j(s) thetadot_j^2 t_j.
  void node_kinematics(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                       NodeKinematics& out) const override;
  Eigen::VectorXd generalized_point_force(const Eigen::VectorXd& q, double s,
                                          const Vec2& P) const override;
  /// The joints' box (the segments are straight).
  Eigen::Vector4d bounding_box(const Eigen::VectorXd& q) const override;
  /// |dX| + the larger of sum h |d theta_k| over either half.
  double displacement_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override;
  /// |dX| and |dY| each plus the joints' turning term above.
  Eigen::Vector2d axis_displacement_bounds(const Eigen::VectorXd& a,
                                           const Eigen::VectorXd& b) const override;
  std::unique_ptr<FibreWorkspace> make_workspace() const override;
  /// The joints s_k = -L/2 + k h, k = 0..N (whatever `count`).
  Eigen::VectorXd contact_samples(int count) const override;
  bool polygonal() const override { return true; }

  int segments() const { return segments_; }
  double segment_length() const { return h_; }
  double bending_stiffness() const { return properties_.bending_stiffness; }
  const RodProperties& properties() const { return properties_; }
  /// theta0_k, mean zero.
  const Eigen::VectorXd& rest_angles() const { return rest_angles_; }
  /// Delta_i = theta0_i - theta0_{i-1} at joints i = 1..N-1 (element i-1).
  const Eigen::VectorXd& rest_turns() const { return rest_turns_; }
  /// The joints R(s_k), k = 0..N, as columns (m).
  void joints(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const;
  /// Segment index and offset from its start for s (the segment whose
  /// closed interval holds s; s = 0 belongs to segment N/2).
  std::pair<int, double> locate(double s) const;

 protected:
  Vec2 rest_tangent(double s) const override;

 private:
  /// The larger of sum h |d theta_k| over either half: how far the joints'
  /// turns move a joint relative to the middle one.
  double turning_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  RodProperties properties_;
  ResistanceCoefficients resistance_;
  double length_;
  int segments_;
  double h_;
  Eigen::VectorXd rest_angles_;  // theta0_k
  Eigen::VectorXd rest_turns_;   // Delta_i = theta0_i - theta0_{i-1}, i = 1..N-1 (index i-1)
};

}  // namespace fibreflow
