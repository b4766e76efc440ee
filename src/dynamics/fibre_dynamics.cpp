#include "fibreflow/dynamics/fibre_dynamics.hpp"

#include <Eigen/LU>
#include <algorithm>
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

std::vector<double> FibreOdeSystem::tolerance_magnitudes() const {
  std::vector<double> magnitudes(static_cast<std::size_t>(size()), 0.0);
  for (int k : dynamics_.model().orientation_coordinates())
    magnitudes.at(static_cast<std::size_t>(k)) = 1.0;
  return magnitudes;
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

namespace {

/// Solves g(x) = x - x0 - h f(x) = 0 by Newton's method from x0, with
/// `jacobian(x, J)` giving df/dx (exact or not: the iteration is stopped
/// when the step is below `tolerance` in the max norm, after at most 12
/// iterations). One backward-Euler step of x' = f(x).
template <class F, class Jacobian>
Eigen::VectorXd backward_euler(const Eigen::VectorXd& x0, double h, F&& f, Jacobian&& jacobian,
                               double tolerance) {
  const Eigen::Index n = x0.size();
  Eigen::VectorXd x = x0, fx(n);
  Eigen::MatrixXd J(n, n);
  for (int iteration = 0; iteration < 12; ++iteration) {
    f(x, fx);
    if (iteration % 4 == 0) {
      jacobian(x, fx, J);
      J = Eigen::MatrixXd::Identity(n, n) - h * J;
    }
    const Eigen::VectorXd step = J.partialPivLu().solve(x - x0 - h * fx);
    x -= step;
    if (!step.allFinite()) break;
    if (step.lpNorm<Eigen::Infinity>() < tolerance) break;
  }
  return x;
}

/// Forward differences of f at x (f(x) = fx given), steps of sqrt(eps)
/// max(|x_j|, 1): x is scaled to O(1).
template <class F>
void differenced(const Eigen::VectorXd& x, const Eigen::VectorXd& fx, F&& f, Eigen::MatrixXd& J) {
  const Eigen::Index n = x.size();
  Eigen::VectorXd shifted = x, f_shifted(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double d = 1.4901161193847656e-08 * std::max(std::abs(x(j)), 1.0);
    shifted(j) = x(j) + d;
    f(shifted, f_shifted);
    J.col(j) = (f_shifted - fx) / d;
    shifted(j) = x(j);
  }
}

/// The spectral radius of J, by 40 power iterations from a vector that
/// alternates in sign (rich in the fastest modes of a chain of segments).
double spectral_radius(const Eigen::MatrixXd& J) {
  Eigen::VectorXd v(J.cols());
  for (Eigen::Index i = 0; i < v.size(); ++i)
    v(i) = (i % 2 == 0 ? 1.0 : -1.0) + 1e-3 * static_cast<double>(i);
  double radius = 0.0;
  for (int k = 0; k < 40; ++k) {
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) break;
    v /= norm;
    Eigen::VectorXd w = J * v;
    w = J * w;  // J^2: real eigenvalues of either sign converge alike
    radius = std::sqrt(w.norm());
    v = w;
  }
  return radius;
}

}  // namespace

void FibreOdeSystem::massless_jacobian(const Eigen::VectorXd& y, const Eigen::VectorXd& f,
                                       Eigen::MatrixXd& J) {
  const int n = dof_;
  const Eigen::VectorXd scale = scale_.head(n);
  q_ = y.cwiseProduct(scale);
  if (dynamics_.velocity_jacobian(q_, t_frozen_, jacobian_)) {
    J = scale.cwiseInverse().asDiagonal() * jacobian_ * scale.asDiagonal();
    return;
  }
  J.resize(n, n);
  differenced(
      y, f, [&](const Eigen::VectorXd& x, Eigen::VectorXd& fx) { massless_velocity(x, fx); }, J);
}

void FibreOdeSystem::massless_velocity(const Eigen::VectorXd& y, Eigen::VectorXd& f) {
  const Eigen::VectorXd scale = scale_.head(dof_);
  q_ = y.cwiseProduct(scale);
  dynamics_.velocity(q_, t_frozen_, qdot_);
  f = qdot_.cwiseQuotient(scale);
}

