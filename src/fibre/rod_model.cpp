#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/base/contracts.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {
namespace {

using Mat2 = Eigen::Matrix2d;

Mat2 outer(const Vec2& a, const Vec2& b) {
  return a * b.transpose();
}

// The two Gauss points of a segment, as offsets from its start in units of
// h, and their weight in units of h.
constexpr double gauss_low = 0.5 - 0.28867513459481287;  // 1/2 - 1/(2 sqrt 3)
constexpr double gauss_high = 0.5 + 0.28867513459481287;
constexpr double gauss_weight = 0.5;

/// The rod's equations of one state (rod_model.hpp). Segment k has centre
/// velocity V_k and rate of turn omega_k = thetadot_k; its resistance in
/// its own frame is diag(k_t h, k_n h, k_n h^3/12) (exact for two Gauss
/// points and a straight segment). Joint i (1..N-1) ties the end of
/// segment i-1 to the start of segment i:
///   C_i v = V_{i-1} + (h/2) omega_{i-1} n_{i-1} - V_i + (h/2) omega_i n_i = 0,
/// with multiplier lambda_i. D v = w + C^T lambda and C v = 0 give
/// S lambda = -C D^{-1} w with S = C D^{-1} C^T block tridiagonal:
///   S_ii = A_{i-1} + A_i,  A_k = t t^T/(k_t h) + 4 n n^T/(k_n h),
///   S_{i,i+1} = -B_i,      B_k = t t^T/(k_t h) - 2 n n^T/(k_n h),
/// factored once per state (block LDL^T), solved per right-hand side.
/// A generalized force b is the wrench of (b_X, b_Y) applied at s = 0 and
/// torque b_theta_k on segment k, since J^T of that wrench is b.
class RodWorkspace final : public FibreWorkspace {
 public:
  explicit RodWorkspace(const RodModel& model);
  void assemble(const Eigen::VectorXd& q, double t, const FlowField& flow) override;
  const Eigen::VectorXd& fluid_force() const override { return fluid_force_; }
  const Eigen::VectorXd& elastic_force() const override { return elastic_force_; }
  void solve(const double* b, double* x) const override;
  void residual_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double t,
                         const FlowField& flow, Eigen::MatrixXd& B) override;
  Eigen::MatrixXd resistance_matrix() const override;

 private:
  const RodModel& model_;
  const int N_, mid_;
  const double h_, kn_, kt_;
  Eigen::VectorXd cos_, sin_;
  Eigen::Matrix2Xd gauss_points_, velocities_;
  Eigen::Matrix4Xd gradients_;
  LookupHints hints_;  // where the flow found the Gauss points last time
  Eigen::VectorXd fluid_force_, elastic_force_;
  // Factor of S: the pivots' inverses, joint i at column i - 1.
  std::vector<Mat2> pivot_inverse_;
  // Scratch of solve() (a workspace belongs to one thread).
  mutable Eigen::Matrix2Xd joint_rhs_;
  mutable Eigen::Matrix3Xd free_;  // D^{-1} w per segment: (V, omega)
  // Scratch of residual_jacobian(), per segment.
  std::vector<Mat2> sum_a_, in1_a_, in2_a_, out_a_, c_;
  Eigen::Matrix2Xd sum_f_, in1_f_, out_f_, sum_e_, in1_e_;
  std::vector<Mat2> out_c_, p_a_, p_c_;
  bool assembled_ = false;  // a state is assembled and S factored

  void geometry(const Eigen::VectorXd& q);
  Vec2 t(int k) const { return {cos_(k), sin_(k)}; }
  Vec2 n(int k) const { return {-sin_(k), cos_(k)}; }
  // The signed offset alpha of Gauss point p (0 or 1) of segment k from the
  // joint s = 0 side: a_gk.
  double alpha(int k, int p) const {
    const double offset = (p == 0 ? gauss_low : gauss_high) * h_;
    return k >= mid_ ? offset : offset - h_;
  }
  double ell(int k) const { return k >= mid_ ? h_ : -h_; }
};

