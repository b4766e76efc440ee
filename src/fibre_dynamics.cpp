#include "fibreflow/fibre_dynamics.hpp"

#include <stdexcept>

#include "fibreflow/errors.hpp"

namespace fibreflow {

FibreDynamics::FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow)
    : model_(std::move(model)), flow_(std::move(flow)) {
  if (!model_ || !flow_) throw std::invalid_argument("FibreDynamics needs a model and a flow");
  resistance_matrix_.resize(model_->dof(), model_->dof());
  fluid_force_.resize(model_->dof());
  rhs_.resize(model_->dof());
}

void FibreDynamics::add_force_source(std::shared_ptr<const GeneralizedForceSource> source) {
  if (source) force_sources_.push_back(std::move(source));
}

void FibreDynamics::velocity(const Eigen::VectorXd& q, double t, Eigen::VectorXd& qdot) {
  ++evaluations_;
  model_->assemble(q, t, *flow_, workspace_, resistance_matrix_, fluid_force_);
  rhs_ = fluid_force_;
  const Eigen::VectorXd& stiffness = model_->modal_stiffness();
  const int m = model_->modes();
  if (m > 0) rhs_.tail(m) -= stiffness.cwiseProduct(q.tail(m));
  for (const auto& source : force_sources_) source->add_to(*model_, q, t, rhs_);

  Eigen::Matrix3d schur = resistance_matrix_.topLeftCorner<3, 3>();
  if (m > 0) {
    const auto coupling = resistance_matrix_.topRightCorner(3, m);
    coupling_times_inverse_.noalias() = coupling * model_->modal_block_inverse();
    schur.noalias() -= coupling_times_inverse_ * coupling.transpose();
  }
  cholesky_.compute(schur);
  if (cholesky_.info() != Eigen::Success)
    throw NumericalFailure("resistance matrix is not positive definite (singular)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  solve(rhs_, qdot);
  if (constraint_) {
    constraint_->apply(
        *model_, q, [this](const Eigen::VectorXd& b, Eigen::VectorXd& x) { solve(b, x); }, qdot);
  }
  if (!qdot.allFinite())
    throw NumericalFailure("non-finite velocity (check the flow field at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
}

void FibreDynamics::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
  const int m = model_->modes();
  Eigen::Vector3d rigid_rhs = b.head<3>();
  if (m > 0) rigid_rhs.noalias() -= coupling_times_inverse_ * b.tail(m);
  x.resize(model_->dof());
  x.head<3>() = cholesky_.solve(rigid_rhs);
  if (m > 0) {
    modal_rhs_ = b.tail(m);
    modal_rhs_.noalias() -= resistance_matrix_.topRightCorner(3, m).transpose() * x.head<3>();
    x.tail(m).noalias() = model_->modal_block_inverse() * modal_rhs_;
  }
}

void FibreDynamics::set_constraint(std::shared_ptr<const VelocityConstraint> constraint) {
  constraint_ = std::move(constraint);
}

FibreOdeSystem::FibreOdeSystem(FibreDynamics& dynamics)
    : dynamics_(dynamics),
      scale_(Eigen::VectorXd::Constant(dynamics.model().dof(), dynamics.model().length())),
      q_(dynamics.model().dof()),
      qdot_(dynamics.model().dof()) {
  scale_(2) = 1.0;
}

void FibreOdeSystem::rhs(const double* y, double t, double* dydt) {
  q_ = Eigen::Map<const Eigen::VectorXd>(y, size()).cwiseProduct(scale_);
  dynamics_.velocity(q_, t, qdot_);
  Eigen::Map<Eigen::VectorXd>(dydt, size()) = qdot_.cwiseQuotient(scale_);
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
