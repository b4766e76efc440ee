// The fibre's equations of motion as a first-order system ready for any
// integrator. Inertialess (the default, docs/model-notes.md):
//   qdot = M(q)^{-1} (F(q, t) - dE/dq + Q_c(q, t));
// with the fibre's mass (docs/inertia.md), the state is (q, qdot) and
//   A(q) qddot = F - M qdot - dE/dq + Q_c + Q_U - c(q, qdot),
// A the mass matrix (fibre and the fluid's added mass), Q_U the force of
// the undisturbed flow's acceleration and c the centripetal and Coriolis
// terms. Holds the scratch storage of one evaluation, so
// each thread of a parallel run owns its own FibreDynamics.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/flow/flow.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow {

/// A source of generalized forces Q (n) beyond fluid and elasticity:
/// contact point forces Q_c = sum_c J(s_c)^T P_c, body forces, ...
class GeneralizedForceSource {
 public:
  virtual ~GeneralizedForceSource() = default;
  /// Adds this source's generalized force at (q, t) to Q.
  virtual void add_to(const FibreModel& model, const Eigen::VectorXd& q, double t,
                      Eigen::VectorXd& Q) const = 0;
};

/// A unilateral constraint on the velocity (wall contact): given the
/// unconstrained qdot and a solver of M x = b at the current state, it
/// adds the constraint forces' response, qdot += M^{-1} sum_c g_c^T lambda_c.
class VelocityConstraint {
 public:
  virtual ~VelocityConstraint() = default;
  virtual void apply(const FibreModel& model, const Eigen::VectorXd& q,
                     const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>& solve,
                     Eigen::VectorXd& qdot) const = 0;
};

/// The fibre's mass and the fluid's inertia (docs/inertia.md). A zero
/// mass per length is the inertialess limit.
struct FibreInertia {
  double mass_per_length = 0.0;            // lambda = rho_fibre A (kg/m)
  double displaced_mass_per_length = 0.0;  // rho_fluid A (kg/m): the undisturbed flow's
                                           // force rho_fluid A DU/Dt on the fibre's volume
  double added_mass_per_length = 0.0;      // lambda_a = C_a rho_fluid A, normal motion only (kg/m)
  /// Continued contact: the time over which an approaching contact's
  /// normal velocity is removed (a perfectly inelastic impact, regularised);
  /// 0 picks a hundredth of the normal relaxation time.
  double impact_time = 0.0;

  bool active() const { return mass_per_length > 0.0; }
  /// Mass per length seen by motion along the fibre's normal: lambda + lambda_a.
  double normal_mass() const { return mass_per_length + added_mass_per_length; }
  /// tau_n = (lambda + lambda_a) / k_n: how fast a normal slip decays (s).
  double normal_relaxation_time(const ResistanceCoefficients& k) const {
    return normal_mass() / k.normal;
  }
  /// tau_t = lambda / k_t (s).
  double tangential_relaxation_time(const ResistanceCoefficients& k) const {
    return mass_per_length / k.tangential;
  }
  /// The impact time in use (s).
  double contact_time(const ResistanceCoefficients& k) const {
    return impact_time > 0.0 ? impact_time : 0.01 * normal_relaxation_time(k);
  }
};