RodWorkspace::RodWorkspace(const RodModel& model)
    : model_(model),
      N_(model.segments()),
      mid_(model.segments() / 2),
      h_(model.segment_length()),
      kn_(model.resistance().normal),
      kt_(model.resistance().tangential),
      cos_(N_),
      sin_(N_),
      gauss_points_(2, 2 * N_),
      velocities_(2, 2 * N_),
      gradients_(4, 2 * N_),
      fluid_force_(N_ + 2),
      elastic_force_(N_ + 2),
      pivot_inverse_(N_ - 1),
      joint_rhs_(2, N_ - 1),
      free_(3, N_),
      sum_a_(N_),
      in1_a_(N_),
      in2_a_(N_),
      out_a_(N_),
      c_(N_),
      sum_f_(2, N_),
      in1_f_(2, N_),
      out_f_(2, N_),
      sum_e_(2, N_),
      in1_e_(2, N_),
      out_c_(N_),
      p_a_(N_),
      p_c_(N_) {}

void RodWorkspace::geometry(const Eigen::VectorXd& q) {
  for (int k = 0; k < N_; ++k) {
    cos_(k) = std::cos(q(2 + k));
    sin_(k) = std::sin(q(2 + k));
  }
  // Joints outward from R(0) = (X, Y); each segment's two Gauss points.
  Vec2 joint(q(0), q(1));
  for (int k = mid_; k < N_; ++k) {
    gauss_points_.col(2 * k) = joint + gauss_low * h_ * t(k);
    gauss_points_.col(2 * k + 1) = joint + gauss_high * h_ * t(k);
    joint += h_ * t(k);
  }
  joint = Vec2(q(0), q(1));
  for (int k = mid_ - 1; k >= 0; --k) {
    joint -= h_ * t(k);
    gauss_points_.col(2 * k) = joint + gauss_low * h_ * t(k);
    gauss_points_.col(2 * k + 1) = joint + gauss_high * h_ * t(k);
  }
}

void RodWorkspace::assemble(const Eigen::VectorXd& q, double time, const FlowField& flow) {
  FIBREFLOW_EXPECTS(q.size() == model_.dof(), "assemble: q has the model's dof() entries");
  assembled_ = false;
  geometry(q);
  flow.tracked_velocities(gauss_points_, time, velocities_, &hints_);
  // F = J^T f with f_g = w K_k U_g: F_X = sum f, F_theta_j = n_j . Phi_j,
  // Phi_j = sum_g a_gj f_g, summed outward from each end toward s = 0.
  const double w = gauss_weight * h_;
  Vec2 total = Vec2::Zero();
  auto segment_forces = [&](int k, Vec2& sum, Vec2& moment) {
    sum.setZero();
    moment.setZero();
    for (int p = 0; p < 2; ++p) {
      const Vec2 U = velocities_.col(2 * k + p);
      const Vec2 f = w * (kn_ * n(k).dot(U) * n(k) + kt_ * t(k).dot(U) * t(k));
      sum += f;
      moment += alpha(k, p) * f;
    }
  };
  Vec2 outward = Vec2::Zero(), sum, moment;
  for (int k = N_ - 1; k >= mid_; --k) {
    segment_forces(k, sum, moment);
    fluid_force_(2 + k) = n(k).dot(h_ * outward + moment);
    outward += sum;
  }
  total += outward;
  outward.setZero();
  for (int k = 0; k < mid_; ++k) {
    segment_forces(k, sum, moment);
    fluid_force_(2 + k) = n(k).dot(-h_ * outward + moment);
    outward += sum;
  }
  total += outward;
  fluid_force_(0) = total.x();
  fluid_force_(1) = total.y();

  // dE/dtheta_k = m_k - m_{k+1}, m_i = (EI/h)(theta_i - theta_{i-1} - Delta_i).
  const double stiffness = model_.bending_stiffness() / h_;
  const Eigen::VectorXd& turns = model_.rest_turns();
  elastic_force_.setZero();
  for (int i = 1; i < N_; ++i) {
    const double moment_i = stiffness * (q(2 + i) - q(1 + i) - turns(i - 1));
    elastic_force_(2 + i) += moment_i;
    elastic_force_(1 + i) -= moment_i;
  }

  // Block LDL^T of S, pivots from joint 1 outward.
  Mat2 previous_inverse = Mat2::Zero();
  for (int i = 1; i < N_; ++i) {
    const Vec2 ta = t(i - 1), na = n(i - 1), tb = t(i), nb = n(i);
    Mat2 pivot = outer(ta, ta) / (kt_ * h_) + 4.0 * outer(na, na) / (kn_ * h_) +
                 outer(tb, tb) / (kt_ * h_) + 4.0 * outer(nb, nb) / (kn_ * h_);
    if (i > 1) {
      const Mat2 coupling = outer(ta, ta) / (kt_ * h_) - 2.0 * outer(na, na) / (kn_ * h_);
      pivot -= coupling * previous_inverse * coupling;
    }
    const double determinant = pivot.determinant();
    if (!(pivot(0, 0) > 0.0 && determinant > 0.0) || !std::isfinite(determinant))
      throw NumericalFailure("resistance matrix is not positive definite (singular)", time,
                             std::vector<double>(q.data(), q.data() + q.size()));
    previous_inverse = pivot.inverse();
    pivot_inverse_[i - 1] = previous_inverse;
  }
  assembled_ = true;
}

