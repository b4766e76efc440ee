// The modal arc model (a FibreModel, fibre_model.hpp): the curved flexible
// fibre of the thesis, small deflections of a circular arc: kinematics, resistive fluid force,
// elastic energy and the inertialess equations of motion (docs/model.md sections 1-5, derivation
// notes in docs/model-notes.md).
//
// Generalized coordinates q = (X, Y, phi, eta_1..eta_m), n = 3 + m:
// midpoint (X, Y) of the undeflected arc (m), its rotation phi (rad), and
// the amplitudes eta_i (m) of the radial deflection
//   u(s) = sum_i eta_i sin(i pi (s + L/2) / L).
// A point of the fibre is R(s) = (X, Y) + Rot(phi) [rho(s) + u(s) nu(s)].
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/flow/flow.hpp"
#include "fibreflow/geometry/rest_shape.hpp"

namespace fibreflow {

struct FibreProperties {
  CircularArc rest_shape;          // length L (m) and curvature kappa (1/m)
  double diameter = 0.0;           // d (m)
  double bending_stiffness = 0.0;  // EI (N m^2)
  int modes = 0;                   // m >= 0 deflection modes (0: rigid)
};

/// Rigid placement (X, Y, phi) from the thesis's centre-of-curvature form
/// R = R0 + (r + u)(cos(alpha + theta), sin(alpha + theta)), alpha in [0, alpha0]:
/// X = R0 + r (cos(theta + alpha0/2), sin(theta + alpha0/2)), phi = theta + alpha0/2 + pi/2.
/// Throws InputError for a straight fibre (no centre of curvature).
Eigen::Vector3d placement_from_centre_of_curvature(const CircularArc& shape, const Vec2& centre,
                                                   double theta);

/// Scratch storage for one assembly; one per thread of evaluation.
struct AssemblyWorkspace {
  Eigen::VectorXd deflection;   // u(s_k), N
  Eigen::Matrix2Xd points;      // R(s_k), 2 x N
  Eigen::Matrix2Xd velocities;  // U(R(s_k), t), 2 x N
  LookupHints hints;            // where the flow found the nodes last time
  // For residual_jacobian:
  Eigen::VectorXd deflection_rate;  // udot(s_k), N
  Eigen::Matrix4Xd gradients;       // grad U(R(s_k), t), 4 x N
  Eigen::MatrixXd node_data;        // N x 8: arm, U and grad U at unit stride
  Eigen::MatrixXd node_terms;       // N x 7: per-node weights of the modal blocks
};

/// The equations of motion M qdot = F - G q in the body frame (rotated by
/// -phi: x_body = T^T x with T = diag(Rot(phi), 1, I)), where the coupling
/// and modal blocks of M are constant (FibreModel::coupling_body,
/// modal_block) and only the rigid block and F change with q.
struct BodyFrameSystem {
  double cos_phi = 1.0;
  double sin_phi = 0.0;
  Eigen::Matrix3d rigid = Eigen::Matrix3d::Zero();  // rigid block of M_body
  Eigen::VectorXd force;                            // F_body, n
};

/// Composite Gauss-Legendre rule along the fibre (docs/numerics.md).
struct QuadratureSpec {
  int points = 32;  // total number of nodes, a multiple of `panels`
  int panels = 2;   // equal panels; 2 puts a panel boundary at the midpoint
};

class ModalArcModel final : public FibreModel {
 public:
  /// Throws InputError for non-physical properties.
  ModalArcModel(FibreProperties properties, ResistanceCoefficients resistance,
                QuadratureSpec quadrature);

  /// Default rule for m modes: 2 panels (split at the midpoint) with
  /// max(32, 4 m + 16) points in all (docs/convergence.md shows the
  /// deflection converged there).
  static QuadratureSpec default_quadrature(int modes);

  /// The constructor's checks alone, without building the model's tables
  /// (a case reader validates with it): throws InputError as
  /// the constructor would, among them when the quadrature cannot resolve
  /// the modes (their Gram matrix on the nodes is not positive definite).
  static void check(const FibreProperties& properties, const ResistanceCoefficients& resistance,
                    QuadratureSpec quadrature);
  /// The rest shape's fitness for the dynamics, which the case reader
  /// checks: with modes, an arc within about 0.1 deg of a semicircle is
  /// refused (its first mode has no restoring force). The model itself
  /// can still be made (its geometry holds).
  static void check_rest_shape(const FibreProperties& properties);
  /// The same for an arc of `angle` (rad) with `modes` modes.
  static void check_arc_angle(double angle, int modes);

