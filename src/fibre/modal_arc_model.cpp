#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/base/contracts.hpp"

#include <fmt/format.h>
#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/quadrature.hpp"

namespace fibreflow {
namespace {

constexpr double pi = std::numbers::pi;

// The two node loops that dominate a trajectory (the assembly of every
// right-hand side and the Jacobian) are compiled twice: for the generic
// x86-64 of the release build and for x86-64-v3 (AVX2 + FMA), chosen at
// load time by the CPU (GCC's function multi-versioning). On an AVX2
// machine a right-hand side takes about 25 % less time. Results are
// identical run after run on one machine; between machines with and
// without AVX2 they differ in rounding only (4 lanes, fused multiply-add).
// Clang (the fuzz build) compiles one version: its target_clones on member
// functions leaves the plain symbol undefined.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define FIBREFLOW_HOT_KERNEL __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define FIBREFLOW_HOT_KERNEL
#endif

Eigen::Matrix2d rotation(double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return (Eigen::Matrix2d() << c, -s, s, c).finished();
}

// perp(a).b with perp(a) = (-a_y, a_x).
double perp_dot(const Vec2& a, const Vec2& b) {
  return -a.y() * b.x() + a.x() * b.y();
}

}  // namespace

Eigen::Vector3d placement_from_centre_of_curvature(const CircularArc& shape, const Vec2& centre,
                                                   double theta) {
  if (shape.curvature() == 0.0) throw InputError("a straight fibre has no centre of curvature");
  const double radius = 1.0 / shape.curvature();
  const double mid_angle = theta + 0.5 * shape.arc_angle();
  return {centre.x() + radius * std::cos(mid_angle), centre.y() + radius * std::sin(mid_angle),
          mid_angle + 0.5 * pi};
}

QuadratureSpec ModalArcModel::default_quadrature(int modes) {
  return {std::max(32, 4 * modes + 16), 2};
}

namespace {

void check_parameters(const FibreProperties& properties, const ResistanceCoefficients& resistance,
                      QuadratureSpec quadrature) {
  if (properties.modes < 0) throw InputError("number of modes must be >= 0");
  require_fibre_material(properties.bending_stiffness, properties.diameter, resistance);
  if (quadrature.panels < 1 || quadrature.points < quadrature.panels ||
      quadrature.points % quadrature.panels != 0)
    throw InputError("quadrature points must be a positive multiple of the panels");
}

QuadratureRule rule_on_fibre(QuadratureSpec quadrature, double L) {
  return composite_gauss_legendre(quadrature.points / quadrature.panels, quadrature.panels,
                                  -0.5 * L, 0.5 * L);
}

// The modes sin(i pi (s + L/2) / L), i = 1..m, at the nodes: m x N.
Eigen::MatrixXd mode_basis(int m, double L, const Eigen::VectorXd& nodes) {
  Eigen::MatrixXd basis(m, nodes.size());
  for (Eigen::Index k = 0; k < nodes.size(); ++k)
    for (int i = 1; i <= m; ++i) basis(i - 1, k) = std::sin(i * pi * (nodes(k) + 0.5 * L) / L);
  return basis;
}

// The modes' Cholesky factor of the quadrature's Gram matrix B W B^T
// (weights zeta_n w_k); not positive definite when the rule cannot
// resolve the modes.
Eigen::LLT<Eigen::MatrixXd> modal_cholesky(const Eigen::MatrixXd& modal_block) {
  Eigen::LLT<Eigen::MatrixXd> cholesky(modal_block);
  if (cholesky.info() != Eigen::Success)
    throw InputError("too few quadrature points to resolve the modes");
  return cholesky;
}

}  // namespace

void ModalArcModel::check_rest_shape(const FibreProperties& properties) {
  check_arc_angle(properties.rest_shape.curvature() * properties.rest_shape.length(),
                  properties.modes);
}

void ModalArcModel::check_arc_angle(double angle, int modes) {
  // K_1 = EI (L/2) ((pi/L)^2 - kappa^2)^2 vanishes for a semicircle: its
  // first mode, u = sin(pi s/L) with u'' + kappa^2 u = 0, is then the radial
  // part of a rigid translation and drifts without a restoring force.
  const double softening = std::pow(1.0 - (angle / pi) * (angle / pi), 2);
  if (modes >= 1 && softening < 1e-6)
    throw InputError(fmt::format(
        "a {:.6g} deg arc leaves the modal model's first bending mode without a restoring "
        "force (K_1 is {:.2g} of a straight fibre's: the mode is the radial part of a rigid "
        "translation of a semicircle); use [fibre] model = \"rod\", an arc angle below "
        "179.9 deg, or modes = 0 for a rigid arc",
        angle / pi * 180.0, softening));
}

void ModalArcModel::check(const FibreProperties& properties,
                          const ResistanceCoefficients& resistance, QuadratureSpec quadrature) {
  check_parameters(properties, resistance, quadrature);
  const int m = properties.modes;
  if (m == 0) return;
  const double L = properties.rest_shape.length();
  const QuadratureRule rule = rule_on_fibre(quadrature, L);
  const Eigen::MatrixXd basis = mode_basis(m, L, rule.nodes);
  const Eigen::VectorXd weights = resistance.normal * rule.weights;
  modal_cholesky(basis * weights.asDiagonal() * basis.transpose());
}

ModalArcModel::ModalArcModel(FibreProperties properties, ResistanceCoefficients resistance,
                             QuadratureSpec quadrature)
    : properties_(std::move(properties)), resistance_(resistance), quadrature_(quadrature) {
  const double L = properties_.rest_shape.length();
  const double kappa = properties_.rest_shape.curvature();
  const int m = properties_.modes;
  check_parameters(properties_, resistance_, quadrature);

  modal_stiffness_.resize(m);
  for (int i = 1; i <= m; ++i) {
    const double k = i * pi / L;
    const double factor = k * k - kappa * kappa;
    modal_stiffness_(i - 1) = properties_.bending_stiffness * 0.5 * L * factor * factor;
  }

  const QuadratureRule rule = rule_on_fibre(quadrature, L);
  nodes_ = rule.nodes;
  weights_ = rule.weights;
  const int N = quadrature.points;
  rest_positions_.resize(2, N);
  rest_tangents_.resize(2, N);
  rest_normals_.resize(2, N);
  basis_ = mode_basis(m, L, nodes_);
  for (int k = 0; k < N; ++k) {
    const double s = nodes_(k);
    rest_positions_.col(k) = properties_.rest_shape.position(s);
    rest_tangents_.col(k) = properties_.rest_shape.tangent(s);
    rest_normals_.col(k) = properties_.rest_shape.normal(s);
  }
  normal_weights_ = resistance_.normal * weights_;
  tangential_weights_ = resistance_.tangential * weights_;
  modal_block_ = basis_ * normal_weights_.asDiagonal() * basis_.transpose();

  // Body-frame tables of the assembly.
  shapes_by_node_ = basis_.transpose();
  rest_x_ = rest_positions_.row(0).transpose();
  rest_y_ = rest_positions_.row(1).transpose();
  normal_x_ = rest_normals_.row(0).transpose();
  normal_y_ = rest_normals_.row(1).transpose();
  tangent_x_ = rest_tangents_.row(0).transpose();
  tangent_y_ = rest_tangents_.row(1).transpose();
  normal_arm_.resize(N);
  tangential_arm_.resize(N);
  tangential_sigma_.resize(N);
  frame_sign_.resize(N);
  frame_sign_weights_.resize(N);
  // The node-wise arms a_k = (nu, rho_perp . nu) and b0_k = (tau,
  // rho_perp . tau), then the sums over nodes as matrix products.
  Eigen::Matrix3Xd arm_a(3, N), arm_b0(3, N);
  Eigen::VectorXd sigma_squared_weights(N);
  for (int k = 0; k < N; ++k) {
    const Vec2 rho = rest_positions_.col(k), nu = rest_normals_.col(k), tau = rest_tangents_.col(k);
    const Vec2 rho_perp(-rho.y(), rho.x());
    const double sigma = -nu.y() * tau.x() + nu.x() * tau.y();  // perp(nu).tau
    arm_a.col(k) << nu.x(), nu.y(), rho_perp.dot(nu);
    arm_b0.col(k) << tau.x(), tau.y(), rho_perp.dot(tau);
    normal_arm_(k) = normal_weights_(k) * arm_a(2, k);
    tangential_arm_(k) = tangential_weights_(k) * arm_b0(2, k);
    tangential_sigma_(k) = tangential_weights_(k) * sigma;
    sigma_squared_weights(k) = tangential_sigma_(k) * sigma;
    // The rest frame is orthonormal, so sigma = +-1 (perp(nu) = sigma tau).
    frame_sign_(k) = sigma > 0.0 ? 1.0 : -1.0;
    frame_sign_weights_(k) = frame_sign_(k) * (normal_weights_(k) - tangential_weights_(k));
  }
  rigid_block_0_ = arm_a * normal_weights_.asDiagonal() * arm_a.transpose() +
                   arm_b0 * tangential_weights_.asDiagonal() * arm_b0.transpose();
  rigid_linear_ = arm_b0 * tangential_sigma_.asDiagonal() * basis_.transpose();
  coupling_body_ = arm_a * normal_weights_.asDiagonal() * basis_.transpose();
  rigid_quadratic_ = basis_ * sigma_squared_weights.asDiagonal() * basis_.transpose();

  if (m > 0)
    modal_block_inverse_ = modal_cholesky(modal_block_).solve(Eigen::MatrixXd::Identity(m, m));
  // The arc's box: for kappa L <= pi its x grows monotonically and its y
  // is smallest at the midpoint, largest at the ends.
  const CircularArc& arc = properties_.rest_shape;
  const Vec2 end = arc.position(0.5 * L);
  rest_box_ << -end.x(), end.x(), 0.0, end.y();
  rest_reach_ = end.norm();
  coupling_times_inverse_.setZero(3, m);
  schur_offset_.setZero();
  if (m > 0) {
    coupling_times_inverse_ = coupling_body_ * modal_block_inverse_;
    schur_offset_ = coupling_times_inverse_ * coupling_body_.transpose();
  }
}

Eigen::VectorXd ModalArcModel::mode_shapes(double s) const {
  const double L = length();
  Eigen::VectorXd shapes(modes());
  for (int i = 1; i <= modes(); ++i) shapes(i - 1) = std::sin(i * pi * (s + 0.5 * L) / L);
  return shapes;
}

double ModalArcModel::deflection(const Eigen::VectorXd& q, double s) const {
  if (modes() == 0) return 0.0;
  return mode_shapes(s).dot(q.tail(modes()));
}

Vec2 ModalArcModel::point(const Eigen::VectorXd& q, double s) const {
  const CircularArc& arc = properties_.rest_shape;
  const Vec2 body = arc.position(s) + deflection(q, s) * arc.normal(s);
  return Vec2(q(0), q(1)) + rotation(q(2)) * body;
}

Vec2 ModalArcModel::normal(const Eigen::VectorXd& q, double s) const {
  return rotation(q(2)) * properties_.rest_shape.normal(s);
}

Vec2 ModalArcModel::centroid(const Eigen::VectorXd& q) const {
  // The quadrature tables hold rho, nu and the mode shapes at the nodes.
  Vec2 body = rest_positions_ * weights_;
  if (modes() > 0) {
    const Eigen::VectorXd u = basis_.transpose() * q.tail(modes());
    body += rest_normals_ * weights_.cwiseProduct(u);
  }
  return Vec2(q(0), q(1)) + rotation(q(2)) * body / length();
}

double ModalArcModel::elastic_energy(const Eigen::VectorXd& q) const {
  if (modes() == 0) return 0.0;
  return 0.5 * modal_stiffness_.dot(q.tail(modes()).cwiseAbs2());
}

Eigen::VectorXd ModalArcModel::elastic_force(const Eigen::VectorXd& q) const {
  Eigen::VectorXd force = Eigen::VectorXd::Zero(dof());
  if (modes() > 0) force.tail(modes()) = modal_stiffness_.cwiseProduct(q.tail(modes()));
  return force;
}

Eigen::VectorXd ModalArcModel::generalized_point_force(const Eigen::VectorXd& q, double s,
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
// a_j = J_j.n, b_j = J_j.t, assembled in the body frame (rotated by -phi),
// where rotations preserve the dot products:
//   a = (nu, perp(rho).nu, S_i), b = (tau, perp(rho).tau + sigma u, 0),
// because p = rho + u nu and perp(nu).nu = 0, sigma = perp(nu).tau. So the
// rigid block is M0 + L eta e_phi^T + e_phi (L eta)^T + (eta^T Q eta) e_phi e_phi^T,
// the coupling and modal blocks are constant, and only F needs the nodes:
// one pass for the points, the flow, one pass for the loads. Then
// M = T M_body T^T and F = T F_body with T = diag(Rot(phi), 1, I).
FIBREFLOW_HOT_KERNEL void ModalArcModel::assemble_body(const Eigen::VectorXd& q, double t,
                                                       const FlowField& flow, AssemblyWorkspace& ws,
                                                       BodyFrameSystem& out) const {
  const int N = quadrature_points();
  const int m = modes();
  const double c = std::cos(q(2));
  const double s = std::sin(q(2));
  const double* eta = q.data() + 3;

  // u(s_k) = sum_i eta_i S_i(s_k), mode by mode over contiguous columns.
  ws.deflection.setZero(N);
  double* u = ws.deflection.data();
  for (int i = 0; i < m; ++i) {
    const double* shape = shapes_by_node_.data() + static_cast<std::ptrdiff_t>(N) * i;
    for (int k = 0; k < N; ++k) u[k] += eta[i] * shape[k];
  }
  ws.points.resize(2, N);
  ws.velocities.resize(2, N);
  const double* rx = rest_x_.data();
  const double* ry = rest_y_.data();
  const double* nx = normal_x_.data();
  const double* ny = normal_y_.data();
  const double* tx = tangent_x_.data();
  const double* ty = tangent_y_.data();
  double* point = ws.points.data();
  const double X = q(0), Y = q(1);
  for (int k = 0; k < N; ++k) {
    const double p_x = rx[k] + u[k] * nx[k];
    const double p_y = ry[k] + u[k] * ny[k];
    point[2 * k] = X + c * p_x - s * p_y;
    point[2 * k + 1] = Y + s * p_x + c * p_y;
  }
  flow.tracked_velocities(ws.points, t, ws.velocities, &ws.hints);

  // Loads in the body frame: U_b = Rot^T U, U_n = nu.U_b, U_t = tau.U_b.
  const double* velocity = ws.velocities.data();
  const double* wn = normal_weights_.data();
  const double* wt = tangential_weights_.data();
  const double* wn_arm = normal_arm_.data();
  const double* wt_arm = tangential_arm_.data();
  const double* wt_sigma = tangential_sigma_.data();
  double f0 = 0, f1 = 0, f2 = 0;
#pragma omp simd reduction(+ : f0, f1, f2)
  for (int k = 0; k < N; ++k) {
    const double Ux = c * velocity[2 * k] + s * velocity[2 * k + 1];
    const double Uy = -s * velocity[2 * k] + c * velocity[2 * k + 1];
    const double Un = nx[k] * Ux + ny[k] * Uy;
    const double Ut = tx[k] * Ux + ty[k] * Uy;
    const double normal_load = wn[k] * Un;
    const double tangential_load = wt[k] * Ut;
    f0 += normal_load * nx[k] + tangential_load * tx[k];
    f1 += normal_load * ny[k] + tangential_load * ty[k];
    f2 += wn_arm[k] * Un + (wt_arm[k] + wt_sigma[k] * u[k]) * Ut;
    u[k] = normal_load;  // u(s_k) is not needed again: the modal load weight
  }

  out.cos_phi = c;
  out.sin_phi = s;
  out.force.resize(3 + m);
  out.force(0) = f0;
  out.force(1) = f1;
  out.force(2) = f2;
  for (int i = 0; i < m; ++i) {
    const double* shape = shapes_by_node_.data() + static_cast<std::ptrdiff_t>(N) * i;
    double sum = 0.0;
#pragma omp simd reduction(+ : sum)
    for (int k = 0; k < N; ++k) sum += shape[k] * u[k];
    out.force(3 + i) = sum;
  }
  out.rigid = rigid_block_0_;
  if (m > 0) {
    Eigen::Vector3d linear = Eigen::Vector3d::Zero();
    double quadratic = 0.0;
    for (int i = 0; i < m; ++i) {
      linear += eta[i] * rigid_linear_.col(i);
      double row = 0.0;
      for (int j = 0; j < m; ++j) row += rigid_quadratic_(i, j) * eta[j];
      quadratic += eta[i] * row;
    }
    out.rigid.col(2) += linear;
    out.rigid.row(2) += linear.transpose();
    out.rigid(2, 2) += quadratic;
  }
}

Eigen::MatrixXd ModalArcModel::resistance_matrix(const BodyFrameSystem& system) const {
  const int m = modes();
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T.topLeftCorner<2, 2>() << system.cos_phi, -system.sin_phi, system.sin_phi, system.cos_phi;
  Eigen::MatrixXd M(3 + m, 3 + m);
  M.topLeftCorner<3, 3>() = T * system.rigid * T.transpose();
  if (m > 0) {
    M.topRightCorner(3, m) = T * coupling_body_;
    M.bottomLeftCorner(m, 3) = M.topRightCorner(3, m).transpose();
    M.bottomRightCorner(m, m) = modal_block_;
  }
  return M;
}

void ModalArcModel::assemble(const Eigen::VectorXd& q, double t, const FlowField& flow,
                             AssemblyWorkspace& ws, Eigen::MatrixXd& M, Eigen::VectorXd& F) const {
  BodyFrameSystem body;
  assemble_body(q, t, flow, ws, body);
  M = resistance_matrix(body);
  F = body.force;
  F(0) = body.cos_phi * body.force(0) - body.sin_phi * body.force(1);
  F(1) = body.sin_phi * body.force(0) + body.cos_phi * body.force(1);
}

// The residual r = sum_k w_k J(s_k)^T f_k - G q, with the force density
// f = K (U - V), K = k_n n n^T + k_t t t^T, V = J qdot, differentiated at
// fixed qdot (docs/model-notes.md#jacobian). With perp(a) = (-a_y, a_x),
// P = Rot p the arm from the midpoint, J = [e_x, e_y, perp(P), S_i n]:
//   dJ_phi/dphi = -P, dJ_phi/deta_i = dJ_i/dphi = S_i perp(n),
//   dU/dq_l = grad U J_l, dV/dphi = -P phidot + perp(n) udot,
//   dV/deta_i = S_i perp(n) phidot,
//   dK/dphi g = k_n (g_n perp(n) + (perp(n).g) n) + k_t (g_t perp(t) + (perp(t).g) t),
// so column l of B is sum_k w J^T h_l + (dJ/dq_l)^T f with
//   h_X = K G e_x, h_Y = K G e_y, h_phi = K (G perp(P) + phidot P - udot perp(n)) + dK/dphi g,
//   h_eta_i = S_i K (G n - phidot perp(n)).
// J^T h has rows (h_x, h_y, perp(P).h, S_j n.h); for h = K v these are
// k_n v_n (n, perp(P).n) + k_t v_t (t, perp(P).t) and S_j k_n v_n. The
// modal blocks are sums over nodes of a per-node term times S_i and S_j.
FIBREFLOW_HOT_KERNEL void ModalArcModel::residual_jacobian(const Eigen::VectorXd& q,
                                                           const Eigen::VectorXd& qdot, double t,
                                                           const FlowField& flow,
                                                           AssemblyWorkspace& ws,
                                                           Eigen::MatrixXd& B) const {
  const int N = quadrature_points();
  const int m = modes();
  const int n = dof();
  const double c = std::cos(q(2));
  const double s = std::sin(q(2));
  const double Xd = qdot(0), Yd = qdot(1), phid = qdot(2);

  ws.deflection.setZero(N);
  ws.deflection_rate.setZero(N);
  double* u = ws.deflection.data();
  double* ud = ws.deflection_rate.data();
  for (int i = 0; i < m; ++i) {
    const double* shape = shapes_by_node_.data() + static_cast<std::ptrdiff_t>(N) * i;
    for (int k = 0; k < N; ++k) {
      u[k] += q(3 + i) * shape[k];
      ud[k] += qdot(3 + i) * shape[k];
    }
  }
  ws.points.resize(2, N);
  double* point = ws.points.data();
  for (int k = 0; k < N; ++k) {
    const double p_x = rest_x_(k) + u[k] * normal_x_(k);
    const double p_y = rest_y_(k) + u[k] * normal_y_(k);
    point[2 * k] = q(0) + c * p_x - s * p_y;
    point[2 * k + 1] = q(1) + s * p_x + c * p_y;
  }
  flow.tracked_samples(ws.points, t, ws.velocities, ws.gradients, &ws.hints);

  // Node data at unit stride for the vectorised loop below: arm P, U, grad U.
  ws.node_data.resize(N, 8);
  double* arm_x = ws.node_data.col(0).data();
  double* arm_y = ws.node_data.col(1).data();
  double* u_x = ws.node_data.col(2).data();
  double* u_y = ws.node_data.col(3).data();
  double* grad00 = ws.node_data.col(4).data();
  double* grad10 = ws.node_data.col(5).data();
  double* grad01 = ws.node_data.col(6).data();
  double* grad11 = ws.node_data.col(7).data();
  {
    const double* U = ws.velocities.data();
    const double* G = ws.gradients.data();
    for (int k = 0; k < N; ++k) {
      arm_x[k] = point[2 * k] - q(0);
      arm_y[k] = point[2 * k + 1] - q(1);
      u_x[k] = U[2 * k];
      u_y[k] = U[2 * k + 1];
      grad00[k] = G[4 * k];
      grad10[k] = G[4 * k + 1];
      grad01[k] = G[4 * k + 2];
      grad11[k] = G[4 * k + 3];
    }
  }
  const double* wkn = normal_weights_.data();
  const double* wkt = tangential_weights_.data();
  const double* wdk = frame_sign_weights_.data();
  const double* sign = frame_sign_.data();
  const double* rest_nx = normal_x_.data();
  const double* rest_ny = normal_y_.data();

  ws.node_terms.resize(N, 7);
  double* modal_x = ws.node_terms.col(0).data();  // rows X, Y, phi of the eta_i columns / S_i
  double* modal_y = ws.node_terms.col(1).data();
  double* modal_phi = ws.node_terms.col(2).data();
  double* modal_of_x = ws.node_terms.col(3).data();  // row eta_j / S_j of the X, Y, phi columns
  double* modal_of_y = ws.node_terms.col(4).data();
  double* modal_of_phi = ws.node_terms.col(5).data();
  double* modal_modal = ws.node_terms.col(6).data();  // block eta_j, eta_i / (S_i S_j)
  double b00 = 0, b10 = 0, b20 = 0, b01 = 0, b11 = 0, b21 = 0, b02 = 0, b12 = 0, b22 = 0;
  // In the frame (n, t) of each node, with perp(n) = sign t, perp(t) = -sign n
  // (sign = perp(nu).tau = +-1), components v_n = n.v, v_t = t.v:
  //   perp(P).n = -sign P_t, perp(P).t = sign P_n,
  //   dK/dphi g = sign (k_n - k_t) (g_t n + g_n t), perp(n).f = sign k_t g_t,
  // and K v = k_n v_n n + k_t v_t t; every term carries the weight w.
#pragma omp simd reduction(+ : b00, b10, b20, b01, b11, b21, b02, b12, b22)
  for (int k = 0; k < N; ++k) {
    const double sg = sign[k];
    const double nx = c * rest_nx[k] - s * rest_ny[k], ny = s * rest_nx[k] + c * rest_ny[k];
    const double tx = -sg * ny, ty = sg * nx;
    const double Px = arm_x[k], Py = arm_y[k];
    const double Pn = nx * Px + ny * Py, Pt = tx * Px + ty * Py;
    const double arm_n = -sg * Pt, arm_t = sg * Pn;
    const double g00 = grad00[k], g10 = grad10[k], g01 = grad01[k], g11 = grad11[k];
    // n.G e_x, t.G e_x, n.G e_y, t.G e_y
    const double Gnx = nx * g00 + ny * g10, Gtx = tx * g00 + ty * g10;
    const double Gny = nx * g01 + ny * g11, Gty = tx * g01 + ty * g11;
    // slip g = U - V, V = (Xd, Yd) + phid perp(P) + udot n
    const double gx = u_x[k] - Xd + phid * Py - ud[k] * nx;
    const double gy = u_y[k] - Yd - phid * Px - ud[k] * ny;
    const double gn = nx * gx + ny * gy, gt = tx * gx + ty * gy;
    // K v, weighted, for the columns X (v = G e_x), Y (G e_y),
    // phi (G perp(P) + phid P - udot perp(n)) and eta_i / S_i (G n - phid perp(n)).
    const double A0 = wkn[k] * Gnx, E0 = wkt[k] * Gtx;
    const double A1 = wkn[k] * Gny, E1 = wkt[k] * Gty;
    const double A2 = wkn[k] * (-Py * Gnx + Px * Gny + phid * Pn);
    const double E2 = wkt[k] * (-Py * Gtx + Px * Gty + phid * Pt - ud[k] * sg);
    const double Am = wkn[k] * (nx * Gnx + ny * Gny);
    const double Em = wkt[k] * (nx * Gtx + ny * Gty - phid * sg);
    const double f_pn = sg * wkt[k] * gt;                    // w perp(n).f
    const double f_P = wkn[k] * gn * Pn + wkt[k] * gt * Pt;  // w P.f
    const double dx = wdk[k] * (gt * nx + gn * tx), dy = wdk[k] * (gt * ny + gn * ty);
    const double d_n = wdk[k] * gt, d_arm = wdk[k] * (gt * arm_n + gn * arm_t);
    b00 += A0 * nx + E0 * tx;
    b10 += A0 * ny + E0 * ty;
    b20 += A0 * arm_n + E0 * arm_t;
    b01 += A1 * nx + E1 * tx;
    b11 += A1 * ny + E1 * ty;
    b21 += A1 * arm_n + E1 * arm_t;
    b02 += A2 * nx + E2 * tx + dx;
    b12 += A2 * ny + E2 * ty + dy;
    b22 += A2 * arm_n + E2 * arm_t + d_arm - f_P;
    modal_x[k] = Am * nx + Em * tx;
    modal_y[k] = Am * ny + Em * ty;
    modal_phi[k] = Am * arm_n + Em * arm_t + f_pn;
    modal_of_x[k] = A0;
    modal_of_y[k] = A1;
    modal_of_phi[k] = A2 + d_n + f_pn;
    modal_modal[k] = Am;
  }
  B.resize(n, n);
  B(0, 0) = b00;
  B(1, 0) = b10;
  B(2, 0) = b20;
  B(0, 1) = b01;
  B(1, 1) = b11;
  B(2, 1) = b21;
  B(0, 2) = b02;
  B(1, 2) = b12;
  B(2, 2) = b22;
  if (m > 0) {
    // Sums over the nodes against S_i (dot products of contiguous columns:
    // at these sizes loops beat a general matrix product's set-up).
    auto sum_with = [N](const double* a, const double* b) {
      double sum = 0.0;
#pragma omp simd reduction(+ : sum)
      for (int k = 0; k < N; ++k) sum += a[k] * b[k];
      return sum;
    };
    for (int i = 0; i < m; ++i) {
      const double* shape_i = shapes_by_node_.data() + static_cast<std::ptrdiff_t>(N) * i;
      B(0, 3 + i) = sum_with(modal_x, shape_i);
      B(1, 3 + i) = sum_with(modal_y, shape_i);
      B(2, 3 + i) = sum_with(modal_phi, shape_i);
      B(3 + i, 0) = sum_with(modal_of_x, shape_i);
      B(3 + i, 1) = sum_with(modal_of_y, shape_i);
      B(3 + i, 2) = sum_with(modal_of_phi, shape_i);
      // The modal block sum_k Am S_i S_j is symmetric.
      for (int k = 0; k < N; ++k) ud[k] = modal_modal[k] * shape_i[k];  // reused as scratch
      for (int j = i; j < m; ++j) {
        const double* shape_j = shapes_by_node_.data() + static_cast<std::ptrdiff_t>(N) * j;
        B(3 + j, 3 + i) = B(3 + i, 3 + j) = sum_with(ud, shape_j);
      }
    }
    for (int i = 0; i < m; ++i) {
      B(3 + i, 3 + i) -= modal_stiffness_(i);
    }
  }
}

namespace {

/// The arc's points at fixed s_k: the rest geometry and mode shapes there
/// computed once, so R(s_k) for a new q costs one rotation and an m-term
/// sum per point, no trigonometry.
class ModalArcSampler final : public PointSampler {
 public:
  ModalArcSampler(const ModalArcModel& model, const Eigen::VectorXd& arc_lengths);
  void points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const override;

 private:
  Eigen::Index count_;
  // Per-sample tables at unit stride (the loops over samples vectorise):
  Eigen::VectorXd rest_x_, rest_y_;      // rho(s_k)
  Eigen::VectorXd normal_x_, normal_y_;  // nu(s_k)
  Eigen::MatrixXd shapes_;               // sin(i pi (s_k + L/2)/L), K x m
};

ModalArcSampler::ModalArcSampler(const ModalArcModel& model, const Eigen::VectorXd& arc_lengths)
    : count_(arc_lengths.size()) {
  const CircularArc& arc = model.properties().rest_shape;
  rest_x_.resize(count_);
  rest_y_.resize(count_);
  normal_x_.resize(count_);
  normal_y_.resize(count_);
  shapes_.resize(count_, model.modes());
  for (Eigen::Index k = 0; k < count_; ++k) {
    const Vec2 rho = arc.position(arc_lengths(k)), nu = arc.normal(arc_lengths(k));
    rest_x_(k) = rho.x();
    rest_y_(k) = rho.y();
    normal_x_(k) = nu.x();
    normal_y_(k) = nu.y();
    if (model.modes() > 0) shapes_.row(k) = model.mode_shapes(arc_lengths(k)).transpose();
  }
}

void ModalArcSampler::points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const {
  const Eigen::Index count = count_;
  const Eigen::Index m = shapes_.cols();
  const double c = std::cos(q(2)), s = std::sin(q(2));
  const double X = q(0), Y = q(1);
  out.resize(2, count);
  double* point = out.data();
  const double* rx = rest_x_.data();
  const double* ry = rest_y_.data();
  const double* nx = normal_x_.data();
  const double* ny = normal_y_.data();
  // u(s_k) mode by mode over contiguous columns, held in the x slots of
  // `out` until the points overwrite it.
  for (Eigen::Index k = 0; k < count; ++k) point[2 * k] = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double eta = q(3 + i);
    const double* shape = shapes_.col(i).data();
    for (Eigen::Index k = 0; k < count; ++k) point[2 * k] += eta * shape[k];
  }
  for (Eigen::Index k = 0; k < count; ++k) {
    const double u = point[2 * k];
    const double p_x = rx[k] + u * nx[k];
    const double p_y = ry[k] + u * ny[k];
    point[2 * k] = X + c * p_x - s * p_y;
    point[2 * k + 1] = Y + s * p_x + c * p_y;
  }
}

/// The modal model's equations of one state. In the body frame
/// M = [R C; C^T D] with C and D constant (docs/model-notes.md), so the
/// solve eliminates the modes with the precomputed D^{-1} and factors only
/// the 3 x 3 Schur complement S = R - C D^{-1} C^T, symmetric positive
/// definite whenever M is.
class ModalArcWorkspace final : public FibreWorkspace {
 public:
  explicit ModalArcWorkspace(const ModalArcModel& model)
      : model_(model), fluid_force_(model.dof()), elastic_force_(model.dof()) {}

  void assemble(const Eigen::VectorXd& q, double t, const FlowField& flow) override;
  const Eigen::VectorXd& fluid_force() const override { return fluid_force_; }
  const Eigen::VectorXd& elastic_force() const override { return elastic_force_; }
  void solve(const double* b, double* x) const override;
  void residual_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                         const FlowField& flow, Eigen::MatrixXd& B) override {
    FIBREFLOW_EXPECTS(assembled_, "residual_jacobian needs assemble() first");
    FIBREFLOW_EXPECTS(q.size() == model_.dof() && qdot.size() == model_.dof(),
                      "residual_jacobian: q and qdot have the model's dof() entries");
    model_.residual_jacobian(q, qdot, t, flow, assembly_, B);
  }
  Eigen::MatrixXd resistance_matrix() const override { return model_.resistance_matrix(body_); }

 private:
  const ModalArcModel& model_;
  AssemblyWorkspace assembly_;
  BodyFrameSystem body_;
  Eigen::Matrix3d schur_inverse_;
  Eigen::VectorXd fluid_force_, elastic_force_;
  bool assembled_ = false;  // a state is assembled and factored
};

void ModalArcWorkspace::assemble(const Eigen::VectorXd& q, double t, const FlowField& flow) {
  FIBREFLOW_EXPECTS(q.size() == model_.dof(), "assemble: q has the model's dof() entries");
  assembled_ = false;
  model_.assemble_body(q, t, flow, assembly_, body_);
  const double c = body_.cos_phi, s = body_.sin_phi;
  const int m = model_.modes();
  fluid_force_ = body_.force;
  fluid_force_(0) = c * body_.force(0) - s * body_.force(1);
  fluid_force_(1) = s * body_.force(0) + c * body_.force(1);
  elastic_force_.setZero();
  const Eigen::VectorXd& stiffness = model_.modal_stiffness();
  for (int i = 0; i < m; ++i) elastic_force_(3 + i) = stiffness(i) * q(3 + i);
  // S = R - C D^{-1} C^T is symmetric; it is positive definite exactly
  // when its leading minors are (Sylvester), and then its 3 x 3 inverse by
  // cofactors is as accurate as a Cholesky solve at this size and cheaper.
  const Eigen::Matrix3d schur = body_.rigid - model_.schur_offset();
  const double minor2 = schur(0, 0) * schur(1, 1) - schur(0, 1) * schur(1, 0);
  const double determinant = schur.determinant();
  if (!(schur(0, 0) > 0.0 && minor2 > 0.0 && determinant > 0.0))
    throw NumericalFailure("resistance matrix is not positive definite (singular)", t,
                           std::vector<double>(q.data(), q.data() + q.size()));
  schur_inverse_ = schur.inverse();
  assembled_ = true;
}

// x = M^{-1} b = T M_body^{-1} T^T b with M_body = [R C; C^T D]:
//   S x_r = b_r - C D^{-1} b_m,  x_m = D^{-1} b_m - (C D^{-1})^T x_r,
// S = R - C D^{-1} C^T factored by assemble(), C D^{-1} and D^{-1} constant.
void ModalArcWorkspace::solve(const double* b, double* x) const {
  FIBREFLOW_EXPECTS(assembled_, "solve needs assemble() first");
  FIBREFLOW_EXPECTS(detail::disjoint(b, x, model_.dof()), "solve: b and x may not alias");
  const int m = model_.modes();
  const double c = body_.cos_phi, s = body_.sin_phi;
  const double* coupling_inverse = model_.coupling_times_modal_inverse().data();  // 3 x m
  const double* modal_inverse = model_.modal_block_inverse().data();              // m x m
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

}  // namespace

Eigen::VectorXd ModalArcModel::state_scale() const {
  Eigen::VectorXd scale = Eigen::VectorXd::Constant(dof(), length());
  scale(2) = 1.0;
  return scale;
}

// phi; the modes' amplitudes are the shape's own, and the position is
// left against its own value (docs/numerics.md#the-scaled-state).
std::vector<int> ModalArcModel::orientation_coordinates() const {
  return {2};
}

std::vector<std::string> ModalArcModel::state_names() const {
  std::vector<std::string> names{"X_m", "Y_m", "phi_rad"};
  for (int i = 1; i <= modes(); ++i) names.push_back("eta_" + std::to_string(i) + "_m");
  return names;
}

Eigen::VectorXd ModalArcModel::rest_state(const Eigen::Vector3d& placement) const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(dof());
  q.head<3>() = placement;
  return q;
}

