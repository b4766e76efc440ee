// What the dynamics, contact, screening and output code need of a fibre
// model, whichever it is (docs/architecture.md#fibre-models):
//
//  - ModalArcModel (modal_arc_model.hpp): a circular arc with small radial
//    deflections in sine modes, q = (X, Y, phi, eta_1..eta_m);
//  - RodModel (rod_model.hpp): a geometrically exact inextensible rod of N
//    straight segments, any rest shape, q = (X, Y, theta_1..theta_N).
//
// In both, (X, Y) is the point at arc length s = 0 (the middle of the fibre
// along its length) of the rest shape's placement, s runs over [-L/2, L/2],
// and the equations of motion are M(q) qdot = F(q, t) - dE/dq + Q with M the
// resistance matrix of local resistive-force theory, F the generalized
// fluid force, E the bending energy and Q any further generalized force
// (contact). A model is immutable and shared between threads; each thread
// evaluates through its own FibreWorkspace.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "fibreflow/flow/flow.hpp"

namespace fibreflow {

/// The fibre models ([fibre] model): the modal arc model (small deflection
/// of a circular arc) and the rod model (exact, any rest shape).
enum class FibreModelKind { modal, rod };
inline constexpr std::array<EnumName<FibreModelKind>, 2> fibre_model_names{
    {{FibreModelKind::modal, "modal"}, {FibreModelKind::rod, "rod"}}};
inline std::string to_string(FibreModelKind kind) {
  return name_of(fibre_model_names, kind);
}

/// Resistance coefficients of local resistive-force theory (N s/m^2):
/// force per length f = k_n (U_n - V_n) n + k_t (U_t - V_t) t.
struct ResistanceCoefficients {
  double normal = 0.0;      // k_n
  double tangential = 0.0;  // k_t
};

/// Cox (1970), first order in eps = 1/ln(2L/d): k_n = 4 pi mu eps, k_t = 2 pi mu eps.
ResistanceCoefficients cox_coefficients(double viscosity, double length, double diameter);
/// Local slender-body theory (Keller-Rubinow form):
/// k_n = 4 pi mu / (ln(2L/d) + 1/2), k_t = 2 pi mu / (ln(2L/d) - 1/2).
ResistanceCoefficients local_sbt_coefficients(double viscosity, double length, double diameter);

/// What every model requires of its material: EI, d, k_n and k_t finite
/// and positive. Throws InputError naming the first that is not.
void require_fibre_material(double bending_stiffness, double diameter,
                            const ResistanceCoefficients& resistance);

/// Scratch storage and the factorised equations of one state, for one
/// thread. assemble() first; the other calls refer to its state.
class FibreWorkspace {
 public:
  virtual ~FibreWorkspace() = default;
  /// Assembles M(q), F(q, t) and dE/dq at q and factors M. Throws
  /// NumericalFailure when M is not positive definite.
  virtual void assemble(const Eigen::VectorXd& q, double t, const FlowField& flow) = 0;
  /// Generalized fluid force F (N, N m for angles), n.
  virtual const Eigen::VectorXd& fluid_force() const = 0;
  /// Generalized elastic force dE/dq, n.
  virtual const Eigen::VectorXd& elastic_force() const = 0;
  /// x = M^{-1} b (n each; b and x may not alias).
  virtual void solve(const double* b, double* x) const = 0;
  /// B = d/dq [F(q, t) - M(q) qdot - dE/dq] at fixed qdot (n x n), at the
  /// assembled q and t: the velocity's Jacobian is M^{-1} B. Needs grad U
  /// (FlowField::samples).
  virtual void residual_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                                 const FlowField& flow, Eigen::MatrixXd& B) = 0;
  /// M at the assembled state (n x n), for diagnostics and tests.
  virtual Eigen::MatrixXd resistance_matrix() const = 0;
};