  // ---- FibreModel ------------------------------------------------------
  std::string kind() const override { return "modal"; }
  int dof() const override { return 3 + properties_.modes; }
  double length() const override { return properties_.rest_shape.length(); }
  double diameter() const override { return properties_.diameter; }
  const ResistanceCoefficients& resistance() const override { return resistance_; }
  /// (L, L, 1, L, ..., L).
  Eigen::VectorXd state_scale() const override;
  std::vector<int> orientation_coordinates() const override;
  /// X_m, Y_m, phi_rad, eta_1_m, ..., eta_m_m.
  std::vector<std::string> state_names() const override;
  Eigen::VectorXd rest_state(const Eigen::Vector3d& placement) const override;
  /// The fibre placed at (X, Y, phi) and deflected by the modal
  /// amplitudes eta_1..eta_m (m); throws InputError for another count.
  Eigen::VectorXd state(const Eigen::Vector3d& placement,
                        const std::vector<double>& amplitudes) const;
  Eigen::Vector3d placement(const Eigen::VectorXd& q) const override { return q.head<3>(); }
  Eigen::VectorXd placed(const Eigen::VectorXd& q, const Eigen::Vector3d& placement) const override;
  std::unique_ptr<PointSampler> make_sampler(const Eigen::VectorXd& arc_lengths) const override;
  /// The rest box of the arc rotated into place and widened by sum |eta_i|
  /// (>= |u| everywhere).
  Eigen::Vector4d bounding_box(const Eigen::VectorXd& q) const override;
  /// |dX| + |dphi| (max |rho| + sum |eta|) + sum |d eta|.
  double displacement_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override;
  /// |dX| and |dY| each plus the turn's and the modes' terms above.
  Eigen::Vector2d axis_displacement_bounds(const Eigen::VectorXd& a,
                                           const Eigen::VectorXd& b) const override;
  std::unique_ptr<FibreWorkspace> make_workspace() const override;

  int modes() const { return properties_.modes; }
  int quadrature_points() const { return static_cast<int>(weights_.size()); }
  const QuadratureSpec& quadrature() const { return quadrature_; }
  const FibreProperties& properties() const { return properties_; }
  /// K_i = EI (L/2) ((i pi / L)^2 - kappa^2)^2 (N/m), size m.
  const Eigen::VectorXd& modal_stiffness() const { return modal_stiffness_; }

  // ---- configuration geometry -------------------------------------------
  /// sin(i pi (s + L/2) / L), i = 1..m.
  Eigen::VectorXd mode_shapes(double s) const;
  /// u(s) = sum_i eta_i sin(i pi (s + L/2)/L) (m).
  double deflection(const Eigen::VectorXd& q, double s) const override;
  /// R(s) (m).
  Vec2 point(const Eigen::VectorXd& q, double s) const override;
  /// Unit normal n(s) = Rot(phi) nu(s) of the undeflected arc.
  Vec2 normal(const Eigen::VectorXd& q, double s) const;
  /// Length-weighted centroid (1/L) int R ds (m).
  Vec2 centroid(const Eigen::VectorXd& q) const override;
  /// V = (1/2) sum_i K_i eta_i^2 (J).
  double elastic_energy(const Eigen::VectorXd& q) const override;
  /// Generalized force of a point force P (N) applied at s: Q_i = J_i(s).P.
  Eigen::VectorXd generalized_point_force(const Eigen::VectorXd& q, double s,
                                          const Vec2& P) const override;

  // ---- equations of motion ----------------------------------------------
  /// Resistance matrix M(q) (n x n, symmetric positive definite) and
  /// generalized fluid force F(q, t) (n), docs/model.md section 5.
  void assemble(const Eigen::VectorXd& q, double t, const FlowField& flow,
                AssemblyWorkspace& workspace, Eigen::MatrixXd& resistance_matrix,
                Eigen::VectorXd& fluid_force) const;
  /// The same in the body frame: what FibreDynamics solves.
  void assemble_body(const Eigen::VectorXd& q, double t, const FlowField& flow,
                     AssemblyWorkspace& workspace, BodyFrameSystem& system) const;
  /// M (world frame) from its body-frame rigid block at angle phi.
  Eigen::MatrixXd resistance_matrix(const BodyFrameSystem& system) const;
  /// Constant pieces of M_body: the coupling C (3 x m), C D^{-1} (3 x m)
  /// and C D^{-1} C^T (3 x 3), with D the modal block.
  const Eigen::Matrix3Xd& coupling_body() const { return coupling_body_; }
  const Eigen::Matrix3Xd& coupling_times_modal_inverse() const { return coupling_times_inverse_; }
  const Eigen::Matrix3d& schur_offset() const { return schur_offset_; }
  /// B = d/dq [F(q, t) - M(q) qdot - G q] at fixed qdot (n x n): with the
  /// equations of motion M qdot = F - G q, the Jacobian of the velocity is
  /// d qdot/dq = M^{-1} B. Needs grad U of the flow (FlowField::samples);
  /// derivation in docs/model-notes.md.
  void residual_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                         const FlowField& flow, AssemblyWorkspace& workspace,
                         Eigen::MatrixXd& B) const;
  /// Inverse of the constant modal block k_n int sin_i sin_j ds (m x m,
  /// symmetric positive definite), factored once at construction.
  const Eigen::MatrixXd& modal_block_inverse() const { return modal_block_inverse_; }
  /// Elastic generalized force G q (n): zero for the rigid coordinates.
  Eigen::VectorXd elastic_force(const Eigen::VectorXd& q) const override;