void RodWorkspace::solve(const double* b, double* x) const {
  FIBREFLOW_EXPECTS(assembled_, "solve needs assemble() first");
  FIBREFLOW_EXPECTS(detail::disjoint(b, x, model_.dof()), "solve: b and x may not alias");
  // The wrench of b, then each segment's free velocity D^{-1} w.
  for (int k = 0; k < N_; ++k) {
    Vec2 force = Vec2::Zero();
    double torque = b[2 + k];
    if (k == mid_) {
      force = Vec2(b[0], b[1]);
      torque -= 0.5 * h_ * n(k).dot(force);  // applied at the segment's start
    }
    const Vec2 V = t(k).dot(force) / (kt_ * h_) * t(k) + n(k).dot(force) / (kn_ * h_) * n(k);
    free_.col(k) << V, 12.0 * torque / (kn_ * h_ * h_ * h_);
  }
  // -C u, joint by joint, and the forward sweep.
  for (int i = 1; i < N_; ++i) {
    const Vec2 end_before = free_.col(i - 1).head<2>() + 0.5 * h_ * free_(2, i - 1) * n(i - 1);
    const Vec2 start_after = free_.col(i).head<2>() - 0.5 * h_ * free_(2, i) * n(i);
    Vec2 y = start_after - end_before;
    if (i > 1) {
      const Mat2 coupling =
          outer(t(i - 1), t(i - 1)) / (kt_ * h_) - 2.0 * outer(n(i - 1), n(i - 1)) / (kn_ * h_);
      y += coupling * (pivot_inverse_[i - 2] * joint_rhs_.col(i - 2));
    }
    joint_rhs_.col(i - 1) = y;
  }
  // Back substitution: lambda_i = P_i^{-1} (y_i + B_i lambda_{i+1}).
  Vec2 next = Vec2::Zero();
  for (int i = N_ - 1; i >= 1; --i) {
    Vec2 y = joint_rhs_.col(i - 1);
    if (i < N_ - 1) {
      const Mat2 coupling = outer(t(i), t(i)) / (kt_ * h_) - 2.0 * outer(n(i), n(i)) / (kn_ * h_);
      y += coupling * next;
    }
    next = pivot_inverse_[i - 1] * y;
    joint_rhs_.col(i - 1) = next;  // lambda_i
  }
  // v_k = u_k + D^{-1} (C^T lambda)_k: force lambda_{k+1} - lambda_k,
  // torque (h/2) n_k . (lambda_{k+1} + lambda_k).
  for (int k = 0; k < N_; ++k) {
    const Vec2 before = k > 0 ? Vec2(joint_rhs_.col(k - 1)) : Vec2::Zero();
    const Vec2 after = k + 1 < N_ ? Vec2(joint_rhs_.col(k)) : Vec2::Zero();
    const Vec2 force = after - before;
    const double torque = 0.5 * h_ * n(k).dot(after + before);
    free_.col(k).head<2>() +=
        t(k).dot(force) / (kt_ * h_) * t(k) + n(k).dot(force) / (kn_ * h_) * n(k);
    free_(2, k) += 12.0 * torque / (kn_ * h_ * h_ * h_);
    x[2 + k] = free_(2, k);
  }
  const Vec2 anchor = free_.col(mid_).head<2>() - 0.5 * h_ * free_(2, mid_) * n(mid_);
  x[0] = anchor.x();
  x[1] = anchor.y();
}

