#include "fibreflow/dynamics/fibre_dynamics.hpp"

#include <cmath>
#include <stdexcept>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/analytic_flows.hpp"

namespace fibreflow {

FibreDynamics::FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow)
    : model_(std::move(model)), flow_(std::move(flow)) {
  if (!model_ || !flow_) throw std::invalid_argument("FibreDynamics needs a model and a flow");
  workspace_ = model_->make_workspace();
  rhs_.resize(model_->dof());
}

void FibreDynamics::set_inertia(const FibreInertia& inertia) {
  for (const double value : {inertia.mass_per_length, inertia.displaced_mass_per_length,
                             inertia.added_mass_per_length, inertia.impact_time})
    if (!(value >= 0.0) || !std::isfinite(value))
      throw InputError("fibre inertia: masses and the impact time must be >= 0");
  inertia_ = inertia;
  if (!inertia_.active()) {
    mass_model_.reset();
    mass_workspace_.reset();
    return;
  }
  mass_model_ = model_->reweighted({inertia_.normal_mass(), inertia_.mass_per_length});
  mass_workspace_ = mass_model_->make_workspace();
}

void FibreDynamics::assemble_mass(const Eigen::VectorXd& q, double t) {
  // The mass model's "flow" is still: only its matrix A is wanted.
  static const UniformFlow still(Vec2::Zero());
  mass_workspace_->assemble(q, t, still);
}

void FibreDynamics::flow_at_nodes(double t, bool with_acceleration) {
  if (with_acceleration) {
    flow_->accelerations(nodes_.points, t, node_velocity_, node_acceleration_);
  } else {
    flow_->velocities(nodes_.points, t, node_velocity_);
  }
}