  // ---- inertia ----------------------------------------------------------
  std::shared_ptr<const FibreModel> reweighted(
      const ResistanceCoefficients& coefficients) const override;
  /// At the Gauss nodes: J_X = (1, 0), J_Y = (0, 1), J_phi = perp(R - X),
  /// J_eta_i = sin_i n; (dJ/dt) qdot = -phidot^2 (R - X) + 2 phidot udot perp(n).
  void node_kinematics(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                       NodeKinematics& out) const override;

 protected:
  Vec2 rest_tangent(double s) const override { return properties_.rest_shape.tangent(s); }

 private:
  FibreProperties properties_;
  ResistanceCoefficients resistance_;
  QuadratureSpec quadrature_;
  Eigen::VectorXd modal_stiffness_;
  // Quadrature tables on the rest shape (body frame), N nodes.
  Eigen::VectorXd nodes_;
  Eigen::VectorXd weights_;
  Eigen::Matrix2Xd rest_positions_;  // rho(s_k)
  Eigen::Matrix2Xd rest_tangents_;   // tau(s_k)
  Eigen::Matrix2Xd rest_normals_;    // nu(s_k)
  Eigen::MatrixXd basis_;            // sin(i pi (s_k + L/2)/L), m x N
  Eigen::MatrixXd modal_block_;      // k_n int sin_i sin_j ds, m x m (constant)
  Eigen::MatrixXd modal_block_inverse_;
  // The assembly in the body frame (docs/model-notes.md#body-frame-assembly):
  // the rows a = J.n are constant there and b = J.t depends on u only
  // through b_phi = perp(rho).tau + sigma u, sigma = perp(nu).tau, so M is
  // a quadratic polynomial in eta with these constant coefficients.
  Eigen::MatrixXd shapes_by_node_;           // basis_ transposed, N x m
  Eigen::VectorXd rest_x_, rest_y_;          // rho(s_k) components, N
  Eigen::VectorXd normal_x_, normal_y_;      // nu(s_k)
  Eigen::VectorXd tangent_x_, tangent_y_;    // tau(s_k)
  Eigen::VectorXd normal_weights_;           // k_n w_k
  Eigen::VectorXd tangential_weights_;       // k_t w_k
  Eigen::VectorXd normal_arm_;               // k_n w_k perp(rho).nu (the a_phi load weight)
  Eigen::VectorXd tangential_arm_;           // k_t w_k perp(rho).tau
  Eigen::VectorXd tangential_sigma_;         // k_t w_k sigma_k
  Eigen::VectorXd frame_sign_;               // sigma_k = perp(nu).tau = +-1
  Eigen::VectorXd frame_sign_weights_;       // sigma_k (k_n - k_t) w_k
  Eigen::Matrix3d rigid_block_0_;            // M_rigid at eta = 0, body frame
  Eigen::Matrix3Xd rigid_linear_;            // sum_k k_t w sigma S_i b0_k, 3 x m
  Eigen::MatrixXd rigid_quadratic_;          // sum_k k_t w sigma^2 S_i S_j, m x m
  Eigen::Matrix3Xd coupling_body_;           // sum_k k_n w a_k S_i, 3 x m (constant)
  Eigen::Matrix3Xd coupling_times_inverse_;  // C D^{-1}
  Eigen::Matrix3d schur_offset_;             // C D^{-1} C^T
  // The rest arc's bounding box (x0, x1, y0, y1) and its largest |rho|.
  Eigen::Vector4d rest_box_ = Eigen::Vector4d::Zero();
  double rest_reach_ = 0.0;
};

}  // namespace fibreflow