Eigen::MatrixXd RodWorkspace::resistance_matrix() const {
  // M = sum_g w J_g^T K J_g, J_g = [I, a_gj n_j].
  const int n_dof = N_ + 2;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n_dof, n_dof);
  const double w = gauss_weight * h_;
  Eigen::Matrix2Xd J(2, n_dof);
  for (int k = 0; k < N_; ++k) {
    const Mat2 K = kn_ * outer(n(k), n(k)) + kt_ * outer(t(k), t(k));
    for (int p = 0; p < 2; ++p) {
      J.setZero();
      J.leftCols<2>().setIdentity();
      if (k >= mid_) {
        for (int j = mid_; j < k; ++j) J.col(2 + j) = h_ * n(j);
      } else {
        for (int j = k + 1; j < mid_; ++j) J.col(2 + j) = -h_ * n(j);
      }
      J.col(2 + k) = alpha(k, p) * n(k);
      M += w * J.transpose() * K * J;
    }
  }
  return M;
}

// The residual r = J^T f - dE/dq, f_g = w K_k (U_g - V_g), differentiated at
// fixed qdot (docs/rod-model.md#jacobian). With A_g = w K G_g, C_g = w K,
// e_g = w dK/dtheta_k (U - V) = w (k_t - k_n) ((t.g) n + (n.g) t):
//   dr_X/dX = sum A_g,
//   dr_X/dtheta_l = P^A_l n_l + thetadot_l P^C_l t_l + sum_{g in l} e_g,
//   dr_theta_j/dX = n_j^T P^A_j,
//   dr_theta_j/dtheta_l = delta_jl (-t_j . Phi_j) + n_j^T S^A_jl n_l
//                         + thetadot_l n_j^T S^C_jl t_l + n_j . sum_{g in l} a_gj e_g - H_jl,
// P_l = sum_g a_gl X_g, S_jl = sum_g a_gj a_gl X_g, Phi_j = sum_g a_gj f_g,
// H the (tridiagonal) Hessian of E. a_gj a_gl vanishes unless g lies on
// segment l or beyond (away from s = 0) and j lies between s = 0 and l, so
// S_jl = ell_j P_l when j is nearer s = 0 than l, the transpose case
// likewise, and S_jj = h^2 (outward sum) + sum_{g in j} a_gj^2 X_g.
void RodWorkspace::residual_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                                     double time, const FlowField& flow, Eigen::MatrixXd& B) {
  FIBREFLOW_EXPECTS(q.size() == model_.dof() && qdot.size() == model_.dof(),
                    "residual_jacobian: q and qdot have the model's dof() entries");
  geometry(q);
  flow.tracked_samples(gauss_points_, time, velocities_, gradients_, &hints_);
  const double w = gauss_weight * h_;
  // Velocities of the Gauss points, outward from s = 0.
  auto point_velocity = [&](int k, int p, const Vec2& start_velocity) {
    const double offset = (p == 0 ? gauss_low : gauss_high) * h_;
    return Vec2(start_velocity + offset * qdot(2 + k) * n(k));
  };
  auto per_segment = [&](int k, const Vec2& start_velocity) {
    const Mat2 K = kn_ * outer(n(k), n(k)) + kt_ * outer(t(k), t(k));
    c_[k] = w * K;
    sum_a_[k].setZero();
    in1_a_[k].setZero();
    in2_a_[k].setZero();
    sum_f_.col(k).setZero();
    in1_f_.col(k).setZero();
    sum_e_.col(k).setZero();
    in1_e_.col(k).setZero();
    for (int p = 0; p < 2; ++p) {
      const int g = 2 * k + p;
      const Mat2 G = Eigen::Map<const Mat2>(gradients_.col(g).data());
      const Vec2 slip = Vec2(velocities_.col(g)) - point_velocity(k, p, start_velocity);
      const Mat2 A = w * K * G;
      const Vec2 f = w * K * slip;
      const Vec2 e = w * (kt_ - kn_) * (t(k).dot(slip) * n(k) + n(k).dot(slip) * t(k));
      const double a = alpha(k, p);
      sum_a_[k] += A;
      in1_a_[k] += a * A;
      in2_a_[k] += a * a * A;
      sum_f_.col(k) += f;
      in1_f_.col(k) += a * f;
      sum_e_.col(k) += e;
      in1_e_.col(k) += a * e;
    }
  };
  Vec2 start_velocity(qdot(0), qdot(1));
  for (int k = mid_; k < N_; ++k) {
    per_segment(k, start_velocity);
    start_velocity += h_ * qdot(2 + k) * n(k);
  }
  start_velocity = Vec2(qdot(0), qdot(1));
  for (int k = mid_ - 1; k >= 0; --k) {
    start_velocity -= h_ * qdot(2 + k) * n(k);
    per_segment(k, start_velocity);
  }
  // Outward sums (segments beyond k on its side). For C = w K each
  // segment's sum over its two points is 2 w K; its in-segment moments are
  // w K sum_p alpha and w K sum_p alpha^2.
  Mat2 all_a = Mat2::Zero();
  {
    Mat2 acc_a = Mat2::Zero();
    Vec2 acc_f = Vec2::Zero();
    for (int k = N_ - 1; k >= mid_; --k) {
      out_a_[k] = acc_a;
      out_f_.col(k) = acc_f;
      acc_a += sum_a_[k];
      acc_f += sum_f_.col(k);
    }
    all_a += acc_a;
    acc_a.setZero();
    acc_f.setZero();
    for (int k = 0; k < mid_; ++k) {
      out_a_[k] = acc_a;
      out_f_.col(k) = acc_f;
      acc_a += sum_a_[k];
      acc_f += sum_f_.col(k);
    }
    all_a += acc_a;
  }
  // Outward sums of C are sums of 2 w K_m over the segments m beyond k.
  std::vector<Mat2>& out_c = out_c_;
  {
    Mat2 acc = Mat2::Zero();
    for (int k = N_ - 1; k >= mid_; --k) {
      out_c[k] = acc;
      acc += 2.0 * c_[k];
    }
    acc.setZero();
    for (int k = 0; k < mid_; ++k) {
      out_c[k] = acc;
      acc += 2.0 * c_[k];
    }
  }
  auto moments_c = [&](int k, int power) {
    double sum = 0.0;
    for (int p = 0; p < 2; ++p) sum += power == 1 ? alpha(k, p) : alpha(k, p) * alpha(k, p);
    return sum;
  };
  const int n_dof = N_ + 2;
  B.resize(n_dof, n_dof);
  B.topLeftCorner<2, 2>() = all_a;
  std::vector<Mat2>& p_a = p_a_;
  std::vector<Mat2>& p_c = p_c_;
  for (int l = 0; l < N_; ++l) {
    p_a[l] = ell(l) * out_a_[l] + in1_a_[l];
    p_c[l] = ell(l) * out_c[l] + moments_c(l, 1) * c_[l];
    B.block<2, 1>(0, 2 + l) = p_a[l] * n(l) + qdot(2 + l) * p_c[l] * t(l) + sum_e_.col(l);
    B.block<1, 2>(2 + l, 0) = n(l).transpose() * p_a[l];
  }
  auto same_side = [&](int j, int l) { return (j >= mid_) == (l >= mid_); };
  auto nearer = [&](int j, int l) { return j >= mid_ ? j < l : j > l; };
  for (int l = 0; l < N_; ++l) {
    for (int j = 0; j < N_; ++j) {
      double value = 0.0;
      if (j == l) {
        const Vec2 phi = ell(j) * out_f_.col(j) + in1_f_.col(j);
        const Mat2 s_a = h_ * h_ * out_a_[j] + in2_a_[j];
        const Mat2 s_c = h_ * h_ * out_c[j] + moments_c(j, 2) * c_[j];
        value = -t(j).dot(phi) + n(j).dot(s_a * n(j)) + qdot(2 + j) * n(j).dot(s_c * t(j)) +
                n(j).dot(in1_e_.col(j));
      } else if (same_side(j, l) && nearer(j, l)) {
        value = ell(j) * (n(j).dot(p_a[l] * n(l)) + qdot(2 + l) * n(j).dot(p_c[l] * t(l)) +
                          n(j).dot(sum_e_.col(l)));
      } else if (same_side(j, l)) {
        value = ell(l) * (n(j).dot(p_a[j] * n(l)) + qdot(2 + l) * n(j).dot(p_c[j] * t(l)));
      }
      B(2 + j, 2 + l) = value;
    }
  }
  const double stiffness = model_.bending_stiffness() / h_;
  for (int i = 1; i < N_; ++i) {
    B(2 + i, 2 + i) -= stiffness;
    B(1 + i, 1 + i) -= stiffness;
    B(2 + i, 1 + i) += stiffness;
    B(1 + i, 2 + i) += stiffness;
  }
}

