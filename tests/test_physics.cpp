// Physics checks of the fibre model (docs/model.md section 7): analytic limits,
// equivalences, balance laws and invariances, each with its tolerance.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <random>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/quadrature.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

using testing::make_model;
using testing::simulate;
using testing::uniform_times;
using testing::validation_length;
using testing::validation_peak_load;

constexpr double pi = std::numbers::pi;

IntegratorSettings tight(IntegrationMethod method = IntegrationMethod::rosenbrock4) {
  IntegratorSettings settings;
  settings.method = method;
  settings.relative_tolerance = 1e-12;
  settings.absolute_tolerance = 1e-14;
  return settings;
}

double cot(double angle) {
  return std::cos(angle) / std::sin(angle);
}

// ---- rigid rotation in simple shear (docs/model.md 7.3) -----------------------

class RigidShear : public ::testing::TestWithParam<IntegrationMethod> {};

TEST_P(RigidShear, FollowsCotPhiPlusGt) {
  // Local resistive-force theory gives dphi/dt = -G sin^2 phi for any k_n,
  // k_t, so cot phi(t) = cot phi(0) + G t exactly. Tolerance 1e-8 relative:
  // the integrator runs at 1e-12, and cot phi grows only to ~50.
  const double shear_rate = 100.0;
  for (const ResistanceCoefficients coefficients :
       {cox_coefficients(1e-3, validation_length, 3e-5), ResistanceCoefficients{5e-3, 1e-3}}) {
    FibreProperties properties{CircularArc::straight(validation_length), 3e-5, 1e-11, 0};
    auto model = std::make_shared<ModalArcModel>(properties, coefficients,
                                                 ModalArcModel::default_quadrature(0));
    auto flow = std::make_shared<SimpleShearFlow>(shear_rate, 0.0);
    Eigen::VectorXd q0(3);
    q0 << 1e-3, 2e-3, 80.0 * pi / 180.0;
    const auto trajectory =
        simulate(model, flow, q0, uniform_times(0.0, 0.5, 50), tight(GetParam()));
    for (std::size_t k = 0; k < trajectory.times.size(); ++k) {
      const double expected = cot(q0(2)) + shear_rate * trajectory.times[k];
      EXPECT_NEAR(cot(trajectory.states[k](2)) / expected, 1.0, 1e-8)
          << "t = " << trajectory.times[k];
    }
    // The midpoint is carried with the flow: X' = G Y, Y' = 0.
    EXPECT_NEAR(trajectory.states.back()(1), q0(1), 1e-12);
    EXPECT_NEAR(trajectory.states.back()(0), q0(0) + shear_rate * q0(1) * 0.5, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, RigidShear,
                         ::testing::Values(IntegrationMethod::cash_karp54,
                                           IntegrationMethod::dopri5,
                                           IntegrationMethod::rosenbrock4,
                                           IntegrationMethod::rodas4, IntegrationMethod::cvode_bdf,
                                           IntegrationMethod::ros4),
                         [](const auto& test_info) {
                           std::string name = to_string(test_info.param);
                           name.erase(std::remove(name.begin(), name.end(), '-'), name.end());
                           return name;
                         });

TEST(FlexibleShear, StraightFibreDoesNotBendInSimpleShear) {
  // In linear shear the normal load left after rigid rotation is linear in s
  // with zero mean and moment: nothing loads the modes (docs/model.md 7.3).
  auto model = make_model(validation_length, 0.0, 4);
  auto flow = std::make_shared<SimpleShearFlow>(100.0, 0.0);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0(2) = 1.0;
  const auto trajectory = simulate(model, flow, q0, uniform_times(0.0, 0.1, 10), tight());
  for (const auto& q : trajectory.states)
    EXPECT_LT(q.tail(4).cwiseAbs().maxCoeff(), 1e-13 * validation_length);  // rounding
}

// ---- exact straight limit --------------------------------------------------

TEST(StraightLimit, ZeroCurvatureMatchesTinyCurvature) {
  // kappa = 1e-6 /m on L = 3 mm moves points by kappa s^2 / 2 < 1.2e-12 m,
  // a relative change ~4e-10: the two runs must agree to 1e-9 relative,
  // which they can only if kappa = 0 is handled without cancellation.
  const double peak_velocity =
      validation_peak_load / make_model(validation_length, 0, 3)->resistance().normal;
  auto flow = std::make_shared<ValidationFlow>(peak_velocity, 0.0, validation_length);
  const auto times = uniform_times(0.0, 3e-3, 30);
  std::vector<testing::Trajectory> runs;
  for (double curvature : {0.0, 1e-6}) {
    auto model = make_model(validation_length, curvature, 3);
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
    q0(2) = pi / 2;
    runs.push_back(simulate(model, flow, q0, times, tight()));
  }
  auto straight = make_model(validation_length, 0.0, 3);
  auto curved = make_model(validation_length, 1e-6, 3);
  for (std::size_t k = 1; k < times.size(); ++k) {
    const double u0 = straight->midpoint_deflection(runs[0].states[k]);
    const double u1 = curved->midpoint_deflection(runs[1].states[k]);
    EXPECT_NEAR(u1 / u0, 1.0, 1e-9) << "t = " << times[k];
    for (double s : {-1.5e-3, -0.5e-3, 0.0, 0.7e-3, 1.5e-3}) {
      const Vec2 difference =
          straight->point(runs[0].states[k], s) - curved->point(runs[1].states[k], s);
      EXPECT_LT(difference.norm(), 1e-9 * validation_length);
    }
  }
}

TEST(StraightLimit, RestShapeIsExactAtZeroCurvature) {
  const CircularArc straight = CircularArc::straight(2.0);
  EXPECT_EQ(straight.position(0.7), Eigen::Vector2d(0.7, 0.0));
  EXPECT_EQ(straight.tangent(0.7), Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(straight.normal(0.7), Eigen::Vector2d(0.0, -1.0));
  // Small curvature: the rest shape's y uses 2 sin^2(a/2)/kappa, accurate to
  // rounding (relative 1e-15) where 1 - cos would lose all digits.
  const CircularArc tiny(2.0, 1e-9);
  EXPECT_NEAR(tiny.position(1.0).y() / (0.5e-9), 1.0, 1e-12);
}

// ---- curved fibres converge to the straight result (thesis 7.1.3) ----------

TEST(CurvedConvergence, ThesisArcsApproachTheStraightFibre) {
  // Arcs of the thesis, set up as it did: centre of curvature at (-r, 0),
  // theta = -alpha0/2, so the arc is vertical through the origin. Compared
  // with the straight fibre of the same length L = r alpha0 (the thesis's
  // r alpha0 are 3 mm only to 0.05 %, and the deflection goes as L^4): the
  // relative difference must fall as r grows (measured 2.0e-4, 2.7e-5,
  // 3.1e-7: roughly like alpha0) and at r = 22 m (alpha0 = 1.4e-4 rad) be
  // below 1e-6.
  struct Arc {
    double radius;
    double angle_deg;
  };
  const std::vector<Arc> arcs = {{85.9e-3, 2.0}, {343.8e-3, 0.5}, {22.0, 0.0078125}};
  double previous = 1.0;
  for (const Arc& arc : arcs) {
    const double alpha0 = arc.angle_deg * pi / 180.0;
    const double length = arc.radius * alpha0;
    double deflection[2];
    for (int curved = 0; curved < 2; ++curved) {
      auto model = make_model(length, curved ? 1.0 / arc.radius : 0.0, 3);
      const double peak_velocity = validation_peak_load / model->resistance().normal;
      auto flow = std::make_shared<ValidationFlow>(peak_velocity, 0.0, length);
      Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
      if (curved) {
        q0.head<3>() = placement_from_centre_of_curvature(model->properties().rest_shape,
                                                          Vec2(-arc.radius, 0.0), -alpha0 / 2);
      } else {
        q0(2) = pi / 2;
      }
      const auto trajectory = simulate(model, flow, q0, uniform_times(0.0, 0.02, 1), tight());
      deflection[curved] = model->midpoint_deflection(trajectory.states.back());
    }
    const double difference = std::abs(deflection[1] / deflection[0] - 1.0);
    EXPECT_LT(difference, previous) << "r = " << arc.radius;
    previous = difference;
  }
  EXPECT_LT(previous, 1e-6);
}

// ---- the two coordinate forms (docs/model.md 7.4) -------------------------------

TEST(CoordinateForms, CentreAndMidpointFormsGiveTheSamePoints) {
  // The thesis's R = R0 + (r + u)(cos(alpha + theta), sin(alpha + theta)),
  // alpha = kappa (s + L/2), written out independently, against the model's
  // midpoint form: equal to rounding (1e-12 of L) for any curvature.
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const double length = 3e-3;
  for (double alpha0 : {1e-4, 0.1, 0.5236, 2.0, pi}) {
    auto model = make_model(length, alpha0 / length, 4);
    const double kappa = alpha0 / length;
    const Vec2 centre(uniform(random) * 1e-3, uniform(random) * 1e-3);
    const double theta = uniform(random) * pi;
    Eigen::VectorXd q(model->dof());
    q.head<3>() = placement_from_centre_of_curvature(model->properties().rest_shape, centre, theta);
    for (int i = 0; i < 4; ++i) q(3 + i) = uniform(random) * 1e-4;
    for (double s : {-1.5e-3, -0.9e-3, 0.0, 0.2e-3, 1.5e-3}) {
      const double alpha = kappa * (s + 0.5 * length);
      const double u = model->deflection(q, s);
      const Vec2 thesis =
          centre + (1.0 / kappa + u) * Vec2(std::cos(alpha + theta), std::sin(alpha + theta));
      EXPECT_LT((thesis - model->point(q, s)).norm(), 1e-12 * length + 1e-15 / kappa)
          << "alpha0 = " << alpha0 << ", s = " << s;
    }
  }
}

// ---- kinematics and assembly against finite differences --------------------

TEST(Assembly, ResistanceMatrixAndForceMatchFiniteDifferenceJacobians) {
  // M_ij = int k_n (J_i.n)(J_j.n) + k_t (J_i.t)(J_j.t) and F_i with J_j =
  // dR/dq_j taken by central differences of point(): an independent check
  // of the closed-form J. Central differences with h = 1e-7 L are accurate
  // to ~1e-9 relative; 1e-7 leaves room.
  auto model = make_model(3e-3, 0.4 / 3e-3, 3);
  auto flow = std::make_shared<PlanarExtensionFlow>(50.0, Vec2(1e-4, -2e-4));
  Eigen::VectorXd q(model->dof());
  q << 2e-4, -1e-4, 0.3, 1e-4, -5e-5, 2e-5;
  AssemblyWorkspace workspace;
  Eigen::MatrixXd M;
  Eigen::VectorXd F;
  model->assemble(q, 0.0, *flow, workspace, M, F);

  const QuadratureRule rule = composite_gauss_legendre(32, 2, -1.5e-3, 1.5e-3);
  const auto [kn, kt] = model->resistance();
  Eigen::MatrixXd M_ref = Eigen::MatrixXd::Zero(model->dof(), model->dof());
  Eigen::VectorXd F_ref = Eigen::VectorXd::Zero(model->dof());
  for (Eigen::Index k = 0; k < rule.nodes.size(); ++k) {
    const double s = rule.nodes(k);
    const Vec2 n = model->normal(q, s);
    const Vec2 t(-n.y(), n.x());  // tangent: normal rotated by +90 deg
    Eigen::VectorXd a(model->dof()), b(model->dof());
    for (int j = 0; j < model->dof(); ++j) {
      Eigen::VectorXd dq = Eigen::VectorXd::Zero(model->dof());
      dq(j) = (j == 2) ? 1e-7 : 1e-7 * 3e-3;
      const Vec2 J = (model->point(q + dq, s) - model->point(q - dq, s)) / (2.0 * dq(j));
      a(j) = J.dot(n);
      b(j) = J.dot(t);
    }
    const Vec2 U = flow->velocity(model->point(q, s), 0.0);
    M_ref += rule.weights(k) * (kn * a * a.transpose() + kt * b * b.transpose());
    F_ref += rule.weights(k) * (kn * a * U.dot(n) + kt * b * U.dot(t));
  }
  EXPECT_LT((M - M_ref).norm() / M_ref.norm(), 1e-7);
  EXPECT_LT((F - F_ref).norm() / F_ref.norm(), 1e-7);
  EXPECT_LT((M - M.transpose()).norm(), 1e-14 * M.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(M);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
}

// The analytic Jacobian d qdot/dq (FibreModel::residual_jacobian) against
// central differences of the velocity, on the scaled state the integrators
// see, for a curled, deflected, moving fibre in flows with every kind of
// gradient. Central differences with h = 1e-6 are accurate to ~1e-9 of the
// largest entry (truncation h^2, rounding eps/h); 1e-6 leaves room and is
// far below an error in any one term (those are O(1) of their entry).
TEST(Jacobian, AnalyticJacobianMatchesCentralDifferences) {
  auto model = make_model(3e-3, 0.5 / 3e-3, 3);
  std::vector<std::pair<std::string, FlowPtr>> flows = {
      {"rotated shear", std::make_shared<TransformedFlow>(
                            std::make_shared<SimpleShearFlow>(100.0, 0.0), 0.4, Vec2(1e-4, 2e-4))},
      {"extension", std::make_shared<PlanarExtensionFlow>(50.0, Vec2(1e-4, -2e-4))},
      {"Poiseuille", std::make_shared<PoiseuilleChannelFlow>(0.5, 4e-3, 1e-3)},
      {"validation", std::make_shared<ValidationFlow>(0.1, -5e-3, 3e-3)},
  };
  Eigen::VectorXd q(model->dof());
  q << 2e-4, -1e-4, 0.3, 1e-4, -5e-5, 2e-5;
  for (const auto& [name, flow] : flows) {
    FibreDynamics dynamics(model, flow);
    FibreOdeSystem system(dynamics);
    const int n = system.size();
    const std::vector<double> y = system.to_scaled(q);
    Eigen::MatrixXd analytic(n, n), numeric(n, n);
    ASSERT_TRUE(system.jacobian(y.data(), 0.0, analytic.data())) << name;
    for (int j = 0; j < n; ++j) {
      std::vector<double> plus = y, minus = y;
      const double h = 1e-6;
      plus[j] += h;
      minus[j] -= h;
      Eigen::VectorXd f_plus(n), f_minus(n);
      system.rhs(plus.data(), 0.0, f_plus.data());
      system.rhs(minus.data(), 0.0, f_minus.data());
      numeric.col(j) = (f_plus - f_minus) / (2 * h);
    }
    const double size = numeric.cwiseAbs().maxCoeff();
    EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-6 * size) << name << "\nanalytic\n"
                                                                       << analytic << "\nnumeric\n"
                                                                       << numeric;
    // The stiff elastic part is there: the slowest-relaxing mode's rate.
    EXPECT_LT(analytic(3, 3), 0.0) << name;
  }
}

TEST(Jacobian, ConstrainedDynamicsLeaveTheJacobianToDifferences) {
  // A velocity constraint (wall contact) is not in the analytic Jacobian:
  // the system says so and the integrator differences instead.
  class Stop final : public VelocityConstraint {
   public:
    void apply(const FibreModel&, const Eigen::VectorXd&,
               const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>&,
               Eigen::VectorXd&) const override {}
  };
  auto model = make_model(3e-3, 0.5 / 3e-3, 3);
  FibreDynamics dynamics(model, std::make_shared<SimpleShearFlow>(100.0, 0.0));
  FibreOdeSystem system(dynamics);
  std::vector<double> y(system.size(), 0.0);
  Eigen::MatrixXd J(system.size(), system.size());
  EXPECT_TRUE(system.jacobian(y.data(), 0.0, J.data()));
  dynamics.set_constraint(std::make_shared<Stop>());
  EXPECT_FALSE(system.jacobian(y.data(), 0.0, J.data()));
}

TEST(Jacobian, AnalyticAndDifferencedJacobiansGiveTheSameTrajectory) {
  // rodas4 with the analytic Jacobian against Odeint's rosenbrock4 (same
  // RODAS4 method) with a differenced one, and against cash-karp54: a
  // curled flexible fibre in shear for G t = 5 at tight tolerances. The
  // Jacobian changes only the cost, so the end states agree to the
  // tolerance (1e-9 of L).
  auto model = make_model(3.6e-3, 1.0 / 6.875e-3, 3, {}, 4.4e-12);
  auto flow = std::make_shared<SimpleShearFlow>(100.0, 0.0);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0(2) = pi / 3;
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-10;
  settings.absolute_tolerance = 1e-12;
  std::vector<Eigen::VectorXd> ends;
  for (auto method : {IntegrationMethod::rodas4, IntegrationMethod::rosenbrock4,
                      IntegrationMethod::cash_karp54}) {
    settings.method = method;
    const auto run = simulate(model, flow, q0, {0.0, 0.05}, settings);
    if (method == IntegrationMethod::rodas4) {
      EXPECT_EQ(run.stats.analytic_jacobians, run.stats.jacobian_evaluations);
      EXPECT_GT(run.stats.jacobian_evaluations, 0);
    }
    ends.push_back(run.states.back());
  }
  Eigen::VectorXd scale = Eigen::VectorXd::Constant(model->dof(), 3.6e-3);
  scale(2) = 1.0;
  EXPECT_LT((ends[0] - ends[1]).cwiseQuotient(scale).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((ends[0] - ends[2]).cwiseQuotient(scale).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Assembly, PointForceDoesTheVirtualWorkOfItsGeneralizedForce) {
  // Q = J(s)^T P must satisfy Q.dq = P.dR(s) for any small dq.
  auto model = make_model(3e-3, 0.5 / 3e-3, 3);
  Eigen::VectorXd q(model->dof());
  q << 1e-4, 2e-4, -0.7, 5e-5, 1e-5, -2e-5;
  const Vec2 P(0.3, -1.1);
  const double s = 0.6e-3;
  const Eigen::VectorXd Q = model->generalized_point_force(q, s, P);
  for (int j = 0; j < model->dof(); ++j) {
    Eigen::VectorXd dq = Eigen::VectorXd::Zero(model->dof());
    dq(j) = (j == 2) ? 1e-7 : 3e-10;
    const double work = P.dot(model->point(q + dq, s) - model->point(q - dq, s)) / 2.0;
    EXPECT_NEAR(Q(j) * dq(j), work, 1e-9 * std::abs(work) + 1e-22) << "j = " << j;
  }
}

// ---- power balance (docs/model.md 7.5) ------------------------------------------

double simpson(const std::vector<double>& values, double h) {
  double sum = values.front() + values.back();
  for (std::size_t k = 1; k + 1 < values.size(); ++k) sum += (k % 2 ? 4.0 : 2.0) * values[k];
  return sum * h / 3.0;
}

// Relative mismatch between V(T) - V(0) and Simpson's rule for the integral
// of qdot.(F - M qdot) on `intervals` equal steps.
double power_balance_mismatch(int intervals) {
  // A curved fibre (30 deg arc) rotating and bending in planar extension.
  auto model = make_model(3e-3, (30.0 * pi / 180.0) / 3e-3, 3);
  auto flow = std::make_shared<PlanarExtensionFlow>(200.0, Vec2::Zero());
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0 << 1e-4, 2e-4, 0.3, 0.0, 0.0, 0.0;
  const double end = 5e-3;
  const auto trajectory = simulate(model, flow, q0, uniform_times(0.0, end, intervals), tight());
  FibreDynamics dynamics(model, flow);
  std::vector<double> power;
  for (std::size_t k = 0; k < trajectory.times.size(); ++k) {
    Eigen::VectorXd qdot;
    dynamics.velocity(trajectory.states[k], trajectory.times[k], qdot);
    const double input = qdot.dot(dynamics.last_fluid_force());
    const double dissipation = qdot.dot(dynamics.last_resistance_matrix() * qdot);
    power.push_back(input - dissipation);
  }
  const double change = model->elastic_energy(trajectory.states.back()) -
                        model->elastic_energy(trajectory.states.front());
  EXPECT_GT(change, 0.0);
  return std::abs(simpson(power, end / intervals) / change - 1.0);
}

TEST(PowerBalance, ElasticEnergyChangeEqualsFluidPowerMinusDissipation) {
  // dV/dt = qdot.(F - M qdot) along the trajectory. Integrated by Simpson's
  // rule, the mismatch must be the rule's own error: falling like h^4
  // (a factor near 16 per halving; > 8 asserted) and below 2e-6 at
  // h = 1.25e-7 s, where the fast modal transient is resolved.
  const double coarse = power_balance_mismatch(20000);
  const double fine = power_balance_mismatch(40000);
  EXPECT_LT(fine, 2e-6);
  EXPECT_GT(coarse / fine, 8.0);
}

TEST(PowerBalance, ElasticEnergyOnlyDecreasesInQuiescentFluid) {
  // U = 0: dV/dt = -qdot.M qdot <= 0. A bent curved fibre relaxes; the
  // energy at 400 output times never rises (beyond rounding, 1e-14 of V0)
  // and after 40 ms (many relaxation times of mode 1) is below 1e-6 V0.
  auto model = make_model(3e-3, (60.0 * pi / 180.0) / 3e-3, 5);
  auto flow = std::make_shared<UniformFlow>(Vec2::Zero());
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0.tail(5) << 1e-4, -5e-5, 3e-5, 2e-5, -1e-5;
  const auto trajectory = simulate(model, flow, q0, uniform_times(0.0, 0.04, 400), tight());
  const double initial = model->elastic_energy(q0);
  double previous = initial;
  for (const auto& q : trajectory.states) {
    const double energy = model->elastic_energy(q);
    EXPECT_LE(energy, previous + 1e-14 * initial);
    previous = energy;
  }
  EXPECT_LT(previous, 1e-6 * initial);
}

TEST(Relaxation, AStraightFibresSlowestBendingRateIsTheFreeFreeBeams) {
  // In still fluid a straight fibre's small bending obeys k_n w_t =
  // -EI w_ssss with free ends (docs/model.md 5: the sine modes coupled to
  // the translation and turn through M), whose slowest rate is
  // EI (beta L)^4 / (k_n L^4), beta L = 4.7300408 the free-free beam's first
  // root of cos(x) cosh(x) = 1: (beta L)^4 = 500.5639. The modal model's
  // rates (the Jacobian's eigenvalues at rest, three of them zero: the
  // rigid motions) tend to it from above as the modes are added: 514.2 at
  // m = 1 and 500.66 at m = 6 (an independent implementation of the
  // equations gives the same to 5e-7); 0.5 % at m = 3, 0.03 % at m = 6.
  const double beam = std::pow(4.730040744862704, 4);
  double previous = HUGE_VAL;
  for (const int m : {1, 3, 6, 10}) {
    auto model = make_model(3e-3, 0.0, m);
    FibreDynamics dynamics(model, std::make_shared<UniformFlow>(Vec2::Zero()));
    FibreOdeSystem system(dynamics);
    const int n = system.size();
    const std::vector<double> y = system.to_scaled(Eigen::VectorXd::Zero(model->dof()));
    Eigen::MatrixXd J(n, n);
    ASSERT_TRUE(system.jacobian(y.data(), 0.0, J.data()));
    const Eigen::VectorXcd lambda = J.eigenvalues();
    double slowest = HUGE_VAL;
    int rigid = 0;
    for (const auto& l : lambda) {
      EXPECT_LT(std::abs(l.imag()), 1e-9 * std::abs(l.real()) + 1e-9) << "m = " << m;
      if (std::abs(l) < 1e-6) {
        ++rigid;
      } else {
        EXPECT_LT(l.real(), 0.0) << "m = " << m;
        slowest = std::min(slowest, -l.real());
      }
    }
    EXPECT_EQ(rigid, 3) << "m = " << m;
    const double rate =
        slowest * model->resistance().normal * std::pow(3e-3, 4) / testing::validation_stiffness;
    EXPECT_GT(rate, beam * (1 - 1e-9)) << "m = " << m;  // a Galerkin bound from above
    EXPECT_LT(rate, previous) << "m = " << m;
    previous = rate;
    if (m == 1) {
      EXPECT_NEAR(rate, 514.22, 0.01);
    }
    if (m >= 6) {
      EXPECT_LT(rate / beam - 1, 3e-4) << "m = " << m;
    }
  }
}

// ---- frame invariance (docs/model.md 7.6) ---------------------------------------

TEST(FrameInvariance, RotatedAndTranslatedCaseGivesRotatedAndTranslatedAnswer) {
  // Rotating the flow and the fibre by beta and translating by c must rotate
  // and translate the trajectory: X' = Q X + c, phi' = phi + beta, eta' = eta.
  // The runs take different steps (different state magnitudes), so they
  // agree to the integrator's accuracy at 1e-12: 1e-8 of L.
  auto model = make_model(3e-3, 0.6 / 3e-3, 3);
  FlowPtr flow = std::make_shared<PoiseuilleChannelFlow>(0.5, 4e-3, 1e-3);
  const double beta = 0.7;
  const Vec2 c(2e-3, -5e-3);
  FlowPtr moved = std::make_shared<TransformedFlow>(flow, beta, c);
  Eigen::VectorXd q0(model->dof());
  q0 << 1e-3, 1.5e-3, 0.4, 2e-5, 0.0, -1e-5;
  const Eigen::Matrix2d Q =
      (Eigen::Matrix2d() << std::cos(beta), -std::sin(beta), std::sin(beta), std::cos(beta))
          .finished();
  Eigen::VectorXd q0_moved = q0;
  q0_moved.head<2>() = Q * q0.head<2>() + c;
  q0_moved(2) += beta;
  const auto times = uniform_times(0.0, 5e-3, 10);
  const auto original = simulate(model, flow, q0, times, tight());
  const auto transformed = simulate(model, moved, q0_moved, times, tight());
  for (std::size_t k = 0; k < times.size(); ++k) {
    const Eigen::VectorXd& a = original.states[k];
    const Eigen::VectorXd& b = transformed.states[k];
    EXPECT_LT((Q * a.head<2>() + c - b.head<2>()).norm(), 1e-8 * 3e-3);
    EXPECT_NEAR(a(2) + beta, b(2), 1e-8);
    EXPECT_LT((a.tail(3) - b.tail(3)).norm(), 1e-8 * 3e-3);
  }
  // And the fibre did move and bend, so the check is not vacuous.
  EXPECT_GT((original.states.back().head<2>() - q0.head<2>()).norm(), 1e-4);
  EXPECT_GT(original.states.back().tail(3).norm(), 1e-7);
}

TEST(FrameInvariance, AFibreTurnedByWholeTurnsIsIntegratedAlike) {
  // phi and phi + 4 pi are the same fibre. The integrator's relative
  // tolerance is taken of one radian for the orientation
  // (ModalArcModel::orientation_coordinates), not of its value, so the
  // same curled fibre tumbling in shear at the default tolerances takes
  // the same steps from either start (within 2 %: the rounding of
  // sin(phi + 4 pi) in a step's choice; measured equal) and the same path,
  // to 1e-5 rad and 1e-5 L over its six turns (ten times the per-step
  // bound of 1.1e-6). Weighed against its own value, the angle's tolerance
  // grows a hundredfold over the turns, and the two starts take 663 and
  // 685 steps, which fails the step check.
  auto model = make_model(3e-3, 1.0 / 3e-3, 3);  // a 57 deg arc
  FlowPtr flow = std::make_shared<SimpleShearFlow>(500.0, 0.0);
  Eigen::VectorXd q0(model->dof());
  q0 << 0.0, 0.0, 0.3, 0.0, 0.0, 0.0;
  Eigen::VectorXd q_turned = q0;
  q_turned(2) += 4.0 * pi;
  const auto times = uniform_times(0.0, 0.5, 20);
  const auto a = simulate(model, flow, q0, times);
  const auto b = simulate(model, flow, q_turned, times);
  std::printf("turned by 4 pi: %ld and %ld steps, %.3g turns\n", a.stats.accepted_steps,
              b.stats.accepted_steps, (a.states.back()(2) - q0(2)) / (2.0 * pi));
  EXPECT_NEAR(static_cast<double>(b.stats.accepted_steps),
              static_cast<double>(a.stats.accepted_steps),
              0.02 * static_cast<double>(a.stats.accepted_steps));
  for (std::size_t k = 0; k < times.size(); ++k) {
    EXPECT_LT((a.states[k].head<2>() - b.states[k].head<2>()).norm(), 1e-5 * 3e-3) << k;
    EXPECT_NEAR(a.states[k](2) + 4.0 * pi, b.states[k](2), 1e-5) << k;
    EXPECT_LT((a.states[k].tail(3) - b.states[k].tail(3)).norm(), 1e-5 * 3e-3) << k;
  }
  EXPECT_GT(std::abs(a.states.back()(2) - q0(2)), 6.0 * 2.0 * pi);  // it tumbled six times
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

/// A flow that turns non-finite beyond x = 1 mm (a broken imported field).
class BrokenFlow final : public FlowField {
 public:
  Vec2 velocity(const Vec2& x, double) const override {
    return x.x() > 1e-3 ? Vec2(std::nan(""), 0.0) : Vec2(0.5, 0.0);
  }
  FlowSample sample(const Vec2& x, double t) const override { return {velocity(x, t)}; }
  std::string describe() const override { return "broken"; }
};

TEST(Failures, NonFiniteFlowIsANumericalFailureWithTimeAndState) {
  // The fibre is carried at 0.5 m/s toward x = 1 mm, where the flow breaks.
  auto model = testing::make_model(3e-3, 0.0, 2);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0(0) = -1e-3;  // leading end at x = 0.5 mm, reaches 1 mm at t = 1 ms
  for (auto method :
       {IntegrationMethod::cash_karp54, IntegrationMethod::rosenbrock4, IntegrationMethod::rodas4,
        IntegrationMethod::cvode_bdf, IntegrationMethod::ros4}) {
    IntegratorSettings settings;
    settings.method = method;
    try {
      testing::simulate(model, std::make_shared<BrokenFlow>(), q0,
                        testing::uniform_times(0.0, 4e-3, 4), settings);
      FAIL() << "no failure";
    } catch (const NumericalFailure& failure) {
      // Reported at the last solution point reached, before the break: the
      // outermost quadrature node lies within 0.3 % of L/2 of the end, so
      // the break is met within 5 us after the end reaches x = 1 mm.
      EXPECT_NE(std::string(failure.what()).find("non-finite"), std::string::npos);
      EXPECT_LT(failure.time(), 1.005e-3);
      ASSERT_EQ(failure.state().size(), 5u);
      EXPECT_NEAR(failure.state()[0], -1e-3 + 0.5 * failure.time(), 1e-12)
          << to_string(method) << failure.what();
    }
  }
}

// ModalArcModel::check is what the case reader validates with instead of
// building the model: it must refuse exactly what the constructor refuses.
// Over modes 0-40, a range of points and panels: whether the constructor
// throws (a quadrature too coarse for the modes, a point count not a
// multiple of the panels) decides whether check throws.
TEST(Assembly, ModalCheckRefusesWhatTheConstructorRefuses) {
  const ResistanceCoefficients coefficients = cox_coefficients(1e-3, 3e-3, 3e-5);
  int refused = 0, accepted = 0;
  for (int modes : {0, 1, 3, 8, 20, 40})
    for (int points : {1, 2, 3, 4, 6, 8, 12, 24, 44, 64, 176})
      for (int panels : {1, 2, 3, 4}) {
        const FibreProperties properties{CircularArc(3e-3, 200.0), 3e-5, 4.4e-12, modes};
        const QuadratureSpec quadrature{points, panels};
        bool constructor_throws = false, check_throws = false;
        try {
          ModalArcModel(properties, coefficients, quadrature);
        } catch (const InputError&) {
          constructor_throws = true;
        }
        try {
          ModalArcModel::check(properties, coefficients, quadrature);
        } catch (const InputError&) {
          check_throws = true;
        }
        EXPECT_EQ(check_throws, constructor_throws)
            << modes << " modes, " << points << " points in " << panels << " panels";
        (constructor_throws ? refused : accepted) += 1;
      }
  // Both outcomes occur, so the comparison tests something.
  EXPECT_GT(refused, 20);
  EXPECT_GT(accepted, 20);
}

}  // namespace
}  // namespace fibreflow