/// The motion of the fibre at the nodes of its drag quadrature, for the
/// full (inertial) equations of motion (docs/model.md 5; docs/inertia.md):
/// int f(s) ds is sum_g weights(g) f(s_g) with the same nodes, weights
/// and directions the model's M and F use, so that sum_g w_g J_g^T
/// K_g (U_g - J_g qdot) is exactly F - M qdot.
struct NodeKinematics {
  Eigen::VectorXd weights;      // w_g (m), G
  Eigen::Matrix2Xd points;      // R(s_g) (m), 2 x G
  Eigen::Matrix2Xd tangents;    // t(s_g), the drag's unit tangent, 2 x G
  Eigen::MatrixXd jacobian;     // J(s_g) = dR/dq: rows 2g and 2g + 1, 2G x n
  Eigen::Matrix2Xd convective;  // (dJ/dt) qdot at s_g: R's acceleration when qddot = 0 (m/s^2)
};

/// The fibre's points at fixed arc lengths, with whatever the model can
/// tabulate once (contact and screening evaluate many points per step).
class PointSampler {
 public:
  virtual ~PointSampler() = default;
  /// R(s_k) as the columns of `out` (m).
  virtual void points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const = 0;
};

/// Beyond this max |deflection| / L the modal model's small-deflection
/// premise fails (its drag directions and arc length are those of the
/// undeflected arc; docs/rod-model.md shows the difference growing like the
/// square of the deflection, 4.5 % of the deflection at 0.09 L): runs warn
/// and name the rod model.
inline constexpr double small_deflection_limit = 0.1;

/// The warning for a modal run past small_deflection_limit.
std::string small_deflection_warning(double deflection_over_length, double time);

class FibreModel {
 public:
  virtual ~FibreModel() = default;

  /// "modal" or "rod" (the case file's [fibre] model).
  virtual std::string kind() const = 0;
  virtual int dof() const = 0;
  virtual double length() const = 0;
  virtual double diameter() const = 0;
  virtual const ResistanceCoefficients& resistance() const = 0;
  /// The size of each coordinate for the integrator's tolerances: L for
  /// lengths, 1 for angles.
  virtual Eigen::VectorXd state_scale() const = 0;
  /// The coordinates that are the whole fibre's orientation alone, in
  /// increasing order. An angle has no natural zero (turning the frame, or
  /// a turn of 2 pi, changes it), so the integrator's relative tolerance
  /// is taken of one radian for them, not of their value
  /// (docs/numerics.md#the-scaled-state). Default: none, every coordinate
  /// weighed against its own value.
  virtual std::vector<int> orientation_coordinates() const { return {}; }
  /// Column names of the state's components with their units.
  virtual std::vector<std::string> state_names() const = 0;

  // ---- placement ------------------------------------------------------
  /// The undeflected fibre placed at (X, Y, phi): its point s = 0 at
  /// (X, Y), the rest shape rotated by phi from its body frame (for an arc:
  /// tangent at s = 0 along +x, centre of curvature on +y).
  virtual Eigen::VectorXd rest_state(const Eigen::Vector3d& placement) const = 0;
  /// (X, Y, phi) of a state: the placement whose rest_state it deflects.
  virtual Eigen::Vector3d placement(const Eigen::VectorXd& q) const = 0;
  /// q moved rigidly to `placement`, its deflection kept.
  virtual Eigen::VectorXd placed(const Eigen::VectorXd& q,
                                 const Eigen::Vector3d& placement) const = 0;

  // ---- geometry -------------------------------------------------------
  /// R(s) (m), s in [-L/2, L/2].
  virtual Vec2 point(const Eigen::VectorXd& q, double s) const = 0;
  virtual std::unique_ptr<PointSampler> make_sampler(const Eigen::VectorXd& arc_lengths) const = 0;
  /// Length-weighted centroid (1/L) int R ds (m).
  virtual Vec2 centroid(const Eigen::VectorXd& q) const = 0;
  /// Deflection at s: the displacement of R(s) from the rest shape laid on
  /// the same chord (the ends' midpoint and direction), along the rest
  /// shape's normal nu (away from its centre of curvature). For the modal
  /// model this is its u(s).
  virtual double deflection(const Eigen::VectorXd& q, double s) const;
  double midpoint_deflection(const Eigen::VectorXd& q) const { return deflection(q, 0.0); }
  /// Direction of R(L/2) - R(-L/2) (rad, in (-pi, pi]).
  double chord_angle(const Eigen::VectorXd& q) const;
  /// Bending energy E (J).
  virtual double elastic_energy(const Eigen::VectorXd& q) const = 0;
  /// Its gradient dE/dq (n).
  virtual Eigen::VectorXd elastic_force(const Eigen::VectorXd& q) const = 0;
  /// Generalized force of a point force P (N) applied at s: Q = J(s)^T P.
  virtual Eigen::VectorXd generalized_point_force(const Eigen::VectorXd& q, double s,
                                                  const Vec2& P) const = 0;
  /// max |deflection(s)| / L over `samples` points: how far the fibre has
  /// left small deflection (the modal model's premise).
  double deflection_over_length(const Eigen::VectorXd& q, int samples = 33) const;

