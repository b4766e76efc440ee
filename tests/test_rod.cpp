// The rod model (rod_model.hpp) against numbers from outside the code:
// its own dense matrices, finite differences, the free-free beam, the
// buckling thresholds of a fibre in planar extension, the modal model's
// rigid arc and an independent rigid-body computation for a kinked fibre.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

using testing::make_rod;
using testing::simulate;
using testing::uniform_times;
constexpr double pi = std::numbers::pi;

// A bent, moved state: the rest shape plus a smooth wave of the angles.
Eigen::VectorXd bent_state(const RodModel& rod, double amplitude) {
  Eigen::VectorXd q = rod.rest_state({2e-4, -1e-4, 0.4});
  for (int k = 0; k < rod.segments(); ++k)
    q(2 + k) += amplitude * std::sin(2.0 * pi * (k + 0.5) / rod.segments() + 0.3);
  return q;
}

IntegratorSettings tight() {
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-10;
  settings.absolute_tolerance = 1e-12;
  return settings;
}

// ---- the structured solve and the analytic Jacobian ----------------------

TEST(RodAlgebra, BlockTridiagonalSolveInvertsTheDenseResistanceMatrix) {
  // The O(N) solve must be M^{-1} b for M = sum_g w J_g^T K J_g, formed
  // densely here: residual |M x - b| at rounding level (1e-11 of |b| with
  // M's condition number near 1e6 at N = 16).
  const auto rod = make_rod(3e-3, 0.5 / 3e-3, 16);
  auto workspace = rod->make_workspace();
  const Eigen::VectorXd q = bent_state(*rod, 0.2);
  const SimpleShearFlow flow(100.0, 0.0);
  workspace->assemble(q, 0.0, flow);
  const Eigen::MatrixXd M = workspace->resistance_matrix();
  EXPECT_LT((M - M.transpose()).norm(), 1e-14 * M.norm());
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd b = Eigen::VectorXd::Random(rod->dof());
    Eigen::VectorXd x(rod->dof());
    workspace->solve(b.data(), x.data());
    EXPECT_LT((M * x - b).norm(), 1e-11 * b.norm() * (1.0 + M.norm() * x.norm() / b.norm()));
    const Eigen::VectorXd dense = M.ldlt().solve(b);
    EXPECT_LT((x - dense).norm(), 1e-8 * dense.norm());
  }
}

TEST(RodAlgebra, FluidForceOfAUniformFlowIsTheResistanceOfTranslation) {
  // In uniform flow U every point's slip vanishes for qdot = (U, 0): so
  // F = M (U, 0, ..., 0), and that qdot is the fibre's velocity.
  const auto rod = make_rod(3e-3, 0.5 / 3e-3, 12);
  const Vec2 U(0.3, -0.2);
  const auto flow = std::make_shared<UniformFlow>(U);
  FibreDynamics dynamics(rod, flow);
  Eigen::VectorXd q = bent_state(*rod, 0.0), qdot;
  dynamics.velocity(q, 0.0, qdot);
  Eigen::VectorXd translation = Eigen::VectorXd::Zero(rod->dof());
  translation.head<2>() = U;
  EXPECT_LT((dynamics.last_fluid_force() - dynamics.last_resistance_matrix() * translation).norm(),
            1e-12 * dynamics.last_fluid_force().norm());
  EXPECT_LT((qdot - translation).head<2>().norm(), 1e-9 * U.norm());
  EXPECT_LT(qdot.tail(rod->segments()).cwiseAbs().maxCoeff(), 1e-9 * U.norm() / 3e-3);
}

TEST(RodAlgebra, AnalyticJacobianMatchesCentralDifferences) {
  // d qdot/dq against central differences of qdot in a flow with curved
  // streamlines, at a bent state with a bending rate: agreement to 1e-6 of
  // the Jacobian's size (the differences' own truncation and rounding).
  const auto rod = make_rod(3e-3, 0.8 / 3e-3, 10, 1e-11);
  const auto flow = std::make_shared<PoiseuilleChannelFlow>(0.4, 2.5e-3, 1e-3);
  FibreDynamics dynamics(rod, flow);
  const Eigen::VectorXd q = bent_state(*rod, 0.15);
  Eigen::MatrixXd analytic;
  ASSERT_TRUE(dynamics.velocity_jacobian(q, 0.0, analytic));
  const Eigen::VectorXd scale = rod->state_scale();
  Eigen::MatrixXd differenced(rod->dof(), rod->dof());
  for (int j = 0; j < rod->dof(); ++j) {
    const double step = 1e-6 * scale(j);
    Eigen::VectorXd plus = q, minus = q, up, down;
    plus(j) += step;
    minus(j) -= step;
    dynamics.velocity(plus, 0.0, up);
    dynamics.velocity(minus, 0.0, down);
    differenced.col(j) = (up - down) / (2.0 * step);
  }
  // Compare in scaled variables, as the integrator sees them.
  const Eigen::MatrixXd a = scale.cwiseInverse().asDiagonal() * analytic * scale.asDiagonal();
  const Eigen::MatrixXd d = scale.cwiseInverse().asDiagonal() * differenced * scale.asDiagonal();
  EXPECT_LT((a - d).cwiseAbs().maxCoeff(), 1e-6 * a.cwiseAbs().maxCoeff());
}

