#include "fibreflow/fibre_model.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "fibreflow/quadrature.hpp"

namespace fibreflow {
namespace {

constexpr double pi = std::numbers::pi;

Eigen::Matrix2d rotation(double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return (Eigen::Matrix2d() << c, -s, s, c).finished();
}

// perp(a).b with perp(a) = (-a_y, a_x).
double perp_dot(const Vec2& a, const Vec2& b) { return -a.y() * b.x() + a.x() * b.y(); }

void require_slender_log(double length, double diameter) {
  if (!(diameter > 0.0) || !(length > 0.0))
    throw std::invalid_argument("resistance coefficients need L > 0 and d > 0");
  if (!(2.0 * length / diameter > std::exp(0.5)))
    throw std::invalid_argument("fibre is not slender: need ln(2L/d) > 1/2");
}

}  // namespace

ResistanceCoefficients cox_coefficients(double viscosity, double length, double diameter) {
  require_slender_log(length, diameter);
  const double eps = 1.0 / std::log(2.0 * length / diameter);
  return {4.0 * pi * viscosity * eps, 2.0 * pi * viscosity * eps};
}

ResistanceCoefficients local_sbt_coefficients(double viscosity, double length, double diameter) {
  require_slender_log(length, diameter);
  const double log_aspect = std::log(2.0 * length / diameter);
  return {4.0 * pi * viscosity / (log_aspect + 0.5), 2.0 * pi * viscosity / (log_aspect - 0.5)};
}

Eigen::Vector3d placement_from_centre_of_curvature(const CircularArc& shape, const Vec2& centre,
                                                   double theta) {
  if (shape.curvature() == 0.0)
    throw std::invalid_argument("a straight fibre has no centre of curvature");
  const double radius = 1.0 / shape.curvature();
  const double mid_angle = theta + 0.5 * shape.arc_angle();
  return {centre.x() + radius * std::cos(mid_angle), centre.y() + radius * std::sin(mid_angle),
          mid_angle + 0.5 * pi};
}

QuadratureSpec FibreModel::default_quadrature(int modes) {
  return {std::max(32, 4 * modes + 16), 2};
}

FibreModel::FibreModel(FibreProperties properties, ResistanceCoefficients resistance,
                       QuadratureSpec quadrature)
    : properties_(std::move(properties)), resistance_(resistance), quadrature_(quadrature) {
  const double L = properties_.rest_shape.length();
  const double kappa = properties_.rest_shape.curvature();
  const int m = properties_.modes;
  if (m < 0) throw std::invalid_argument("number of modes must be >= 0");
  if (!(properties_.bending_stiffness > 0.0) || !std::isfinite(properties_.bending_stiffness))
    throw std::invalid_argument("bending stiffness must be positive");
  if (!(properties_.diameter > 0.0) || !std::isfinite(properties_.diameter))
    throw std::invalid_argument("diameter must be positive");
  if (!(resistance_.normal > 0.0) || !(resistance_.tangential > 0.0) ||
      !std::isfinite(resistance_.normal) || !std::isfinite(resistance_.tangential))
    throw std::invalid_argument("resistance coefficients must be positive");
  if (quadrature.panels < 1 || quadrature.points < quadrature.panels ||
      quadrature.points % quadrature.panels != 0)
    throw std::invalid_argument("quadrature points must be a positive multiple of the panels");

  modal_stiffness_.resize(m);
  for (int i = 1; i <= m; ++i) {
    const double k = i * pi / L;
    const double factor = k * k - kappa * kappa;
    modal_stiffness_(i - 1) = properties_.bending_stiffness * 0.5 * L * factor * factor;
  }

  const QuadratureRule rule = composite_gauss_legendre(quadrature.points / quadrature.panels,
                                                      quadrature.panels, -0.5 * L, 0.5 * L);
  nodes_ = rule.nodes;
  weights_ = rule.weights;
  const int N = quadrature.points;
  rest_positions_.resize(2, N);
  rest_tangents_.resize(2, N);
  rest_normals_.resize(2, N);
  basis_.resize(m, N);
  for (int k = 0; k < N; ++k) {
    const double s = nodes_(k);
    rest_positions_.col(k) = properties_.rest_shape.position(s);
    rest_tangents_.col(k) = properties_.rest_shape.tangent(s);
    rest_normals_.col(k) = properties_.rest_shape.normal(s);
    if (m > 0) basis_.col(k) = mode_shapes(s);
  }
  normal_weights_ = resistance_.normal * weights_;
  tangential_weights_ = resistance_.tangential * weights_;
  modal_block_ = basis_ * normal_weights_.asDiagonal() * basis_.transpose();
}

Eigen::VectorXd FibreModel::mode_shapes(double s) const {
  const double L = length();
  Eigen::VectorXd shapes(modes());
  for (int i = 1; i <= modes(); ++i) shapes(i - 1) = std::sin(i * pi * (s + 0.5 * L) / L);
  return shapes;
}

double FibreModel::deflection(const Eigen::VectorXd& q, double s) const {
  if (modes() == 0) return 0.0;
  return mode_shapes(s).dot(q.tail(modes()));
}

double FibreModel::midpoint_deflection(const Eigen::VectorXd& q) const {
  return deflection(q, 0.0);
}

Vec2 FibreModel::point(const Eigen::VectorXd& q, double s) const {
  const CircularArc& arc = properties_.rest_shape;
  const Vec2 body = arc.position(s) + deflection(q, s) * arc.normal(s);
  return Vec2(q(0), q(1)) + rotation(q(2)) * body;
}

Vec2 FibreModel::normal(const Eigen::VectorXd& q, double s) const {
  return rotation(q(2)) * properties_.rest_shape.normal(s);
}

Vec2 FibreModel::centroid(const Eigen::VectorXd& q) const {
  Vec2 sum = Vec2::Zero();
  for (Eigen::Index k = 0; k < nodes_.size(); ++k) sum += weights_(k) * point(q, nodes_(k));
  return sum / length();
}

double FibreModel::chord_angle(const Eigen::VectorXd& q) const {
  const Vec2 chord = point(q, 0.5 * length()) - point(q, -0.5 * length());
  return std::atan2(chord.y(), chord.x());
}

double FibreModel::elastic_energy(const Eigen::VectorXd& q) const {
  if (modes() == 0) return 0.0;
  return 0.5 * modal_stiffness_.dot(q.tail(modes()).cwiseAbs2());
}

Eigen::VectorXd FibreModel::elastic_force(const Eigen::VectorXd& q) const {
  Eigen::VectorXd force = Eigen::VectorXd::Zero(dof());
  if (modes() > 0) force.tail(modes()) = modal_stiffness_.cwiseProduct(q.tail(modes()));
  return force;
}

Eigen::VectorXd FibreModel::generalized_point_force(const Eigen::VectorXd& q, double s,
                                                    const Vec2& P) const {
  const CircularArc& arc = properties_.rest_shape;
  const Eigen::Matrix2d rot = rotation(q(2));
  const Vec2 arm = rot * (arc.position(s) + deflection(q, s) * arc.normal(s));
  Eigen::VectorXd Q(dof());
  Q(0) = P.x();
  Q(1) = P.y();
  Q(2) = perp_dot(arm, P);
  if (modes() > 0) Q.tail(modes()) = mode_shapes(s) * (rot * arc.normal(s)).dot(P);
  return Q;
}

// M = int [k_n a a^T + k_t b b^T] ds, F = int [k_n a U_n + k_t b U_t] ds with
// a_j = J_j.n, b_j = J_j.t. For the modal coordinates a = sin_i, b = 0, so the
// modal block k_n int sin_i sin_j ds is constant and precomputed; only the
// rigid rows (3 x n) depend on q. In the body frame
//   a_phi = perp(p).nu, b_phi = perp(p).tau, p = rho + u nu,
// because rotations preserve dot products and commute with perp.
void FibreModel::assemble(const Eigen::VectorXd& q, double t, const FlowField& flow,
                          AssemblyWorkspace& ws, Eigen::MatrixXd& M, Eigen::VectorXd& F) const {
  const int N = quadrature_points();
  const int m = modes();
  const int n = dof();
  const double c = std::cos(q(2));
  const double s = std::sin(q(2));
  ws.points.resize(2, N);
  ws.normal_rows.resize(3, N);
  ws.tangential_rows.resize(3, N);

  Eigen::VectorXd& u = ws.deflections;
  if (m > 0) {
    u.noalias() = basis_.transpose() * q.tail(m);
  } else {
    u.setZero(N);
  }

  for (int k = 0; k < N; ++k) {
    const Vec2 nu = rest_normals_.col(k);
    const Vec2 tau = rest_tangents_.col(k);
    const Vec2 p = rest_positions_.col(k) + u(k) * nu;
    ws.points(0, k) = q(0) + c * p.x() - s * p.y();
    ws.points(1, k) = q(1) + s * p.x() + c * p.y();
    ws.normal_rows(0, k) = c * nu.x() - s * nu.y();
    ws.normal_rows(1, k) = s * nu.x() + c * nu.y();
    ws.normal_rows(2, k) = perp_dot(p, nu);
    ws.tangential_rows(0, k) = c * tau.x() - s * tau.y();
    ws.tangential_rows(1, k) = s * tau.x() + c * tau.y();
    ws.tangential_rows(2, k) = perp_dot(p, tau);
  }
  flow.velocities(ws.points, t, ws.velocities);

  // One pass over the nodes accumulates the rigid 3 x 3 block, the rigid x
  // modal coupling (3 x m) and both parts of F, with no temporaries.
  Eigen::Matrix3d rigid = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rigid_force = Eigen::Vector3d::Zero();
  ws.coupling.setZero(3, m);
  ws.modal_force.setZero(m);
  for (int k = 0; k < N; ++k) {
    const Eigen::Vector3d a = ws.normal_rows.col(k);
    const Eigen::Vector3d b = ws.tangential_rows.col(k);
    const Vec2 U = ws.velocities.col(k);
    const double normal_load = normal_weights_(k) * (U.x() * a(0) + U.y() * a(1));
    const double tangential_load = tangential_weights_(k) * (U.x() * b(0) + U.y() * b(1));
    const Eigen::Vector3d wa = normal_weights_(k) * a;
    rigid.noalias() += wa * a.transpose() + (tangential_weights_(k) * b) * b.transpose();
    rigid_force += normal_load * a + tangential_load * b;
    for (int i = 0; i < m; ++i) {
      const double shape = basis_(i, k);
      ws.coupling.col(i) += shape * wa;
      ws.modal_force(i) += shape * normal_load;
    }
  }

  M.resize(n, n);
  F.resize(n);
  M.topLeftCorner<3, 3>() = rigid;
  F.head<3>() = rigid_force;
  if (m > 0) {
    M.topRightCorner(3, m) = ws.coupling;
    M.bottomLeftCorner(m, 3) = ws.coupling.transpose();
    M.bottomRightCorner(m, m) = modal_block_;
    F.tail(m) = ws.modal_force;
  }
}

}  // namespace fibreflow
