#include "fibreflow/dynamics/fibre_dynamics.hpp"

#include <stdexcept>

#include "fibreflow/base/errors.hpp"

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
void FibreDynamics::solve_one(const double* b, double* x) const {
  const int m = model_->modes();
  const double c = body_.cos_phi, s = body_.sin_phi;
  const double* coupling_inverse = model_->coupling_times_modal_inverse().data();  // 3 x m
  const double* modal_inverse = model_->modal_block_inverse().data();              // m x m
  double r0 = c * b[0] + s * b[1], r1 = -s * b[0] + c * b[1], r2 = b[2];
  for (int i = 0; i < m; ++i) {
    r0 -= coupling_inverse[3 * i] * b[3 + i];
    r1 -= coupling_inverse[3 * i + 1] * b[3 + i];
    r2 -= coupling_inverse[3 * i + 2] * b[3 + i];
  }
  const Eigen::Matrix3d& S = schur_inverse_;
  const double x0 = S(0, 0) * r0 + S(0, 1) * r1 + S(0, 2) * r2;
  const double x1 = S(1, 0) * r0 + S(1, 1) * r1 + S(1, 2) * r2;
  const double x2 = S(2, 0) * r0 + S(2, 1) * r1 + S(2, 2) * r2;
  x[0] = c * x0 - s * x1;
  x[1] = s * x0 + c * x1;
  x[2] = x2;
  for (int i = 0; i < m; ++i)
    x[3 + i] = -(coupling_inverse[3 * i] * x0 + coupling_inverse[3 * i + 1] * x1 +
                 coupling_inverse[3 * i + 2] * x2);
  for (int j = 0; j < m; ++j) {
    const double b_j = b[3 + j];
    const double* column = modal_inverse + static_cast<std::ptrdiff_t>(m) * j;
    for (int i = 0; i < m; ++i) x[3 + i] += column[i] * b_j;
  }
}

void FibreDynamics::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
  x.resize(model_->dof());
  solve_one(b.data(), x.data());
}

// solve() for every column of B.
void FibreDynamics::solve_columns(const Eigen::MatrixXd& b, Eigen::MatrixXd& x) const {
  x.resize(b.rows(), b.cols());
  for (Eigen::Index j = 0; j < b.cols(); ++j) solve_one(b.col(j).data(), x.col(j).data());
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