// Each element of the fibre: lambda R'' = f_drag + f_U + f_a + internal
// forces, with the undisturbed flow's force f_U = rho_f A DU/Dt on the
// fibre's volume and the added mass's f_a = lambda_a n n^T (DU/Dt - R'')
// (Maxey and Riley's equation, section by section, with the added mass of
// a cylinder's normal motion; docs/inertia.md#equations). With R'' = J qddot
// + (dJ/dt) qdot and Lambda = lambda I + lambda_a n n^T, virtual work gives
//   A qddot = sum_g w_g J^T [K (U - V) + (rho_f A + lambda_a n n^T) DU/Dt
//             - Lambda (dJ/dt) qdot] - dE/dq + Q.
void FibreDynamics::acceleration(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                                 Eigen::VectorXd& qddot) {
  if (!inertial()) throw std::logic_error("FibreDynamics::acceleration needs inertia");
  model_->node_kinematics(q, qdot, nodes_);
  const double lambda = inertia_.mass_per_length, added = inertia_.added_mass_per_length;
  const double displaced = inertia_.displaced_mass_per_length;
  const bool fluid_inertia = displaced > 0.0 || added > 0.0;
  flow_at_nodes(t, fluid_inertia);
  const ResistanceCoefficients& k = model_->resistance();
  const Eigen::Index G = nodes_.points.cols();
  rhs_ = -model_->elastic_force(q);
  for (Eigen::Index g = 0; g < G; ++g) {
    const auto J = nodes_.jacobian.middleRows<2>(2 * g);
    const Vec2 tangent = nodes_.tangents.col(g);
    const Vec2 normal(-tangent.y(), tangent.x());
    const Vec2 slip = node_velocity_.col(g) - J * qdot;
    Vec2 f = k.normal * normal.dot(slip) * normal + k.tangential * tangent.dot(slip) * tangent;
    const Vec2 convective = nodes_.convective.col(g);
    f -= lambda * convective + added * normal.dot(convective) * normal;
    if (fluid_inertia) {
      const Vec2 DU = node_acceleration_.col(g);
      f += displaced * DU + added * normal.dot(DU) * normal;
    }
    rhs_.noalias() += nodes_.weights(g) * (J.transpose() * f);
  }
  for (const auto& source : force_sources_) source->add_to(*model_, q, t, rhs_);
  assemble_mass(q, t);
  qddot.resize(model_->dof());
  mass_workspace_->solve(rhs_.data(), qddot.data());
  if (constraint_) {
    // The velocity the free motion would reach within the impact time,
    // projected onto the admissible ones: the contact force removes the
    // excess over t_c, an approaching contact's normal velocity at impact
    // and the free acceleration's push into a wall alike.
    const double t_c = inertia_.contact_time(k);
    predicted_ = qdot + t_c * qddot;
    projected_ = predicted_;
    constraint_->apply(
        *model_, q,
        [this](const Eigen::VectorXd& b, Eigen::VectorXd& x) {
          x.resize(b.size());
          mass_workspace_->solve(b.data(), x.data());
        },
        projected_);
    qddot += (projected_ - predicted_) / t_c;
  }
  if (!qddot.allFinite())
    throw NumericalFailure("non-finite acceleration (check the flow field at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
}

double FibreDynamics::kinetic_energy(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) {
  model_->node_kinematics(q, qdot, nodes_);
  double sum = 0.0;
  for (Eigen::Index g = 0; g < nodes_.points.cols(); ++g)
    sum += nodes_.weights(g) * (nodes_.jacobian.middleRows<2>(2 * g) * qdot).squaredNorm();
  return 0.5 * inertia_.mass_per_length * sum;
}

Vec2 FibreDynamics::centroid_velocity(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) {
  model_->node_kinematics(q, qdot, nodes_);
  Vec2 sum = Vec2::Zero();
  for (Eigen::Index g = 0; g < nodes_.points.cols(); ++g)
    sum += nodes_.weights(g) * (nodes_.jacobian.middleRows<2>(2 * g) * qdot);
  return sum / model_->length();
}

double FibreDynamics::fluid_power(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                                  const Eigen::VectorXd& qddot, double t) {
  model_->node_kinematics(q, qdot, nodes_);
  const bool fluid_inertia = inertial() && (inertia_.displaced_mass_per_length > 0.0 ||
                                            inertia_.added_mass_per_length > 0.0);
  flow_at_nodes(t, fluid_inertia);
  const ResistanceCoefficients& k = model_->resistance();
  double power = 0.0;
  for (Eigen::Index g = 0; g < nodes_.points.cols(); ++g) {
    const auto J = nodes_.jacobian.middleRows<2>(2 * g);
    const Vec2 V = J * qdot;
    const Vec2 tangent = nodes_.tangents.col(g);
    const Vec2 normal(-tangent.y(), tangent.x());
    const Vec2 slip = node_velocity_.col(g) - V;
    Vec2 f = k.normal * normal.dot(slip) * normal + k.tangential * tangent.dot(slip) * tangent;
    if (fluid_inertia) {
      const Vec2 DU = node_acceleration_.col(g);
      const Vec2 acceleration = J * qddot + nodes_.convective.col(g);
      f += inertia_.displaced_mass_per_length * DU +
           inertia_.added_mass_per_length * normal.dot(DU - acceleration) * normal;
    }
    power += nodes_.weights(g) * f.dot(V);
  }
  return power;
}

Eigen::VectorXd FibreDynamics::rigid_velocity(const Eigen::VectorXd& q, const Vec2& velocity,
                                              double spin) {
  if (!inertial()) throw std::logic_error("FibreDynamics::rigid_velocity needs inertia");
  // b = int J^T Lambda w ds for the rigid field w(s) = velocity + spin
  // perp(R(s) - centroid); qdot = A^{-1} b reproduces w exactly when some
  // qdot does (both models move rigidly).
  const Vec2 centre = model_->centroid(q);
  model_->node_kinematics(q, Eigen::VectorXd::Zero(model_->dof()), nodes_);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(model_->dof());
  for (Eigen::Index g = 0; g < nodes_.points.cols(); ++g) {
    const Vec2 arm = nodes_.points.col(g) - centre;
    const Vec2 w = velocity + spin * Vec2(-arm.y(), arm.x());
    const Vec2 tangent = nodes_.tangents.col(g);
    const Vec2 normal(-tangent.y(), tangent.x());
    const Vec2 f =
        inertia_.mass_per_length * w + inertia_.added_mass_per_length * normal.dot(w) * normal;
    b.noalias() += nodes_.weights(g) * (nodes_.jacobian.middleRows<2>(2 * g).transpose() * f);
  }
  assemble_mass(q, 0.0);
  Eigen::VectorXd qdot(model_->dof());
  mass_workspace_->solve(b.data(), qdot.data());
  return qdot;
}

void FibreDynamics::add_force_source(std::shared_ptr<const GeneralizedForceSource> source) {
  if (source) force_sources_.push_back(std::move(source));
}

void FibreDynamics::set_constraint(std::shared_ptr<const VelocityConstraint> constraint) {
  constraint_ = std::move(constraint);
}

void FibreDynamics::velocity(const Eigen::VectorXd& q, double t, Eigen::VectorXd& qdot) {
  workspace_->assemble(q, t, *flow_);
  rhs_ = workspace_->fluid_force() - workspace_->elastic_force();
  for (const auto& source : force_sources_) source->add_to(*model_, q, t, rhs_);
  qdot.resize(model_->dof());
  workspace_->solve(rhs_.data(), qdot.data());
  if (constraint_) {
    constraint_->apply(
        *model_, q,
        [this](const Eigen::VectorXd& b, Eigen::VectorXd& x) {
          x.resize(b.size());
          workspace_->solve(b.data(), x.data());
        },
        qdot);
  }
  if (!qdot.allFinite())
    throw NumericalFailure("non-finite velocity (check the flow field at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  last_q_ = q;
  last_qdot_ = qdot;
  last_t_ = t;
  have_last_ = true;
}

bool FibreDynamics::velocity_jacobian(const Eigen::VectorXd& q, double t,
                                      Eigen::MatrixXd& jacobian) {
  if (constraint_ || !force_sources_.empty()) return false;
  if (!(have_last_ && t == last_t_ && q == last_q_)) {
    Eigen::VectorXd qdot(q.size());
    velocity(q, t, qdot);
  }
  workspace_->residual_jacobian(q, last_qdot_, t, *flow_, residual_jacobian_);
  jacobian.resize(residual_jacobian_.rows(), residual_jacobian_.cols());
  for (Eigen::Index j = 0; j < residual_jacobian_.cols(); ++j)
    workspace_->solve(residual_jacobian_.col(j).data(), jacobian.col(j).data());
  if (!jacobian.allFinite())
    throw NumericalFailure("non-finite Jacobian (check the flow field's gradient at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  return true;
}

bool FibreDynamics::acceleration_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                                          double t, Eigen::MatrixXd& by_q,
                                          Eigen::MatrixXd& by_qdot) {
  if (!inertial()) throw std::logic_error("FibreDynamics::acceleration_jacobian needs inertia");
  if (constraint_ || !force_sources_.empty()) return false;
  workspace_->assemble(q, t, *flow_);
  have_last_ = false;  // the workspace now holds this state, not velocity()'s
  workspace_->residual_jacobian(q, qdot, t, *flow_, residual_jacobian_);
  const Eigen::MatrixXd resistance = workspace_->resistance_matrix();
  assemble_mass(q, t);
  const Eigen::Index n = q.size();
  by_q.resize(n, n);
  by_qdot.resize(n, n);
  Eigen::VectorXd column(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    mass_workspace_->solve(residual_jacobian_.col(j).data(), by_q.col(j).data());
    column = -resistance.col(j);
    mass_workspace_->solve(column.data(), by_qdot.col(j).data());
  }
  if (!by_q.allFinite() || !by_qdot.allFinite())
    throw NumericalFailure("non-finite Jacobian (check the flow field's gradient at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  return true;
}

FibreOdeSystem::FibreOdeSystem(FibreDynamics& dynamics)
    : dynamics_(dynamics),
      dof_(dynamics.model().dof()),
      q_(dynamics.model().dof()),
      qdot_(dynamics.model().dof()) {
  const Eigen::VectorXd scale = dynamics.model().state_scale();
  if (dynamics.inertial()) {
    const double tau = dynamics.inertia().normal_relaxation_time(dynamics.model().resistance());
    scale_.resize(2 * dof_);
    scale_ << scale, scale / tau;
  } else {
    scale_ = scale;
  }
  inverse_scale_ = scale_.cwiseInverse();
}

void FibreOdeSystem::rhs(const double* y, double t, double* dydt) {
  if (dynamics_.inertial() != inertial())
    throw std::logic_error("FibreOdeSystem: the dynamics' inertia changed after it was made");
  q_ = Eigen::Map<const Eigen::VectorXd>(y, dof_).cwiseProduct(scale_.head(dof_));
  if (!inertial()) {
    dynamics_.velocity(q_, t, qdot_);
    Eigen::Map<Eigen::VectorXd>(dydt, dof_) = qdot_.cwiseQuotient(scale_);
    return;
  }
  qdot_ = Eigen::Map<const Eigen::VectorXd>(y + dof_, dof_).cwiseProduct(scale_.tail(dof_));
  dynamics_.acceleration(q_, qdot_, t, qddot_);
  Eigen::Map<Eigen::VectorXd>(dydt, dof_) = qdot_.cwiseQuotient(scale_.head(dof_));
  Eigen::Map<Eigen::VectorXd>(dydt + dof_, dof_) = qddot_.cwiseQuotient(scale_.tail(dof_));
}

bool FibreOdeSystem::jacobian(const double* y, double t, double* dfdy) {
  if (inertial()) {
    const int n = dof_, N = size();
    q_ = Eigen::Map<const Eigen::VectorXd>(y, n).cwiseProduct(scale_.head(n));
    qdot_ = Eigen::Map<const Eigen::VectorXd>(y + n, n).cwiseProduct(scale_.tail(n));
    if (!dynamics_.acceleration_jacobian(q_, qdot_, t, jacobian_, velocity_jacobian_)) return false;
    // f = (qdot, qddot) in y: df_i/dy_j = (df_i/dx_j) scale_j / scale_i.
    std::fill(dfdy, dfdy + static_cast<std::ptrdiff_t>(N) * N, 0.0);
    for (int j = 0; j < n; ++j) {
      dfdy[j + N * (n + j)] = scale_(n + j) * inverse_scale_(j);
      for (int i = 0; i < n; ++i) {
        dfdy[(n + i) + N * j] = jacobian_(i, j) * scale_(j) * inverse_scale_(n + i);
        dfdy[(n + i) + N * (n + j)] =
            velocity_jacobian_(i, j) * scale_(n + j) * inverse_scale_(n + i);
      }
    }
    return true;
  }
  q_ = Eigen::Map<const Eigen::VectorXd>(y, size()).cwiseProduct(scale_);
  if (!dynamics_.velocity_jacobian(q_, t, jacobian_)) return false;
  // y = q / scale: df_i/dy_j = (dqdot_i/dq_j) scale_j / scale_i.
  const int n = size();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) dfdy[i + n * j] = jacobian_(i, j) * scale_(j) * inverse_scale_(i);
  return true;
}

std::vector<double> FibreOdeSystem::physical_state(const double* y) const {
  // The configuration q (state_names()), with or without inertia.
  std::vector<double> q(y, y + dof_);
  for (int i = 0; i < dof_; ++i) q[i] *= scale_(i);
  return q;
}

std::vector<double> FibreOdeSystem::to_scaled(const Eigen::VectorXd& q,
                                              const Eigen::VectorXd& qdot) const {
  if (q.size() != dof_ || (inertial() && qdot.size() != dof_))
    throw std::invalid_argument("FibreOdeSystem::to_scaled: the state has the wrong size");
  std::vector<double> y(size());
  for (int i = 0; i < dof_; ++i) y[i] = q(i) / scale_(i);
  if (inertial())
    for (int i = 0; i < dof_; ++i) y[dof_ + i] = qdot(i) / scale_(dof_ + i);
  return y;
}

Eigen::VectorXd FibreOdeSystem::to_physical(const std::vector<double>& y) const {
  return Eigen::Map<const Eigen::VectorXd>(y.data(), dof_).cwiseProduct(scale_.head(dof_));
}

Eigen::VectorXd FibreOdeSystem::velocity_of(const std::vector<double>& y) const {
  if (!inertial()) return {};
  return Eigen::Map<const Eigen::VectorXd>(y.data() + dof_, dof_).cwiseProduct(scale_.tail(dof_));
}

}  // namespace fibreflow