TEST(RodAlgebra, PointForceDoesTheVirtualWorkOfItsGeneralizedForce) {
  const auto rod = make_rod(3e-3, 0.5 / 3e-3, 8);
  const Eigen::VectorXd q = bent_state(*rod, 0.3);
  const Vec2 P(0.3, -1.1);
  for (const double s : {-1.4e-3, -0.2e-3, 0.0, 0.9e-3}) {
    const Eigen::VectorXd Q = rod->generalized_point_force(q, s, P);
    for (int j = 0; j < rod->dof(); ++j) {
      Eigen::VectorXd dq = Eigen::VectorXd::Zero(rod->dof());
      dq(j) = j < 2 ? 3e-10 : 1e-7;
      const double work = P.dot(rod->point(q + dq, s) - rod->point(q - dq, s)) / 2.0;
      EXPECT_NEAR(Q(j) * dq(j), work, 1e-8 * std::abs(work) + 1e-22)
          << "s = " << s << ", j = " << j;
    }
  }
}

// ---- linear stability: eigenvalues of the velocity's Jacobian ------------

// Eigenvalues of d qdot/dq of a straight rod at `angle` through the origin,
// with bending in their eigenvectors (the rigid motions, which do not bend,
// left out), largest real part first.
std::vector<double> bending_rates_at(const RodModel& rod, FlowPtr flow, double angle) {
  FibreDynamics dynamics(std::shared_ptr<const RodModel>(&rod, [](const RodModel*) {}), flow);
  const Eigen::VectorXd q = rod.rest_state({0.0, 0.0, angle});
  Eigen::MatrixXd jacobian;
  dynamics.velocity_jacobian(q, 0.0, jacobian);
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(jacobian);
  std::vector<double> rates;
  for (int i = 0; i < rod.dof(); ++i) {
    const Eigen::VectorXd angles = solver.eigenvectors().col(i).real().tail(rod.segments());
    const double bend = (angles.array() - angles.mean()).matrix().norm();
    if (bend > 1e-6 * solver.eigenvectors().col(i).real().norm())
      rates.push_back(solver.eigenvalues()(i).real());
  }
  std::sort(rates.rbegin(), rates.rend());
  return rates;
}

// The same for the rod along x.
std::vector<double> bending_rates(const RodModel& rod, FlowPtr flow) {
  return bending_rates_at(rod, std::move(flow), 0.0);
}

TEST(RodRelaxation, BendingModesDecayAtTheFreeFreeBeamRates) {
  // Still fluid: k_n w_t = -EI w'''', free ends: mode n decays at
  // (beta_n L)^4 EI / (k_n L^4), beta_n L = 4.7300, 7.8532, 10.9956. The
  // segments' error falls at least like h^2 (measured: like h^4, a factor
  // 16.7 from N = 32 to 64): within 0.5 % at N = 64.
  const double L = 3e-3, EI = 1e-11;
  const double beta[] = {4.730040745, 7.853204624, 10.99560784};
  double error_32 = 0.0, error_64 = 0.0;
  for (const int segments : {32, 64}) {
    const auto rod = make_rod(L, 0.0, segments, EI);
    const std::vector<double> rates =
        bending_rates(*rod, std::make_shared<UniformFlow>(Vec2::Zero()));
    ASSERT_GE(rates.size(), 3u);
    for (int n = 0; n < 3; ++n) {
      const double expected =
          -std::pow(beta[n], 4) * EI / (rod->resistance().normal * std::pow(L, 4));
      const double error = std::abs(rates[n] / expected - 1.0);
      (segments == 32 ? error_32 : error_64) =
          std::max(segments == 32 ? error_32 : error_64, error);
      if (segments == 64) {
        EXPECT_LT(error, 5e-3) << "mode " << n + 1;
      }
    }
  }
  std::printf("free-free rates: largest error %.3g at N = 32, %.3g at N = 64\n", error_32,
              error_64);
  EXPECT_GT(error_32 / error_64, 3.5);
}