Eigen::VectorXd ModalArcModel::state(const Eigen::Vector3d& placement,
                                     const std::vector<double>& amplitudes) const {
  if (static_cast<int>(amplitudes.size()) != modes())
    throw InputError(fmt::format("modal amplitudes: expected {} (one per mode), got {}", modes(),
                                 amplitudes.size()));
  Eigen::VectorXd q = rest_state(placement);
  q.tail(modes()) = Eigen::Map<const Eigen::VectorXd>(amplitudes.data(), modes());
  return q;
}

Eigen::VectorXd ModalArcModel::placed(const Eigen::VectorXd& q,
                                      const Eigen::Vector3d& placement) const {
  Eigen::VectorXd moved = q;
  moved.head<3>() = placement;
  return moved;
}

std::unique_ptr<PointSampler> ModalArcModel::make_sampler(
    const Eigen::VectorXd& arc_lengths) const {
  return std::make_unique<ModalArcSampler>(*this, arc_lengths);
}

Eigen::Vector4d ModalArcModel::bounding_box(const Eigen::VectorXd& q) const {
  const double widen = q.tail(modes()).cwiseAbs().sum();
  const double half_x = 0.5 * (rest_box_(1) - rest_box_(0)) + widen;
  const double half_y = 0.5 * (rest_box_(3) - rest_box_(2)) + widen;
  const double mid_x = 0.5 * (rest_box_(0) + rest_box_(1));
  const double mid_y = 0.5 * (rest_box_(2) + rest_box_(3));
  const double c = std::cos(q(2)), s = std::sin(q(2));
  const double centre_x = q(0) + c * mid_x - s * mid_y;
  const double centre_y = q(1) + s * mid_x + c * mid_y;
  const double extent_x = std::abs(c) * half_x + std::abs(s) * half_y;
  const double extent_y = std::abs(s) * half_x + std::abs(c) * half_y;
  return {centre_x - extent_x, centre_x + extent_x, centre_y - extent_y, centre_y + extent_y};
}