class FibreDynamics {
 public:
  FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow);

  const FibreModel& model() const { return *model_; }
  const FlowField& flow() const { return *flow_; }
  FlowPtr flow_pointer() const { return flow_; }

  /// Gives the fibre mass (an inactive `inertia` takes it away). Throws
  /// InputError for a negative or non-finite mass.
  void set_inertia(const FibreInertia& inertia);
  const FibreInertia& inertia() const { return inertia_; }
  bool inertial() const { return inertia_.active(); }

  void add_force_source(std::shared_ptr<const GeneralizedForceSource> source);
  void set_constraint(std::shared_ptr<const VelocityConstraint> constraint);
  /// Whether a velocity constraint (a wall contact) is installed.
  bool constrained() const { return constraint_ != nullptr; }

  /// qdot at (q, t): the model's workspace assembles and factors M, and
  /// solves M qdot = F - dE/dq + Q. Throws NumericalFailure for a singular
  /// resistance matrix or a non-finite result.
  void velocity(const Eigen::VectorXd& q, double t, Eigen::VectorXd& qdot);

  /// d qdot/dq at (q, t) (n x n) = M^{-1} d/dq [F - M qdot - dE/dq], with
  /// qdot from velocity() (reused when the last call was at the same q and
  /// t). Returns false, leaving `jacobian` untouched, when a constraint or
  /// an extra force source is installed: those are differenced instead.
  bool velocity_jacobian(const Eigen::VectorXd& q, double t, Eigen::MatrixXd& jacobian);

  /// qddot at (q, qdot, t), inertial runs only (throws std::logic_error
  /// otherwise). A contact constraint removes an approaching contact's
  /// normal velocity over the impact time t_c: with w = qdot + t_c qddot,
  /// qddot += (P(w) - w) / t_c, P the projection onto the admissible
  /// velocities in the metric of A (a perfectly inelastic impact,
  /// regularised; docs/inertia.md).
  void acceleration(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                    Eigen::VectorXd& qddot);
  /// The Jacobian of qddot(q, qdot, t) (inertial runs), n x n each:
  ///   d qddot / d qdot = -A^{-1} M(q),  d qddot / dq = A^{-1} B(q, qdot),
  /// M the resistance matrix and B = d/dq [F - M qdot - dE/dq] at fixed
  /// qdot (FibreWorkspace::residual_jacobian): the drag and the bending
  /// stiffness, which make the equations stiff (rates k / lambda and the
  /// bending modes' frequencies), exactly. Left out: the q-dependence of A
  /// and the derivatives of the convective and fluid-acceleration terms,
  /// of relative size tau_n |qdot| / L; the step's error control accounts
  /// for them (docs/inertia.md#numerics). Returns false, leaving both
  /// untouched, when a constraint or an extra force source is installed.
  bool acceleration_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                             Eigen::MatrixXd& by_q, Eigen::MatrixXd& by_qdot);
  /// The fibre's own kinetic energy T = (1/2) int lambda |V|^2 ds (J).
  double kinetic_energy(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot);
  /// (1/L) int V ds (m/s).
  Vec2 centroid_velocity(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot);
  /// Power of the fluid's forces on the fibre at (q, qdot, qddot, t) (W):
  /// the drag int V.K(U - V) ds and, with inertia, the flow's acceleration
  /// and added-mass forces int V.[rho_f A DU/Dt + lambda_a n n^T (DU/Dt - R'')] ds.
  /// With the fibre's own T: d(T + E)/dt = fluid power (+ contact power).
  double fluid_power(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                     const Eigen::VectorXd& qddot, double t);
  /// The generalized velocity of a rigid motion: centroid velocity
  /// `velocity`, rate of turn `spin` (rad/s), projected in the metric of
  /// the mass (exact, since both models move rigidly).
  Eigen::VectorXd rigid_velocity(const Eigen::VectorXd& q, const Vec2& velocity, double spin);

  /// The generalized fluid force F of the last call of velocity() (for
  /// power-balance diagnostics; inertialess runs).
  const Eigen::VectorXd& last_fluid_force() const { return workspace_->fluid_force(); }
  Eigen::MatrixXd last_resistance_matrix() const { return workspace_->resistance_matrix(); }

 private:
  std::shared_ptr<const FibreModel> model_;
  FlowPtr flow_;
  std::unique_ptr<FibreWorkspace> workspace_;

  std::vector<std::shared_ptr<const GeneralizedForceSource>> force_sources_;
  std::shared_ptr<const VelocityConstraint> constraint_;
  FibreInertia inertia_;
  // With inertia: the model reweighted by the mass per length (its
  // resistance matrix is A), its workspace, and scratch.
  std::shared_ptr<const FibreModel> mass_model_;
  std::unique_ptr<FibreWorkspace> mass_workspace_;
  NodeKinematics nodes_;
  Eigen::Matrix2Xd node_velocity_, node_acceleration_;
  Eigen::VectorXd predicted_, projected_;
  void assemble_mass(const Eigen::VectorXd& q, double t);
  /// The fluid's acceleration DU/Dt at nodes_.points into node_acceleration_
  /// (U into node_velocity_).
  void flow_at_nodes(double t, bool with_acceleration);
  Eigen::VectorXd rhs_;  // F - dE/dq + Q of the last velocity() call
  // The state of the last velocity() call, whose factorisation is held.
  Eigen::VectorXd last_q_, last_qdot_;
  double last_t_ = 0.0;
  bool have_last_ = false;
  Eigen::MatrixXd residual_jacobian_;  // B, n x n
};