// The compression eta = k_n rate L^4 / EI at which the k-th bending
// eigenvalue of a straight rod on the compressional axis of planar
// extension (U = rate (-x, y)) crosses zero, by bisection to 0.1 %.
double extension_threshold(double tangential_ratio, int which, double low, double high) {
  const double L = 3e-3, EI = 1e-11, kn = 1e-2;
  const auto rod = make_rod(L, 0.0, 64, EI, {kn, tangential_ratio * kn});
  auto growth = [&](double eta) {
    const double rate = eta * EI / (kn * std::pow(L, 4));
    // PlanarExtensionFlow(E) is E (x, -y): E = -rate compresses along x.
    return bending_rates(*rod, std::make_shared<PlanarExtensionFlow>(-rate, Vec2::Zero()))[which];
  };
  EXPECT_LT(growth(low), 0.0);
  EXPECT_GT(growth(high), 0.0);
  while (high - low > 1e-3 * low) {
    const double mid = 0.5 * (low + high);
    (growth(mid) > 0.0 ? high : low) = mid;
  }
  return 0.5 * (low + high);
}

TEST(RodBuckling, PlanarExtensionThresholdsForHalfTangentialDrag) {
  // k_t / k_n = 1/2: stable below eta = 153.2, buckling above it in the
  // symmetric first mode; the next modes at 774.4 (antisymmetric) and
  // 1930.7. Within 1 % (the segments' O(h^2) error at N = 64 is 0.2 %).
  const double first = extension_threshold(0.5, 0, 100.0, 200.0);
  const double second = extension_threshold(0.5, 1, 600.0, 900.0);
  const double third = extension_threshold(0.5, 2, 1600.0, 2300.0);
  std::printf("eta_c (k_t/k_n = 1/2): %.2f %.2f %.2f\n", first, second, third);
  EXPECT_NEAR(first, 153.2, 1.532);
  EXPECT_NEAR(second, 774.4, 7.744);
  EXPECT_NEAR(third, 1930.7, 19.307);
}

TEST(RodBuckling, LessTangentialDragNeedsMoreCompressionToBuckle) {
  // The compressive tension grows with k_t, the normal flow's straightening
  // with k_n: the first threshold rises as k_t / k_n falls. Measured at
  // N = 64 (docs/rod-model.md tabulates them): 1/4 -> 200.6, 1 -> 112.0
  // (rounded), asserted to 1 %.
  const double quarter = extension_threshold(0.25, 0, 150.0, 300.0);
  const double whole = extension_threshold(1.0, 0, 60.0, 150.0);
  RecordProperty("eta_c_quarter", std::to_string(quarter));
  RecordProperty("eta_c_whole", std::to_string(whole));
  std::printf("eta_c: k_t/k_n = 1/4: %.2f, 1: %.2f\n", quarter, whole);
  EXPECT_GT(quarter, extension_threshold(0.5, 0, 100.0, 200.0));
  EXPECT_LT(whole, extension_threshold(0.5, 0, 100.0, 200.0));
}

TEST(RodShear, StraightFibreOnTheCompressionalAxisBucklesAtTwiceTheExtensionalThreshold) {
  // Simple shear U = (G y, 0) is rotation plus planar extension at rate
  // G/2 with its compressional axis at 135 degrees: a straight fibre there
  // is, at that instant, the fibre of RodBuckling with rate G/2. Its first
  // bending mode turns unstable at eta = k_n G L^4 / EI = 2 x 153.2 = 306.4,
  // Becker and Shelley's threshold (theirs with a nonlocal operator; with
  // local drag and k_t/k_n = 1/2 it is this): within 1 %.
  const double L = 3e-3, EI = 1e-11, kn = 1e-2;
  const auto rod = make_rod(L, 0.0, 64, EI, {kn, 0.5 * kn});
  auto growth = [&](double eta) {
    const double rate = eta * EI / (kn * std::pow(L, 4));
    return bending_rates_at(*rod, std::make_shared<SimpleShearFlow>(rate, 0.0), 0.75 * pi)[0];
  };
  double low = 200.0, high = 400.0;
  ASSERT_LT(growth(low), 0.0);
  ASSERT_GT(growth(high), 0.0);
  while (high - low > 1e-3 * low) {
    const double mid = 0.5 * (low + high);
    (growth(mid) > 0.0 ? high : low) = mid;
  }
  std::printf("shear: eta_c = %.2f\n", 0.5 * (low + high));
  EXPECT_NEAR(0.5 * (low + high), 306.4, 3.064);
}