namespace {

// A point's move from a to b less that of the reference point X: the turn
// (by at most |dphi| times its distance from X) and the modes' change.
double turn_and_bend(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double rest_reach,
                     int modes) {
  return std::abs(b(2) - a(2)) * (rest_reach + b.tail(modes).cwiseAbs().sum()) +
         (b.tail(modes) - a.tail(modes)).cwiseAbs().sum();
}

}  // namespace

double ModalArcModel::displacement_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  return (b.head<2>() - a.head<2>()).norm() + turn_and_bend(a, b, rest_reach_, modes());
}

Eigen::Vector2d ModalArcModel::axis_displacement_bounds(const Eigen::VectorXd& a,
                                                        const Eigen::VectorXd& b) const {
  return (b.head<2>() - a.head<2>()).cwiseAbs().array() + turn_and_bend(a, b, rest_reach_, modes());
}

std::unique_ptr<FibreWorkspace> ModalArcModel::make_workspace() const {
  return std::make_unique<ModalArcWorkspace>(*this);
}

}  // namespace fibreflow

namespace fibreflow {

std::shared_ptr<const FibreModel> ModalArcModel::reweighted(
    const ResistanceCoefficients& coefficients) const {
  return std::make_shared<ModalArcModel>(properties_, coefficients, quadrature_);
}

void ModalArcModel::node_kinematics(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                                    NodeKinematics& out) const {
  const int N = quadrature_points(), n = dof(), m = modes();
  out.weights = weights_;
  out.points.resize(2, N);
  out.tangents.resize(2, N);
  out.convective.resize(2, N);
  out.jacobian.setZero(2 * N, n);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(N), rate = Eigen::VectorXd::Zero(N);
  if (m > 0) {
    u.noalias() = basis_.transpose() * q.tail(m);
    rate.noalias() = basis_.transpose() * qdot.tail(m);
  }
  const Eigen::Matrix2d rot = rotation(q(2));
  const Vec2 origin(q(0), q(1));
  const double spin = qdot(2);
  for (int k = 0; k < N; ++k) {
    const Vec2 arm = rot * (rest_positions_.col(k) + u(k) * rest_normals_.col(k));
    const Vec2 normal = rot * rest_normals_.col(k);
    out.points.col(k) = origin + arm;
    out.tangents.col(k) = rot * rest_tangents_.col(k);
    out.jacobian(2 * k, 0) = 1.0;
    out.jacobian(2 * k + 1, 1) = 1.0;
    out.jacobian(2 * k, 2) = -arm.y();
    out.jacobian(2 * k + 1, 2) = arm.x();
    for (int i = 0; i < m; ++i) {
      out.jacobian(2 * k, 3 + i) = basis_(i, k) * normal.x();
      out.jacobian(2 * k + 1, 3 + i) = basis_(i, k) * normal.y();
    }
    out.convective.col(k) =
        -spin * spin * arm + 2.0 * spin * rate(k) * Vec2(-normal.y(), normal.x());
  }
}

}  // namespace fibreflow