/// Points at fixed arc lengths: each one's segment and offset found once.
/// Holds its own copy of the layout (a sampler may outlive no model, but
/// is handed around by copies of FibreSamples).
class RodSampler final : public PointSampler {
 public:
  RodSampler(const RodModel& model, const Eigen::VectorXd& arc_lengths)
      : segments_(model.segments()), h_(model.segment_length()) {
    for (Eigen::Index k = 0; k < arc_lengths.size(); ++k)
      where_.push_back(model.locate(arc_lengths(k)));
  }
  void points(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const override {
    thread_local Eigen::Matrix2Xd joints;  // scratch, kept between calls
    const int mid = segments_ / 2;
    joints.resize(2, segments_ + 1);
    joints.col(mid) = Vec2(q(0), q(1));
    for (int k = mid; k < segments_; ++k)
      joints.col(k + 1) = joints.col(k) + h_ * Vec2(std::cos(q(2 + k)), std::sin(q(2 + k)));
    for (int k = mid - 1; k >= 0; --k)
      joints.col(k) = joints.col(k + 1) - h_ * Vec2(std::cos(q(2 + k)), std::sin(q(2 + k)));
    out.resize(2, static_cast<Eigen::Index>(where_.size()));
    for (std::size_t k = 0; k < where_.size(); ++k) {
      const auto [segment, offset] = where_[k];
      const double angle = q(2 + segment);
      out.col(static_cast<Eigen::Index>(k)) =
          joints.col(segment) + offset * Vec2(std::cos(angle), std::sin(angle));
    }
  }

 private:
  int segments_;
  double h_;
  std::vector<std::pair<int, double>> where_;
};

}  // namespace