  /// Arc lengths where wall contact is looked for: `count` equally spaced
  /// points on a smooth centreline (contacts are the gap's local minima
  /// among them), or every joint of a polygonal one (a polygon touches a
  /// straight wall at its joints).
  virtual Eigen::VectorXd contact_samples(int count) const {
    return Eigen::VectorXd::LinSpaced(count, -0.5 * length(), 0.5 * length());
  }
  /// True when the centreline is straight between contact_samples().
  virtual bool polygonal() const { return false; }

  // ---- bounds for the contact watch -----------------------------------
  /// A box (x0, x1, y0, y1) holding the whole centreline.
  virtual Eigen::Vector4d bounding_box(const Eigen::VectorXd& q) const = 0;
  /// An upper bound on max_s |R(s; b) - R(s; a)| (m).
  virtual double displacement_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const = 0;
  /// Upper bounds on max_s |x(s; b) - x(s; a)| and max_s |y(s; b) - y(s; a)|
  /// (m), each at most displacement_bound: a fibre carried along a wall
  /// moves fast along it and slowly toward it. They depend on `a` only
  /// through |a - b|, component by component, and grow with it (the watch
  /// passes an `a` made of the largest such distances over a step). The
  /// default is displacement_bound for both.
  virtual Eigen::Vector2d axis_displacement_bounds(const Eigen::VectorXd& a,
                                                   const Eigen::VectorXd& b) const {
    const double d = displacement_bound(a, b);
    return {d, d};
  }

  virtual std::unique_ptr<FibreWorkspace> make_workspace() const = 0;

  // ---- inertia (docs/inertia.md) --------------------------------------
  /// The same fibre with other coefficients of the local law. Its
  /// resistance matrix int [c_n (J.n)(J.n) + c_t (J.t)(J.t)] ds with c_n,
  /// c_t the mass per length that normal and tangential motion see is the
  /// mass matrix A of the full equations, solved as fast as M.
  virtual std::shared_ptr<const FibreModel> reweighted(
      const ResistanceCoefficients& coefficients) const = 0;
  /// The fibre's motion at the drag quadrature's nodes at (q, qdot).
  virtual void node_kinematics(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                               NodeKinematics& out) const = 0;

 protected:
  /// R(s) of the rest shape in its body frame (rest_state of (0, 0, 0)).
  Vec2 rest_point(double s) const { return point(rest_state(Eigen::Vector3d::Zero()), s); }
  /// Unit tangent dR/ds of the rest shape in its body frame.
  virtual Vec2 rest_tangent(double s) const = 0;
};

/// A model's points at fixed arc lengths (a thin, copyable handle on the
/// model's PointSampler).
class FibreSamples {
 public:
  FibreSamples(const FibreModel& model, Eigen::VectorXd arc_lengths);
  /// `count` points equally spaced from -L/2 to L/2.
  FibreSamples(const FibreModel& model, int count);
  const Eigen::VectorXd& arc_lengths() const { return arc_lengths_; }
  Eigen::Index size() const { return arc_lengths_.size(); }
  void points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const { sampler_->points(q, out); }

 private:
  Eigen::VectorXd arc_lengths_;
  std::shared_ptr<const PointSampler> sampler_;
};

}  // namespace fibreflow
