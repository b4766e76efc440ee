#include "fibreflow/fibre_dynamics.hpp"

#include <stdexcept>

#include "fibreflow/errors.hpp"

namespace fibreflow {

FibreDynamics::FibreDynamics(std::shared_ptr<const FibreModel> model, FlowPtr flow)
    : model_(std::move(model)), flow_(std::move(flow)) {
  if (!model_ || !flow_) throw std::invalid_argument("FibreDynamics needs a model and a flow");
  fluid_force_.resize(model_->dof());
  rhs_.resize(model_->dof());
}

void FibreDynamics::add_force_source(std::shared_ptr<const GeneralizedForceSource> source) {
  if (source) force_sources_.push_back(std::move(source));
}

void FibreDynamics::velocity(const Eigen::VectorXd& q, double t, Eigen::VectorXd& qdot) {
  ++evaluations_;
  model_->assemble_body(q, t, *flow_, workspace_, body_);
  const double c = body_.cos_phi, s = body_.sin_phi;
  const int m = model_->modes();
  fluid_force_ = body_.force;
  fluid_force_(0) = c * body_.force(0) - s * body_.force(1);
  fluid_force_(1) = s * body_.force(0) + c * body_.force(1);
  rhs_ = fluid_force_;
  const Eigen::VectorXd& stiffness = model_->modal_stiffness();
  for (int i = 0; i < m; ++i) rhs_(3 + i) -= stiffness(i) * q(3 + i);
  for (const auto& source : force_sources_) source->add_to(*model_, q, t, rhs_);

  // S = R - C D^{-1} C^T is symmetric; it is positive definite exactly
  // when its leading minors are (Sylvester), and then its 3 x 3 inverse by
  // cofactors is as accurate as a Cholesky solve at this size and cheaper.
  const Eigen::Matrix3d schur = body_.rigid - model_->schur_offset();
  const double minor2 = schur(0, 0) * schur(1, 1) - schur(0, 1) * schur(1, 0);
  const double determinant = schur.determinant();
  if (!(schur(0, 0) > 0.0 && minor2 > 0.0 && determinant > 0.0))
    throw NumericalFailure("resistance matrix is not positive definite (singular)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  schur_inverse_ = schur.inverse();
  solve(rhs_, qdot);
  if (constraint_) {
    constraint_->apply(
        *model_, q, [this](const Eigen::VectorXd& b, Eigen::VectorXd& x) { solve(b, x); }, qdot);
  }
  if (!qdot.allFinite())
    throw NumericalFailure("non-finite velocity (check the flow field at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  last_q_ = q;
  last_qdot_ = qdot;
  last_t_ = t;
  have_last_ = true;
}

Eigen::MatrixXd FibreDynamics::last_resistance_matrix() const {
  return model_->resistance_matrix(body_);
}

bool FibreDynamics::velocity_jacobian(const Eigen::VectorXd& q, double t,
                                      Eigen::MatrixXd& jacobian) {
  if (constraint_ || !force_sources_.empty()) return false;
  if (!(have_last_ && t == last_t_ && q == last_q_)) {
    Eigen::VectorXd qdot(q.size());
    velocity(q, t, qdot);
  }
  model_->residual_jacobian(q, last_qdot_, t, *flow_, workspace_, residual_jacobian_);
  solve_columns(residual_jacobian_, jacobian);
  if (!jacobian.allFinite())
    throw NumericalFailure("non-finite Jacobian (check the flow field's gradient at the fibre)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  return true;
}

// x = M^{-1} b = T M_body^{-1} T^T b with M_body = [R C; C^T D]:
//   S x_r = b_r - C D^{-1} b_m,  x_m = D^{-1} b_m - (C D^{-1})^T x_r,
// S = R - C D^{-1} C^T factored by velocity(), C D^{-1} and D^{-1} constant.
void FibreDynamics::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
  const int m = model_->modes();
  const double c = body_.cos_phi, s = body_.sin_phi;
  const Eigen::Matrix3Xd& coupling_inverse = model_->coupling_times_modal_inverse();
  const Eigen::MatrixXd& modal_inverse = model_->modal_block_inverse();
  Eigen::Vector3d rigid_rhs(c * b(0) + s * b(1), -s * b(0) + c * b(1), b(2));
  for (int i = 0; i < m; ++i) rigid_rhs -= coupling_inverse.col(i) * b(3 + i);
  const Eigen::Vector3d rigid = schur_inverse_ * rigid_rhs;
  x.resize(model_->dof());
  x(0) = c * rigid(0) - s * rigid(1);
  x(1) = s * rigid(0) + c * rigid(1);
  x(2) = rigid(2);
  for (int i = 0; i < m; ++i) {
    double sum = -coupling_inverse.col(i).dot(rigid);
    for (int j = 0; j < m; ++j) sum += modal_inverse(i, j) * b(3 + j);
    x(3 + i) = sum;
  }
}

// solve() for every column of B at once.
void FibreDynamics::solve_columns(const Eigen::MatrixXd& b, Eigen::MatrixXd& x) const {
  const int m = model_->modes();
  const Eigen::Index columns = b.cols();
  const double c = body_.cos_phi, s = body_.sin_phi;
  const Eigen::Matrix3Xd& coupling_inverse = model_->coupling_times_modal_inverse();
  Eigen::Matrix3Xd rigid_rhs(3, columns);
  rigid_rhs.row(0) = c * b.row(0) + s * b.row(1);
  rigid_rhs.row(1) = -s * b.row(0) + c * b.row(1);
  rigid_rhs.row(2) = b.row(2);
  // Small products: coefficient-wise (lazyProduct), not a blocked GEMM.
  if (m > 0) rigid_rhs.noalias() -= coupling_inverse.lazyProduct(b.bottomRows(m));
  const Eigen::Matrix3Xd rigid = schur_inverse_.lazyProduct(rigid_rhs);
  x.resize(model_->dof(), columns);
  x.row(0) = c * rigid.row(0) - s * rigid.row(1);
  x.row(1) = s * rigid.row(0) + c * rigid.row(1);
  x.row(2) = rigid.row(2);
  if (m > 0) {
    x.bottomRows(m).noalias() = model_->modal_block_inverse().lazyProduct(b.bottomRows(m));
    x.bottomRows(m).noalias() -= coupling_inverse.transpose().lazyProduct(rigid);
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

bool FibreOdeSystem::jacobian(const double* y, double t, double* dfdy) {
  q_ = Eigen::Map<const Eigen::VectorXd>(y, size()).cwiseProduct(scale_);
  if (!dynamics_.velocity_jacobian(q_, t, jacobian_)) return false;
  // y = q / scale: df_i/dy_j = (dqdot_i/dq_j) scale_j / scale_i.
  const int n = size();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) dfdy[i + n * j] = jacobian_(i, j) * scale_(j) / scale_(i);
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