RodModel::RodModel(RodProperties properties, ResistanceCoefficients resistance)
    : properties_(std::move(properties)),
      resistance_(resistance),
      length_(properties_.rest_shape.length),
      segments_(properties_.segments) {
  if (segments_ < 2 || segments_ % 2 != 0 || segments_ > 4096)
    throw InputError("the rod needs an even number of segments in [2, 4096]");
  if (!(length_ > 0.0) || !std::isfinite(length_))
    throw InputError("fibre length must be positive");
  require_fibre_material(properties_.bending_stiffness, properties_.diameter, resistance_);
  h_ = length_ / segments_;
  rest_angles_ = segment_rest_angles(properties_.rest_shape, segments_);
  rest_turns_ = rest_angles_.tail(segments_ - 1) - rest_angles_.head(segments_ - 1);
}

Eigen::VectorXd RodModel::state_scale() const {
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(dof());
  scale(0) = scale(1) = length_;
  return scale;
}

// None: turning the frame shifts every segment's angle alike, but the
// angles also carry the bending (in their differences), whose relative
// accuracy needs each angle's error relative to its own value.
std::vector<int> RodModel::orientation_coordinates() const {
  return {};
}

std::vector<std::string> RodModel::state_names() const {
  std::vector<std::string> names{"X_m", "Y_m"};
  for (int k = 1; k <= segments_; ++k) names.push_back("theta_" + std::to_string(k) + "_rad");
  return names;
}

Eigen::VectorXd RodModel::rest_state(const Eigen::Vector3d& placement) const {
  Eigen::VectorXd q(dof());
  q(0) = placement(0);
  q(1) = placement(1);
  q.tail(segments_) = rest_angles_.array() + placement(2);
  return q;
}

Eigen::Vector3d RodModel::placement(const Eigen::VectorXd& q) const {
  return {q(0), q(1), (q.tail(segments_) - rest_angles_).mean()};
}

Eigen::VectorXd RodModel::placed(const Eigen::VectorXd& q, const Eigen::Vector3d& to) const {
  Eigen::VectorXd moved = q;
  moved(0) = to(0);
  moved(1) = to(1);
  moved.tail(segments_).array() += to(2) - placement(q)(2);
  return moved;
}