double FibreOdeSystem::measure_fastest_mode(const Eigen::VectorXd& q, double t) {
  if (!inertial()) return 0.0;
  const double tau = dynamics_.inertia().normal_relaxation_time(dynamics_.model().resistance());
  const Eigen::VectorXd scale = scale_.head(dof_);
  t_frozen_ = t;
  Eigen::VectorXd f(dof_);
  dynamics_.velocity(q, t, f);
  Eigen::MatrixXd J;
  massless_jacobian(q.cwiseQuotient(scale), f.cwiseQuotient(scale), J);
  // A massless relaxation rate r is, with the mass, an oscillation of
  // omega = sqrt(r / tau_n) damped at about 1 / (2 tau_n): its quality
  // omega tau_n = sqrt(r tau_n).
  fastest_mode_quality_ = std::sqrt(spectral_radius(J) * tau);
  return fastest_mode_quality_;
}

std::vector<double> FibreOdeSystem::settled_state(const Eigen::VectorXd& q0, double t) {
  if (!inertial()) throw std::logic_error("FibreOdeSystem::settled_state: for inertial runs");
  const FibreModel& model = dynamics_.model();
  const double tau = dynamics_.inertia().normal_relaxation_time(model.resistance());
  const Eigen::Vector3d placement = model.placement(q0);
  const int n = dof_;
  const Eigen::VectorXd scale = scale_.head(n);
  t_frozen_ = t;
  // 1. The massless fibre's equations in y = q / scale, over tau / 10.
  auto velocity = [&](const Eigen::VectorXd& y, Eigen::VectorXd& f) { massless_velocity(y, f); };
  const Eigen::VectorXd y0 = q0.cwiseQuotient(scale);
  auto velocity_jacobian = [&](const Eigen::VectorXd& y, const Eigen::VectorXd& f,
                               Eigen::MatrixXd& J) { massless_jacobian(y, f, J); };
  const Eigen::VectorXd y = backward_euler(y0, 0.1 * tau, velocity, velocity_jacobian, 1e-12);
  Eigen::VectorXd q = model.placed(y.cwiseProduct(scale), placement);
  measure_fastest_mode(q, t);
  Eigen::VectorXd qdot(n);
  dynamics_.velocity(q, t, qdot);
  // 2. Three steps of tau / 20 of the equations with mass.
  const std::vector<double> start = to_scaled(q, qdot);
  Eigen::VectorXd Y = Eigen::Map<const Eigen::VectorXd>(start.data(), size());
  auto acceleration = [&](const Eigen::VectorXd& x, Eigen::VectorXd& f) {
    f.resize(size());
    rhs(x.data(), t, f.data());
  };
  auto acceleration_jacobian = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& f,
                                   Eigen::MatrixXd& J) {
    J.resize(size(), size());
    if (!jacobian(x.data(), t, J.data())) differenced(x, f, acceleration, J);
  };
  for (int step = 0; step < 3; ++step)
    Y = backward_euler(Y, 0.05 * tau, acceleration, acceleration_jacobian, 1e-12);
  const std::vector<double> settled(Y.data(), Y.data() + Y.size());
  q = model.placed(to_physical(settled), placement);
  qdot = velocity_of(settled);
  if (!q.allFinite() || !qdot.allFinite())
    throw NumericalFailure("the fibre's start could not be settled in the flow", t,
                           std::vector<double>(q0.data(), q0.data() + q0.size()));
  return to_scaled(q, qdot);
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
  Eigen::VectorXd q;
  to_physical(y, q);
  return q;
}

void FibreOdeSystem::to_physical(const std::vector<double>& y, Eigen::VectorXd& q) const {
  q = Eigen::Map<const Eigen::VectorXd>(y.data(), dof_).cwiseProduct(scale_.head(dof_));
}

Eigen::VectorXd FibreOdeSystem::velocity_of(const std::vector<double>& y) const {
  if (!inertial()) return {};
  return Eigen::Map<const Eigen::VectorXd>(y.data() + dof_, dof_).cwiseProduct(scale_.tail(dof_));
}

}  // namespace fibreflow