// Largest bending energy over a passage through the compressional quadrant,
// relative to its start: a straight kraft-like fibre at 170 degrees with a
// small bend in its first (symmetric) mode, in shear at `eta`, for the time
// a rigid fibre takes to turn from 170 to 10 degrees.
double shear_amplification(double eta) {
  const double L = 3e-3, EI = 1e-11, kn = 1e-2;
  const auto rod = make_rod(L, 0.0, 32, EI, {kn, 0.5 * kn});
  const double rate = eta * EI / (kn * std::pow(L, 4));
  const auto flow = std::make_shared<SimpleShearFlow>(rate, 0.0);
  Eigen::VectorXd q = rod->rest_state({0.0, 0.0, 170.0 * pi / 180.0});
  for (int k = 0; k < rod->segments(); ++k) {
    const double s = -0.5 * L + (k + 0.5) * rod->segment_length();
    q(2 + k) += 1e-4 * std::sin(2.0 * pi * s / L);  // w ~ cos: symmetric
  }
  // cot(phi) = cot(phi0) + G t for a rigid fibre.
  const double duration =
      (1.0 / std::tan(10.0 * pi / 180.0) - 1.0 / std::tan(170.0 * pi / 180.0)) / rate;
  const auto run = simulate(rod, flow, q, uniform_times(0.0, duration, 400), tight());
  const double start = rod->elastic_energy(q);
  double largest = 0.0;
  for (const auto& state : run.states) largest = std::max(largest, rod->elastic_energy(state));
  return largest / start;
}

TEST(RodShear, NoBendingGrowthBelowTheThresholdAndGrowthAbove) {
  // Below eta_c the small bend only relaxes as the fibre turns through the
  // compressional quadrant; above it the bend grows (measured: 3.6 x in
  // energy at twice the threshold; transient, as the quadrant is
  // passed in a finite time).
  const double below = shear_amplification(0.8 * 306.4);
  const double above = shear_amplification(2.0 * 306.4);
  std::printf("shear: largest bending energy / initial: %.3g (0.8 eta_c), %.3g (2 eta_c)\n", below,
              above);
  EXPECT_LE(below, 1.0 + 1e-9);
  EXPECT_GT(above, 2.0);
}

// ---- the rigid limit --------------------------------------------------------

TEST(RodRigidLimit, StiffArcMovesAsTheModalModelsRigidArc) {
  // A 30-degree arc in shear, 10^4 times the validation stiffness (its
  // bending relaxes in ~1e-8 s, the flow turns it by 1 rad in 50 ms): it must
  // move as the rigid arc of the modal model (m = 0). The polygon's drag
  // differs from the arc's by O(h^2): the difference must fall by more than
  // 3 from N = 16 to 32 (measured: 4.0) and stay below 5e-4 L at N = 32.
  const double L = 3e-3, kappa = (30.0 * pi / 180.0) / L;
  const auto flow = std::make_shared<SimpleShearFlow>(100.0, 0.0);
  const auto modal = testing::make_model(L, kappa, 0);
  const Eigen::Vector3d placement(1e-4, 2e-4, 0.3);
  const auto times = uniform_times(0.0, 0.05, 4);
  const auto rigid = simulate(modal, flow, modal->rest_state(placement), times, tight());
  double previous = 0.0;
  for (const int segments : {16, 32}) {
    const auto rod = make_rod(L, kappa, segments, 1e-7);
    const auto run = simulate(rod, flow, rod->rest_state(placement), times, tight());
    double worst = 0.0;
    for (std::size_t k = 0; k < times.size(); ++k) {
      for (const double s : {-0.5 * L, 0.0, 0.5 * L})
        worst = std::max(worst,
                         (rod->point(run.states[k], s) - modal->point(rigid.states[k], s)).norm());
    }
    std::printf("rigid arc: N = %d, largest point difference %.3g L\n", segments, worst / L);
    if (segments == 32) {
      EXPECT_LT(worst, 5e-4 * L);
      EXPECT_GT(previous / worst, 3.0);
    }
    previous = worst;
  }
  EXPECT_GT(std::abs(rigid.states.back()(2) - placement(2)), 0.15);  // it did turn
}

