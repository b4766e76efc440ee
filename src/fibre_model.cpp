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
double perp_dot(const Vec2& a, const Vec2& b) {
  return -a.y() * b.x() + a.x() * b.y();
}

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
  if (m > 0) {
    const Eigen::LLT<Eigen::MatrixXd> modal_cholesky(modal_block_);
    if (modal_cholesky.info() != Eigen::Success)
      throw std::invalid_argument("too few quadrature points to resolve the modes");
    modal_block_inverse_ = modal_cholesky.solve(Eigen::MatrixXd::Identity(m, m));
  }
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
  // The quadrature tables hold rho, nu and the mode shapes at the nodes.
  Vec2 body = rest_positions_ * weights_;
  if (modes() > 0) {
    const Eigen::VectorXd u = basis_.transpose() * q.tail(modes());
    body += rest_normals_ * weights_.cwiseProduct(u);
  }
  return Vec2(q(0), q(1)) + rotation(q(2)) * body / length();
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

  // Raw pointers into the tables keep the loop free of Eigen's index
  // bookkeeping; all arrays are column-major with 2 or 3 rows.
  const double* amplitudes = q.data() + 3;
  const double* rest_position = rest_positions_.data();
  const double* rest_tangent = rest_tangents_.data();
  const double* rest_normal = rest_normals_.data();
  const double* shapes = basis_.data();
  double* point = ws.points.data();
  double* a = ws.normal_rows.data();
  double* b = ws.tangential_rows.data();
  const double X = q(0);
  const double Y = q(1);
  for (int k = 0; k < N; ++k) {
    double u = 0.0;
    for (int i = 0; i < m; ++i) u += shapes[m * k + i] * amplitudes[i];
    const double nu_x = rest_normal[2 * k], nu_y = rest_normal[2 * k + 1];
    const double tau_x = rest_tangent[2 * k], tau_y = rest_tangent[2 * k + 1];
    const double p_x = rest_position[2 * k] + u * nu_x;
    const double p_y = rest_position[2 * k + 1] + u * nu_y;
    point[2 * k] = X + c * p_x - s * p_y;
    point[2 * k + 1] = Y + s * p_x + c * p_y;
    a[3 * k] = c * nu_x - s * nu_y;
    a[3 * k + 1] = s * nu_x + c * nu_y;
    a[3 * k + 2] = -p_y * nu_x + p_x * nu_y;  // perp(p).nu
    b[3 * k] = c * tau_x - s * tau_y;
    b[3 * k + 1] = s * tau_x + c * tau_y;
    b[3 * k + 2] = -p_y * tau_x + p_x * tau_y;  // perp(p).tau
  }
  flow.velocities(ws.points, t, ws.velocities);

  // One pass over the nodes accumulates the rigid 3 x 3 block (upper
  // triangle), the rigid x modal coupling (3 x m) and both parts of F, in
  // scalars: no temporaries, nothing the compiler cannot keep in registers.
  double r00 = 0, r01 = 0, r02 = 0, r11 = 0, r12 = 0, r22 = 0;
  double f0 = 0, f1 = 0, f2 = 0;
  ws.coupling.setZero(3, m);
  ws.modal_force.setZero(m);
  double* coupling = ws.coupling.data();
  double* modal_force = ws.modal_force.data();
  const double* velocity = ws.velocities.data();
  const double* normal_weight = normal_weights_.data();
  const double* tangential_weight = tangential_weights_.data();
  for (int k = 0; k < N; ++k) {
    const double* ak = a + 3 * k;
    const double* bk = b + 3 * k;
    const double Ux = velocity[2 * k];
    const double Uy = velocity[2 * k + 1];
    const double wn = normal_weight[k];
    const double wt = tangential_weight[k];
    const double normal_load = wn * (Ux * ak[0] + Uy * ak[1]);
    const double tangential_load = wt * (Ux * bk[0] + Uy * bk[1]);
    const double wa0 = wn * ak[0], wa1 = wn * ak[1], wa2 = wn * ak[2];
    const double wb0 = wt * bk[0], wb1 = wt * bk[1], wb2 = wt * bk[2];
    r00 += wa0 * ak[0] + wb0 * bk[0];
    r01 += wa0 * ak[1] + wb0 * bk[1];
    r02 += wa0 * ak[2] + wb0 * bk[2];
    r11 += wa1 * ak[1] + wb1 * bk[1];
    r12 += wa1 * ak[2] + wb1 * bk[2];
    r22 += wa2 * ak[2] + wb2 * bk[2];
    f0 += normal_load * ak[0] + tangential_load * bk[0];
    f1 += normal_load * ak[1] + tangential_load * bk[1];
    f2 += normal_load * ak[2] + tangential_load * bk[2];
    const double* shape = shapes + m * k;
    for (int i = 0; i < m; ++i) {
      coupling[3 * i] += shape[i] * wa0;
      coupling[3 * i + 1] += shape[i] * wa1;
      coupling[3 * i + 2] += shape[i] * wa2;
      modal_force[i] += shape[i] * normal_load;
    }
  }
  Eigen::Matrix3d rigid;
  rigid << r00, r01, r02, r01, r11, r12, r02, r12, r22;
  const Eigen::Vector3d rigid_force(f0, f1, f2);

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

FibreSamples::FibreSamples(const FibreModel& model, Eigen::VectorXd arc_lengths)
    : arc_lengths_(std::move(arc_lengths)) {
  const Eigen::Index count = arc_lengths_.size();
  const CircularArc& arc = model.properties().rest_shape;
  rest_positions_.resize(2, count);
  rest_normals_.resize(2, count);
  basis_.resize(model.modes(), count);
  for (Eigen::Index k = 0; k < count; ++k) {
    rest_positions_.col(k) = arc.position(arc_lengths_(k));
    rest_normals_.col(k) = arc.normal(arc_lengths_(k));
    if (model.modes() > 0) basis_.col(k) = model.mode_shapes(arc_lengths_(k));
  }
}

FibreSamples::FibreSamples(const FibreModel& model, int count)
    : FibreSamples(
          model, Eigen::VectorXd::LinSpaced(count, -0.5 * model.length(), 0.5 * model.length())) {}

void FibreSamples::points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const {
  out = rest_positions_;
  const Eigen::Index m = basis_.rows();
  if (m > 0) {
    const Eigen::RowVectorXd u = q.tail(m).transpose() * basis_;
    out += rest_normals_ * u.asDiagonal();
  }
  out = (rotation(q(2)) * out).colwise() + Vec2(q(0), q(1));
}

}  // namespace fibreflow