std::pair<int, double> RodModel::locate(double s) const {
  const double from_start = s + 0.5 * length_;
  int k = static_cast<int>(std::floor(from_start / h_));
  if (s == 0.0) k = segments_ / 2;
  k = std::clamp(k, 0, segments_ - 1);
  return {k, from_start - k * h_};
}

void RodModel::joints(const Eigen::VectorXd& q, Eigen::Matrix2Xd& out) const {
  const int mid = segments_ / 2;
  out.resize(2, segments_ + 1);
  out.col(mid) = Vec2(q(0), q(1));
  for (int k = mid; k < segments_; ++k)
    out.col(k + 1) = out.col(k) + h_ * Vec2(std::cos(q(2 + k)), std::sin(q(2 + k)));
  for (int k = mid - 1; k >= 0; --k)
    out.col(k) = out.col(k + 1) - h_ * Vec2(std::cos(q(2 + k)), std::sin(q(2 + k)));
}

Vec2 RodModel::point(const Eigen::VectorXd& q, double s) const {
  const auto [segment, offset] = locate(s);
  Eigen::Matrix2Xd joint;
  joints(q, joint);
  return joint.col(segment) + offset * Vec2(std::cos(q(2 + segment)), std::sin(q(2 + segment)));
}

std::unique_ptr<PointSampler> RodModel::make_sampler(const Eigen::VectorXd& arc_lengths) const {
  return std::make_unique<RodSampler>(*this, arc_lengths);
}

Vec2 RodModel::centroid(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd joint;
  joints(q, joint);
  // Each straight segment's centroid is its middle.
  return 0.5 *
         (joint.leftCols(segments_).rowwise().sum() + joint.rightCols(segments_).rowwise().sum()) /
         segments_;
}

double RodModel::elastic_energy(const Eigen::VectorXd& q) const {
  double energy = 0.0;
  for (int i = 1; i < segments_; ++i) {
    const double bend = q(2 + i) - q(1 + i) - rest_turns_(i - 1);
    energy += bend * bend;
  }
  return 0.5 * properties_.bending_stiffness / h_ * energy;
}

Eigen::VectorXd RodModel::generalized_point_force(const Eigen::VectorXd& q, double s,
                                                  const Vec2& P) const {
  const auto [segment, offset] = locate(s);
  const int mid = segments_ / 2;
  Eigen::VectorXd Q = Eigen::VectorXd::Zero(dof());
  Q(0) = P.x();
  Q(1) = P.y();
  auto add = [&](int j, double a) {
    Q(2 + j) = a * (-std::sin(q(2 + j)) * P.x() + std::cos(q(2 + j)) * P.y());
  };
  if (segment >= mid) {
    for (int j = mid; j < segment; ++j) add(j, h_);
    add(segment, offset);
  } else {
    for (int j = segment + 1; j < mid; ++j) add(j, -h_);
    add(segment, offset - h_);
  }
  return Q;
}

Eigen::Vector4d RodModel::bounding_box(const Eigen::VectorXd& q) const {
  Eigen::Matrix2Xd joint;
  joints(q, joint);
  return {joint.row(0).minCoeff(), joint.row(0).maxCoeff(), joint.row(1).minCoeff(),
          joint.row(1).maxCoeff()};
}

double RodModel::turning_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  const int mid = segments_ / 2;
  const Eigen::VectorXd turn = (b.tail(segments_) - a.tail(segments_)).cwiseAbs();
  return h_ * std::max(turn.head(mid).sum(), turn.tail(segments_ - mid).sum());
}

double RodModel::displacement_bound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  return (b.head<2>() - a.head<2>()).norm() + turning_bound(a, b);
}

Eigen::Vector2d RodModel::axis_displacement_bounds(const Eigen::VectorXd& a,
                                                   const Eigen::VectorXd& b) const {
  return (b.head<2>() - a.head<2>()).cwiseAbs().array() + turning_bound(a, b);
}

Eigen::VectorXd RodModel::contact_samples(int) const {
  return Eigen::VectorXd::LinSpaced(segments_ + 1, -0.5 * length_, 0.5 * length_);
}

Vec2 RodModel::rest_tangent(double s) const {
  const double angle = rest_angles_(locate(s).first);
  return {std::cos(angle), std::sin(angle)};
}