// An independent rigid-body computation for a fibre of two straight arms
// meeting at s = 0 at the given turn: q = (X, Y, phi) with the arms along
// phi -+ turn/2, the resistive-force integrals by 5-point Gauss-Legendre on
// each arm (exact for the polynomial integrands of a linear flow), the
// motion by classical Runge-Kutta.
Eigen::Vector3d rigid_kinked_velocity(const Eigen::Vector3d& q, double L, double turn,
                                      const ResistanceCoefficients& k, const FlowField& flow) {
  const double nodes[] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                          0.9061798459386640};
  const double weights[] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                            0.4786286704993665, 0.2369268850561891};
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d F = Eigen::Vector3d::Zero();
  for (const int arm : {-1, 1}) {
    const double angle = q(2) + arm * 0.5 * turn;
    const Vec2 t(std::cos(angle), std::sin(angle)), n(-t.y(), t.x());
    const Eigen::Matrix2d K = k.normal * n * n.transpose() + k.tangential * t * t.transpose();
    for (int g = 0; g < 5; ++g) {
      const double s = arm * 0.25 * L * (1.0 + nodes[g]);  // along the arm from the kink
      const double w = 0.25 * L * weights[g];
      const Vec2 r = s * t;  // from (X, Y)
      Eigen::Matrix<double, 2, 3> J;
      J << 1.0, 0.0, -r.y(), 0.0, 1.0, r.x();
      M += w * J.transpose() * K * J;
      F += w * J.transpose() * K * flow.velocity(q.head<2>() + r, 0.0);
    }
  }
  return M.ldlt().solve(F);
}