/// FibreDynamics as an OdeSystem in scaled variables y = q / scale with the
/// model's state_scale(): lengths in fibre lengths, angles in radians, so
/// one pair of tolerances fits every component. With inertia y = (q /
/// scale, qdot tau_n / scale), velocities in fibre lengths per normal
/// relaxation time tau_n (an error of 1 in them moves the fibre about 1
/// scale unit before it relaxes).
class FibreOdeSystem final : public OdeSystem {
 public:
  /// Give the dynamics its inertia first: the state's size follows it.
  explicit FibreOdeSystem(FibreDynamics& dynamics);
  int size() const override { return static_cast<int>(scale_.size()); }
  /// n, the model's coordinates (size() is 2n with inertia).
  int dof() const { return dof_; }
  bool inertial() const { return size() > dof_; }
  void rhs(const double* y, double t, double* dydt) override;
  bool jacobian(const double* y, double t, double* dfdy) override;
  /// With inertia the Jacobian leaves out the non-stiff inertial terms
  /// (FibreDynamics::acceleration_jacobian).
  bool jacobian_is_exact() const override { return !inertial(); }
  bool is_autonomous() const override { return dynamics_.flow().is_steady(); }
  const FibreModel& model() const { return dynamics_.model(); }
  std::vector<double> physical_state(const double* y) const override;
  /// 1 (a radian) for the model's orientation coordinates, 0 for the
  /// rest and for the velocities of an inertial state.
  std::vector<double> tolerance_magnitudes() const override;

  /// The scaled state of configuration q (inertialess), or of q moving at
  /// qdot (with inertia: qdot must then be given).
  std::vector<double> to_scaled(const Eigen::VectorXd& q,
                                const Eigen::VectorXd& qdot = Eigen::VectorXd()) const;
  /// The scaled state of q0 settled in the flow frozen at t, as the
  /// fibre would be that had been carried by the flow (inertial runs;
  /// docs/inertia.md#the-start): its shape's fast modes relaxed by one
  /// backward-Euler step of the massless equations over tau_n / 10, then
  /// three of tau_n / 20 of the equations with mass (each damps an
  /// oscillation of omega by about 1 / (omega tau_n / 20)), the placement
  /// q0's after each. Without it an inertial rod's bending modes, lightly
  /// damped (omega tau_n up to about 1000 at 32 segments), ring from the
  /// start for many tau_n. Also measures the fastest mode's quality
  /// (has_stiff_oscillations). Throws NumericalFailure if it cannot.
  std::vector<double> settled_state(const Eigen::VectorXd& q0, double t);
  /// Measures omega tau_n of the fastest bending mode at (q, t) from the
  /// massless equations' fastest relaxation rate (settled_state does it
  /// too) and returns it; 0 without inertia.
  double measure_fastest_mode(const Eigen::VectorXd& q, double t);
  /// The last measured omega tau_n of the fastest bending mode (0 before).
  double fastest_mode_quality() const { return fastest_mode_quality_; }
  /// Bending modes with omega tau_n above 100: lightly damped stiff
  /// oscillations (OdeSystem::has_stiff_oscillations), declared only
  /// without a wall constraint: with one (the continued rule) a contact's
  /// projection over t_c adds fast damped rates, on which BDF of orders
  /// 3-5 is stable and more accurate (the heavy rod sliding on the slot's
  /// wall: 39,935 steps at orders 1-5 against 139,885 at 1-2).
  bool has_stiff_oscillations() const override {
    return fastest_mode_quality_ > 100.0 && !dynamics_.constrained();
  }
  /// The configuration q of a scaled state.
  Eigen::VectorXd to_physical(const std::vector<double>& y) const;
  /// The same into `q` (resized if need be).
  void to_physical(const std::vector<double>& y, Eigen::VectorXd& q) const;
  /// Its generalized velocity qdot (with inertia; empty otherwise).
  Eigen::VectorXd velocity_of(const std::vector<double>& y) const;
  FibreDynamics& dynamics() const { return dynamics_; }

 private:
  FibreDynamics& dynamics_;
  int dof_;
  Eigen::VectorXd scale_, inverse_scale_;
  Eigen::VectorXd q_, qdot_, qddot_;
  Eigen::MatrixXd jacobian_;           // d qdot/dq, or with inertia d qddot/dq
  Eigen::MatrixXd velocity_jacobian_;  // with inertia: d qddot/d qdot
  double fastest_mode_quality_ = 0.0;
  double t_frozen_ = 0.0;  // settled_state's and measure_fastest_mode's time
  /// d f/dy of the massless equations in y = q / scale at t_frozen_
  /// (f = f(y) given): analytic, or differenced where a constraint is on.
  void massless_jacobian(const Eigen::VectorXd& y, const Eigen::VectorXd& f, Eigen::MatrixXd& J);
  /// The massless equations f(y) in y = q / scale, at t_frozen_.
  void massless_velocity(const Eigen::VectorXd& y, Eigen::VectorXd& f);
};

}  // namespace fibreflow
