#include "fibreflow/dynamics/fibre_dynamics.hpp"

#include <stdexcept>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {

FibreDynamics::FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow)
    : model_(std::move(model)), flow_(std::move(flow)) {
  if (!model_ || !flow_) throw std::invalid_argument("FibreDynamics needs a model and a flow");
  workspace_ = model_->make_workspace();
  rhs_.resize(model_->dof());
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

FibreOdeSystem::FibreOdeSystem(FibreDynamics& dynamics)
    : dynamics_(dynamics),
      scale_(dynamics.model().state_scale()),
      q_(dynamics.model().dof()),
      qdot_(dynamics.model().dof()) {
  inverse_scale_ = scale_.cwiseInverse();
}

void FibreOdeSystem::rhs(const double* y, double t, double* dydt) {
  q_ = Eigen::Map<const Eigen::VectorXd>(y, size()).cwiseProduct(scale_);
  dynamics_.velocity(q_, t, qdot_);
  Eigen::Map<Eigen::VectorXd>(dydt, size()) = qdot_.cwiseQuotient(scale_);
}

bool FibreOdeSystem::jacobian(const double* y, double t, double* dfdy) {
  q_ = Eigen::Map<const Eigen::VectorXd>(y, size()).cwiseProduct(scale_);
  if (!dynamics_.velocity_jacobian(q_, t, jacobian_)) return false;
  // y = q / scale: df_i/dy_j = (dqdot_i/dq_j) scale_j / scale_i.
  const int n = size();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) dfdy[i + n * j] = jacobian_(i, j) * scale_(j) * inverse_scale_(i);
  return true;
}

std::vector<double> FibreOdeSystem::physical_state(const double* y) const {
  std::vector<double> q(y, y + size());
  for (int i = 0; i < size(); ++i) q[i] *= scale_(i);
  return q;
}

std::vector<double> FibreOdeSystem::to_scaled(const Eigen::VectorXd& q) const {
  std::vector<double> y(size());
  for (int i = 0; i < size(); ++i) y[i] = q(i) / scale_(i);
  return y;
}

Eigen::VectorXd FibreOdeSystem::to_physical(const std::vector<double>& y) const {
  return Eigen::Map<const Eigen::VectorXd>(y.data(), size()).cwiseProduct(scale_);
}

}  // namespace fibreflow