TEST(RodRigidLimit, StiffKinkedFibreMovesAsAnIndependentRigidBodyComputation) {
  // A 3 mm fibre with one 60-degree kink at its middle, 10^4 times stiffer
  // than kraft, in simple shear for 30 ms. With the kink at a joint the
  // segments are exactly the arms and two Gauss points integrate a linear
  // flow exactly, so the rod must follow the rigid body to the integrators'
  // accuracy and its residual flexibility: 1e-7 L.
  const double L = 3e-3, turn = 60.0 * pi / 180.0;
  const auto flow = std::make_shared<SimpleShearFlow>(100.0, 0.0);
  const auto rod = make_rod(L, 0.0, 32, 1e-7, {}, {{0.0, turn}});
  const Eigen::Vector3d start(1e-4, 2e-4, 0.3);
  const auto run =
      simulate(rod, flow, rod->rest_state(start), uniform_times(0.0, 0.03, 1), tight());
  Eigen::Vector3d q = start;
  const double dt = 1e-5;
  for (int step = 0; step < 3000; ++step) {
    const auto f = [&](const Eigen::Vector3d& x) {
      return rigid_kinked_velocity(x, L, turn, rod->resistance(), *flow);
    };
    const Eigen::Vector3d k1 = f(q), k2 = f(q + 0.5 * dt * k1), k3 = f(q + 0.5 * dt * k2),
                          k4 = f(q + dt * k3);
    q += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  const Eigen::VectorXd end = run.states.back();
  const Eigen::Vector3d placement = rod->placement(end);
  std::printf("kinked rigid: |dX| = %.3g L, dphi = %.3g rad\n",
              (placement.head<2>() - q.head<2>()).norm() / L, placement(2) - q(2));
  EXPECT_LT((placement.head<2>() - q.head<2>()).norm(), 1e-7 * L);
  EXPECT_NEAR(placement(2), q(2), 1e-7);
  EXPECT_GT(std::abs(q(2) - start(2)), 0.3);  // it did turn
}

// ---- power balance and frame invariance --------------------------------------

TEST(RodPowerBalance, ElasticEnergyChangeEqualsFluidPowerMinusDissipation) {
  // dE/dt = qdot.(F - M qdot) along a trajectory of a curved rod bending in
  // planar extension; Simpson's rule on 16000 intervals must match the energy
  // change to 1e-6: the rule's own error, which halving the step cuts by
  // more than 4 (measured 6.3, on its way to the h^4 rule's 16 as the fast
  // bending transient is resolved).
  const auto rod = make_rod(3e-3, (30.0 * pi / 180.0) / 3e-3, 16);
  const auto flow = std::make_shared<PlanarExtensionFlow>(200.0, Vec2::Zero());
  const Eigen::VectorXd q0 = rod->rest_state({1e-4, 2e-4, 0.3});
  const double end = 5e-3;
  auto mismatch = [&](int intervals) {
    const auto run = simulate(rod, flow, q0, uniform_times(0.0, end, intervals), tight());
    FibreDynamics dynamics(rod, flow);
    double sum = 0.0;
    for (std::size_t k = 0; k < run.times.size(); ++k) {
      Eigen::VectorXd qdot;
      dynamics.velocity(run.states[k], run.times[k], qdot);
      const double power = qdot.dot(dynamics.last_fluid_force()) -
                           qdot.dot(dynamics.last_resistance_matrix() * qdot);
      const double weight = (k == 0 || k + 1 == run.times.size()) ? 1.0 : (k % 2 ? 4.0 : 2.0);
      sum += weight * power;
    }
    sum *= end / intervals / 3.0;
    const double change = rod->elastic_energy(run.states.back()) - rod->elastic_energy(q0);
    EXPECT_GT(change, 0.0);
    return std::abs(sum / change - 1.0);
  };
  const double coarse = mismatch(8000), fine = mismatch(16000);
  std::printf("rod power balance: %.3g, %.3g\n", coarse, fine);
  EXPECT_LT(fine, 1e-6);
  EXPECT_GT(coarse / fine, 4.0);
}

TEST(RodFrameInvariance, RotatedAndTranslatedCaseGivesRotatedAndTranslatedAnswer) {
  // Rotating flow and fibre by beta and moving them by c rotates and moves
  // the trajectory: X' = Q X + c, theta' = theta + beta; to the
  // integrator's accuracy at 1e-10 (1e-8 L).
  const auto rod = make_rod(3e-3, 0.6 / 3e-3, 16);
  FlowPtr flow = std::make_shared<PoiseuilleChannelFlow>(0.5, 4e-3, 1e-3);
  const double beta = 0.7;
  const Vec2 c(2e-3, -5e-3);
  FlowPtr moved = std::make_shared<TransformedFlow>(flow, beta, c);
  const Eigen::VectorXd q0 = bent_state(*rod, 0.05);
  const Eigen::Matrix2d Q = Eigen::Rotation2Dd(beta).toRotationMatrix();
  Eigen::VectorXd q0_moved = q0;
  q0_moved.head<2>() = Q * q0.head<2>() + c;
  q0_moved.tail(rod->segments()).array() += beta;
  const auto times = uniform_times(0.0, 5e-3, 5);
  const auto original = simulate(rod, flow, q0, times, tight());
  const auto transformed = simulate(rod, moved, q0_moved, times, tight());
  for (std::size_t k = 0; k < times.size(); ++k) {
    const Eigen::VectorXd& a = original.states[k];
    const Eigen::VectorXd& b = transformed.states[k];
    EXPECT_LT((Q * a.head<2>() + c - b.head<2>()).norm(), 1e-8 * 3e-3);
    EXPECT_LT((a.tail(16).array() + beta - b.tail(16).array()).abs().maxCoeff(), 1e-8);
  }
  EXPECT_GT((original.states.back().head<2>() - q0.head<2>()).norm(), 1e-4);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

// The static shape of a straight fibre along y, middle at the origin, in
// the validation flow U = (U*(4|y|/L - 1), 0) at `load` times the thesis's
// F_max: relaxed for 20 ms, 100 relaxation times of the first mode.
double static_midpoint_deflection(std::shared_ptr<const FibreModel> model, double load) {
  const double peak = load * testing::validation_peak_load / model->resistance().normal;
  const auto flow = std::make_shared<ValidationFlow>(peak, 0.0, testing::validation_length);
  const Eigen::VectorXd q0 = model->rest_state({0.0, 0.0, pi / 2});
  const auto run = simulate(model, flow, q0, uniform_times(0.0, 0.02, 1), tight());
  return model->midpoint_deflection(run.states.back());
}

TEST(RodSmallDeflection, AgreesWithTheConvergedModalModelToSecondOrder) {
  // The modal model is linear here (its deflection is exactly proportional
  // to the load); the rod is exact in geometry. Their relative difference
  // D = c0 + c2 (load)^2 + ...: c0 the two discretizations' (below 3e-4 at
  // m = 8, N = 64), c2 the geometric nonlinearity. Quadratic: the
  // differences D(1) - D(1/2) and D(1/2) - D(1/4) stand in the ratio
  // (1 - 1/4) / (1/4 - 1/16) = 4 (measured 3.7; asserted 3.5 to 5).
  const auto modal = testing::make_model(testing::validation_length, 0.0, 8);
  const auto rod = make_rod(testing::validation_length, 0.0, 64);
  auto difference = [&](double load) {
    return static_midpoint_deflection(rod, load) / static_midpoint_deflection(modal, load) - 1.0;
  };
  const double d1 = difference(1.0), d2 = difference(0.5), d4 = difference(0.25);
  const double d40 = difference(0.025);
  std::printf("rod / modal - 1: %.4g (load 1), %.4g (1/2), %.4g (1/4), %.4g (1/40)\n", d1, d2, d4,
              d40);
  EXPECT_LT(std::abs(d40), 3e-4);
  EXPECT_GT(std::abs(d1), 0.03);  // 9 % of L: geometry matters
  const double ratio = (d1 - d2) / (d2 - d4);
  EXPECT_GT(ratio, 3.5);
  EXPECT_LT(ratio, 5.0);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

// The rod's steady shape in the validation flow against the static
// elastica solved by SciPy's solve_bvp (tools/elastica_bvp.py, its numbers
// in tests/data/elastica_validation_flow.csv): the free end relative to
// the middle, and the steady drift velocity, at 1, 10 and 50 times the
// thesis's load (end deflections 0.09, 0.34 and 0.41 L), and a 30-degree
// arc at the thesis's load (its middle toward -U*). Above a load
// between 1 and 10 this symmetric steady state is unstable: a rounding-level
// asymmetry grows and the fibre turns to lie along the flow (seen in the
// runs, some ms after the shape has settled). So the rod's state compared
// is the most nearly steady bent one its run passes through: of the outputs
// (every 25 us over 5 ms) holding at least half the run's largest bending
// energy, the one with the smallest spread of the segments' rates of turn.
TEST(RodLargeDeflection, SteadyShapesMatchAnIndependentElasticaSolution) {
  std::ifstream file(std::string(FIBREFLOW_TEST_DATA_DIR) + "/elastica_validation_flow.csv");
  ASSERT_TRUE(file.good());
  std::string line;
  std::getline(file, line);
  const double L = testing::validation_length;
  while (std::getline(file, line)) {
    double arc = 0.0, load = 0.0, end_x = 0.0, end_y = 0.0, velocity = 0.0;
    ASSERT_EQ(
        std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &arc, &load, &end_x, &end_y, &velocity),
        5);
    const double kappa = arc * pi / 180.0 / L;
    double previous = 0.0;
    for (const int segments : {32, 64}) {
      const auto rod = make_rod(L, kappa, segments);
      const double peak = load * testing::validation_peak_load / rod->resistance().normal;
      const auto flow = std::make_shared<ValidationFlow>(peak, 0.0, L);
      FibreDynamics dynamics(rod, flow);
      const auto run = simulate(rod, flow, rod->rest_state({0.0, 0.0, pi / 2}),
                                uniform_times(0.0, 0.005, 200), tight());
      double calmest = HUGE_VAL, most_bent = 0.0;
      for (const Eigen::VectorXd& state : run.states)
        most_bent = std::max(most_bent, rod->elastic_energy(state));
      Eigen::VectorXd q, qdot;
      for (std::size_t k = 1; k < run.states.size(); ++k) {
        if (rod->elastic_energy(run.states[k]) < 0.5 * most_bent) continue;
        Eigen::VectorXd rate;
        dynamics.velocity(run.states[k], run.times[k], rate);
        const Eigen::ArrayXd turning = rate.tail(segments).array();
        const double spread = (turning - turning.mean()).abs().maxCoeff();
        if (spread < calmest) {
          calmest = spread;
          q = run.states[k];
          qdot = rate;
        }
      }
      const Vec2 end = rod->point(q, 0.5 * L) - rod->point(q, 0.0);
      const double error = (end - Vec2(end_x, end_y)).norm();
      std::printf("arc %g deg, load %g, N = %d: end off by %.3g L, drift %.6g m/s (BVP %.6g)\n",
                  arc, load, segments, error / L, qdot(0), velocity);
      if (segments == 64) {
        // The segments' O(h^2) error: below 2e-4 L at N = 64 and falling
        // about 4 times per doubling of N.
        EXPECT_LT(error, 2e-4 * L) << "load " << load;
        EXPECT_GT(previous / error, 3.0) << "load " << load;
        EXPECT_NEAR(qdot(0), velocity, 1e-3 * std::abs(velocity)) << "load " << load;
      }
      previous = error;
    }
    if (arc > 0.0) {
      // The modal model (m = 8) on the same arc, for docs/rod-model.md: its
      // arc length and drag directions are the undeflected arc's.
      const auto modal = testing::make_model(L, kappa, 8);
      const double peak = load * testing::validation_peak_load / modal->resistance().normal;
      const auto run =
          simulate(modal, std::make_shared<ValidationFlow>(peak, 0.0, L),
                   modal->rest_state({0.0, 0.0, pi / 2}), uniform_times(0.0, 0.005, 1), tight());
      const Vec2 end =
          modal->point(run.states.back(), 0.5 * L) - modal->point(run.states.back(), 0.0);
      std::printf("arc %g deg, load %g: modal m = 8 end off by %.3g L\n", arc, load,
                  (end - Vec2(end_x, end_y)).norm() / L);
    }
  }
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(RodRestShape, TracedArcGivesTheArcsSegmentAngles) {
  // A circular arc traced as 2001 points (in other units: scaled to L) must
  // give the arc's segment angles: chord directions, exact for the arc, to
  // the polyline's own chord error (1e-6 rad here).
  const double L = 3e-3, kappa = 0.8 / L;
  RestShapeSpec arc{L, kappa, {}, {}, {}};
  RestShapeSpec traced{L, 0.0, {}, {}, {}};
  const CircularArc exact(L, kappa);
  for (int k = 0; k <= 2000; ++k)
    traced.polyline.push_back(1e4 * exact.position(L * (k / 2000.0 - 0.5)));
  const Eigen::VectorXd a = segment_rest_angles(arc, 16), b = segment_rest_angles(traced, 16);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6);
  // The arc's own: kappa times each segment's middle, mean zero.
  for (int k = 0; k < 16; ++k) EXPECT_NEAR(a(k), kappa * L * ((k + 0.5) / 16 - 0.5), 1e-12);
}

TEST(RodRestShape, KinkTurnsTheSegmentsBeyondTheNearestJoint) {
  // A 60-degree kink at s = 0.1 mm on a straight 3 mm fibre of 16 segments
  // (h = 0.1875 mm) goes to the joint at s = 0.1875 mm (joint 9).
  const double L = 3e-3;
  RestShapeSpec shape{L, 0.0, {}, {{0.1e-3, pi / 3}}, {}};
  const Eigen::VectorXd theta = segment_rest_angles(shape, 16);
  for (int k = 1; k < 16; ++k)
    EXPECT_NEAR(theta(k) - theta(k - 1), k == 9 ? pi / 3 : 0.0, 1e-14) << "joint " << k;
  EXPECT_NEAR(theta.mean(), 0.0, 1e-15);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(RodRestShape, RefusesWhatTheSegmentsCannotHold) {
  // More than a quarter turn of curvature per segment, and kinks at one
  // joint adding up to half a turn, are refused (a message, not garbage
  // angles).
  const double L = 3e-3;
  // An arc of 324 degrees: a quarter turn per segment needs 4 of them.
  RestShapeSpec open_ring{L, 0.0, {{L, 1.8 * pi / L}}, {}, {}};
  EXPECT_THROW(segment_rest_angles(open_ring, 3), InputError);
  EXPECT_NO_THROW(segment_rest_angles(open_ring, 8));
  // Wound 32 times round, it crosses itself on any segments.
  RestShapeSpec spiral{L, 0.0, {{L, 64.0 * pi / L}}, {}, {}};
  EXPECT_THROW(segment_rest_angles(spiral, 32), InputError);
  try {
    segment_rest_angles(spiral, 128);
    ADD_FAILURE() << "a shape that crosses itself was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("crosses itself"), std::string::npos);
  }
  // A traced zigzag of 110 degrees per joint, after resampling, and a
  // traced figure 8 (it crosses itself).
  RestShapeSpec zigzag{L, 0.0, {}, {}, {}};
  for (int k = 0; k <= 8; ++k)
    zigzag.polyline.emplace_back(k * std::cos(55.0 * pi / 180.0),
                                 (k % 2) * std::sin(55.0 * pi / 180.0));
  EXPECT_THROW(segment_rest_angles(zigzag, 8), InputError);
  RestShapeSpec eight{L, 0.0, {}, {}, {}};
  for (int k = 0; k <= 200; ++k) {  // from one lobe's tip, round both lobes
    const double t = 0.5 * pi + 1.9 * pi * k / 200.0;
    eight.polyline.emplace_back(std::sin(t), std::sin(t) * std::cos(t));
  }
  try {
    segment_rest_angles(eight, 64);
    ADD_FAILURE() << "a traced figure 8 was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("crosses itself"), std::string::npos) << error.what();
  }
  RestShapeSpec folded{L, 0.0, {}, {{0.0, 0.6 * pi}, {0.01e-3, 0.6 * pi}}, {}};
  EXPECT_THROW(segment_rest_angles(folded, 16), InputError);
}

}  // namespace
}  // namespace fibreflow
