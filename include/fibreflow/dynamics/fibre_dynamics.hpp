// The fibre's inertialess equations of motion as a first-order system
//   qdot = M(q)^{-1} (F(q, t) - dE/dq + Q_c(q, t))      (docs/model-notes.md)
// ready for any integrator. Holds the scratch storage of one evaluation,
// so each thread of a parallel run owns its own FibreDynamics.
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

class FibreDynamics {
 public:
  FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow);

  const FibreModel& model() const { return *model_; }
  const FlowField& flow() const { return *flow_; }
  void add_force_source(std::shared_ptr<const GeneralizedForceSource> source);
  void set_constraint(std::shared_ptr<const VelocityConstraint> constraint);

  /// qdot at (q, t): the model's workspace assembles and factors M, and
  /// solves M qdot = F - dE/dq + Q. Throws NumericalFailure for a singular
  /// resistance matrix or a non-finite result.
  void velocity(const Eigen::VectorXd& q, double t, Eigen::VectorXd& qdot);

  /// d qdot/dq at (q, t) (n x n) = M^{-1} d/dq [F - M qdot - dE/dq], with
  /// qdot from velocity() (reused when the last call was at the same q and
  /// t). Returns false, leaving `jacobian` untouched, when a constraint or
  /// an extra force source is installed: those are differenced instead.
  bool velocity_jacobian(const Eigen::VectorXd& q, double t, Eigen::MatrixXd& jacobian);

  /// The generalized fluid force F of the last call of velocity() (for
  /// power-balance diagnostics).
  const Eigen::VectorXd& last_fluid_force() const { return workspace_->fluid_force(); }
  Eigen::MatrixXd last_resistance_matrix() const { return workspace_->resistance_matrix(); }

 private:
  std::shared_ptr<const FibreModel> model_;
  FlowPtr flow_;
  std::unique_ptr<FibreWorkspace> workspace_;

  std::vector<std::shared_ptr<const GeneralizedForceSource>> force_sources_;
  std::shared_ptr<const VelocityConstraint> constraint_;
  Eigen::VectorXd rhs_;  // F - dE/dq + Q of the last velocity() call
  // The state of the last velocity() call, whose factorisation is held.
  Eigen::VectorXd last_q_, last_qdot_;
  double last_t_ = 0.0;
  bool have_last_ = false;
  Eigen::MatrixXd residual_jacobian_;  // B, n x n
};

/// FibreDynamics as an OdeSystem in scaled variables y = q / scale with the
/// model's state_scale(): lengths in fibre lengths, angles in radians, so
/// one pair of tolerances fits every component.
class FibreOdeSystem final : public OdeSystem {
 public:
  explicit FibreOdeSystem(FibreDynamics& dynamics);
  int size() const override { return static_cast<int>(scale_.size()); }
  void rhs(const double* y, double t, double* dydt) override;
  bool jacobian(const double* y, double t, double* dfdy) override;
  bool is_autonomous() const override { return dynamics_.flow().is_steady(); }
  const FibreModel& model() const { return dynamics_.model(); }
  std::vector<double> physical_state(const double* y) const override;

  std::vector<double> to_scaled(const Eigen::VectorXd& q) const;
  Eigen::VectorXd to_physical(const std::vector<double>& y) const;

 private:
  FibreDynamics& dynamics_;
  Eigen::VectorXd scale_, inverse_scale_;
  Eigen::VectorXd q_, qdot_;
  Eigen::MatrixXd jacobian_;
};

}  // namespace fibreflow