std::unique_ptr<FibreWorkspace> RodModel::make_workspace() const {
  return std::make_unique<RodWorkspace>(*this);
}

}  // namespace fibreflow

namespace fibreflow {

Eigen::VectorXd RodModel::elastic_force(const Eigen::VectorXd& q) const {
  // dE/dtheta_k = m_k - m_{k+1}, m_i = (EI/h)(theta_i - theta_{i-1} - Delta_i).
  Eigen::VectorXd force = Eigen::VectorXd::Zero(dof());
  const double stiffness = properties_.bending_stiffness / h_;
  for (int i = 1; i < segments_; ++i) {
    const double moment = stiffness * (q(2 + i) - q(1 + i) - rest_turns_(i - 1));
    force(2 + i) += moment;
    force(1 + i) -= moment;
  }
  return force;
}

std::shared_ptr<const FibreModel> RodModel::reweighted(
    const ResistanceCoefficients& coefficients) const {
  return std::make_shared<RodModel>(properties_, coefficients);
}

void RodModel::node_kinematics(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                               NodeKinematics& out) const {
  const int N = segments_, mid = N / 2, G = 2 * N;
  out.weights.setConstant(G, gauss_weight * h_);
  out.points.resize(2, G);
  out.tangents.resize(2, G);
  out.convective.resize(2, G);
  out.jacobian.setZero(2 * G, dof());
  Eigen::Matrix2Xd joint;
  joints(q, joint);
  Eigen::Matrix2Xd tangents(2, N);
  for (int j = 0; j < N; ++j) tangents.col(j) = Vec2(std::cos(q(2 + j)), std::sin(q(2 + j)));
  // Each segment's share of the points beyond it (away from s = 0): the
  // columns J_theta_j = a_j n_j and the centripetal -a_j thetadot_j^2 t_j.
  // The points of segment k take the columns h n_j of the segments j
  // between the middle joint and it (-h n_j inward of the middle), with
  // the centripetal terms summed in increasing j.
  Eigen::Matrix2Xd columns(2, N);      // +-h n_j
  Eigen::Matrix2Xd centripetal(2, N);  // h thetadot_j^2 t_j
  for (int j = 0; j < N; ++j) {
    const double sign = j >= mid ? 1.0 : -1.0;
    columns(0, j) = -sign * h_ * tangents(1, j);
    columns(1, j) = sign * h_ * tangents(0, j);
    const double w = h_ * qdot(2 + j) * qdot(2 + j);
    centripetal(0, j) = w * tangents(0, j);
    centripetal(1, j) = w * tangents(1, j);
  }
  Vec2 outward = Vec2::Zero();  // -(sum over j in [mid, k) of h thetadot_j^2 t_j)
  for (int k = 0; k < N; ++k) {
    int first = k + 1, last = mid;  // the columns j in [first, last)
    Vec2 convective = Vec2::Zero();
    if (k >= mid) {
      first = mid;
      last = k;
      if (k > mid) outward -= centripetal.col(k - 1);
      convective = outward;
    } else {
      for (int j = k + 1; j < mid; ++j) convective += centripetal.col(j);
    }
    const Vec2 t_k = tangents.col(k);
    const Vec2 n_k(-t_k.y(), t_k.x());
    for (int p = 0; p < 2; ++p) {
      const int g = 2 * k + p;
      const double offset = (p == 0 ? gauss_low : gauss_high) * h_;
      const double a = k >= mid ? offset : offset - h_;
      out.points.col(g) = joint.col(k) + offset * t_k;
      out.tangents.col(g) = t_k;
      out.jacobian(2 * g, 0) = 1.0;
      out.jacobian(2 * g + 1, 1) = 1.0;
      for (int j = first; j < last; ++j) {
        out.jacobian(2 * g, 2 + j) = columns(0, j);
        out.jacobian(2 * g + 1, 2 + j) = columns(1, j);
      }
      out.jacobian(2 * g, 2 + k) = a * n_k.x();
      out.jacobian(2 * g + 1, 2 + k) = a * n_k.y();
      out.convective.col(g) = convective - a * qdot(2 + k) * qdot(2 + k) * t_k;
    }
  }
}

}  // namespace fibreflow
