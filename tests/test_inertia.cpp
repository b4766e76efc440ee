// Fibre inertia (docs/inertia.md) against numbers from outside the code:
// the closed-form relaxation of a rigid fibre, the inertialess limit, the
// energy balance, the leading-order drift of a heavy particle, the two
// models against each other and a perfectly inelastic wall impact.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "fibreflow/contact/contact.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

constexpr double pi = std::numbers::pi;

std::string sci(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", value);
  return text;
}
constexpr double diameter = testing::validation_diameter;
const double area = 0.25 * pi * diameter * diameter;

using testing::make_rod;

/// A fibre of density rho_fibre in a fluid of density rho_fluid (0: no
/// fluid inertia), added mass coefficient 1.
FibreInertia inertia_of(double mass_per_length, double fluid_density) {
  FibreInertia inertia;
  inertia.mass_per_length = mass_per_length;
  inertia.displaced_mass_per_length = fluid_density * area;
  inertia.added_mass_per_length = fluid_density * area;
  return inertia;
}

IntegratorSettings tight() {
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-10;
  settings.absolute_tolerance = 1e-12;
  return settings;
}

/// q and qdot at every output time.
class MotionRecorder final : public IntegrationObserver {
 public:
  explicit MotionRecorder(const FibreOdeSystem& system) : system_(system) {}
  void at_output(double t, const std::vector<double>& y, double) override {
    times.push_back(t);
    q.push_back(system_.to_physical(y));
    qdot.push_back(system_.velocity_of(y));
  }
  std::vector<double> times;
  std::vector<Eigen::VectorXd> q, qdot;

 private:
  const FibreOdeSystem& system_;
};

struct Motion {
  std::vector<double> times;
  std::vector<Eigen::VectorXd> q, qdot;
};

/// Runs with inertia from q0 at qdot0 (empty: the inertialess velocity).
Motion simulate_inertial(std::shared_ptr<const FibreModel> model, FlowPtr flow,
                         const FibreInertia& inertia, const Eigen::VectorXd& q0,
                         Eigen::VectorXd qdot0, const std::vector<double>& times,
                         IntegratorSettings settings = tight(),
                         std::shared_ptr<const VelocityConstraint> constraint = nullptr) {
  FibreDynamics dynamics(std::move(model), std::move(flow));
  if (constraint) dynamics.set_constraint(constraint);
  if (qdot0.size() == 0) dynamics.velocity(q0, 0.0, qdot0);
  dynamics.set_inertia(inertia);
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(q0, qdot0);
  MotionRecorder recorder(system);
  integrate(system, y, 0.0, times, settings, recorder);
  return {recorder.times, recorder.q, recorder.qdot};
}

/// A fluid turning as a rigid body at rate omega about the origin: circular
/// streamlines, DU/Dt = -omega^2 x.
class SolidBodyRotation final : public FlowField {
 public:
  explicit SolidBodyRotation(double omega) : omega_(omega) {}
  Vec2 velocity(const Vec2& x, double) const override { return omega_ * Vec2(-x.y(), x.x()); }
  FlowSample sample(const Vec2& x, double t) const override {
    FlowSample s;
    s.velocity = velocity(x, t);
    s.gradient << 0.0, -omega_, omega_, 0.0;
    return s;
  }
  std::string describe() const override { return "solid-body rotation"; }

 private:
  double omega_;
};

// ---- 1. a rigid fibre released at rest in uniform flow ------------------

TEST(Inertia, RigidFibreAtRestRelaxesToTheFlowExactlyExponentially) {
  // Along its axis the fibre sees lambda, across it lambda + lambda_a:
  // V_t / U_t = 1 - exp(-k_t t / lambda), V_n / U_n = 1 - exp(-k_n t /
  // (lambda + lambda_a)), the closed form of lambda V' = k (U - V). It does
  // not turn (no torque about its middle in a uniform flow). Both models,
  // with and without the fluid's added mass; tolerance 1e-9 of |U|, ten
  // times the integrator's tolerance (1e-10; measured 5e-11 and 8e-11).
  const Vec2 U(1.0, 0.5);
  const double lambda = 1500.0 * area, phi = pi / 6.0;
  const Vec2 t_axis(std::cos(phi), std::sin(phi)), n_axis(-std::sin(phi), std::cos(phi));
  const std::vector<std::shared_ptr<const FibreModel>> models = {testing::make_model(1e-3, 0.0, 0),
                                                                 make_rod(1e-3, 0.0, 16)};
  for (const auto& model : models) {
    for (const double fluid_density : {0.0, 1000.0}) {
      SCOPED_TRACE(model->kind() + (fluid_density > 0.0 ? " with added mass" : " heavy"));
      const FibreInertia inertia = inertia_of(lambda, fluid_density);
      const Eigen::VectorXd q0 = model->rest_state({0.0, 0.0, phi});
      const Motion motion = simulate_inertial(model, std::make_shared<UniformFlow>(U), inertia, q0,
                                              Eigen::VectorXd::Zero(model->dof()),
                                              testing::uniform_times(0, 3e-3, 30));
      const ResistanceCoefficients& k = model->resistance();
      FibreDynamics probe(model, std::make_shared<UniformFlow>(U));
      probe.set_inertia(inertia);
      double worst = 0.0;
      for (std::size_t i = 0; i < motion.times.size(); ++i) {
        const double t = motion.times[i];
        const Vec2 V = probe.centroid_velocity(motion.q[i], motion.qdot[i]);
        const double expected_t = U.dot(t_axis) * (1.0 - std::exp(-k.tangential * t / lambda));
        const double expected_n =
            U.dot(n_axis) * (1.0 - std::exp(-k.normal * t / inertia.normal_mass()));
        worst = std::max(
            {worst, std::abs(V.dot(t_axis) - expected_t), std::abs(V.dot(n_axis) - expected_n)});
        EXPECT_NEAR(model->placement(motion.q[i])(2), phi, 1e-9);
      }
      EXPECT_LT(worst, 1e-9 * U.norm());
      RecordProperty(model->kind() + "_worst_velocity_error", sci(worst));
    }
  }
}

// ---- 2. the inertialess limit -----------------------------------------------

TEST(Inertia, ConvergesToTheInertialessTrajectoryLinearlyInTheStokesNumber) {
  // A bending 60-degree arc in shear (G = 100 1/s, 5 ms: half a strain
  // unit; the rod of 8 segments), started at the inertialess velocity. The state's difference
  // from the inertialess run is O(St), St = tau_n G: halving St must halve
  // it (ratio 2 within 10 %: the O(St^2) remainder at St <= 0.02), and at
  // St = 0.005 it is below 1 % of L.
  const double L = 3e-3, G = 100.0;
  const std::vector<std::shared_ptr<const FibreModel>> models = {
      testing::make_model(L, (pi / 3.0) / L, 4), make_rod(L, (pi / 3.0) / L, 8)};
  for (const auto& model : models) {
    SCOPED_TRACE(model->kind());
    const auto flow = std::make_shared<SimpleShearFlow>(G, 0.0);
    const Eigen::VectorXd q0 = model->rest_state({0.0, 0.0, 0.3});
    const std::vector<double> times = {0.005};
    IntegratorSettings settings;  // the O(St) differences sit far above 1e-8
    settings.relative_tolerance = 1e-8;
    settings.absolute_tolerance = 1e-11;
    const auto reference = testing::simulate(model, flow, q0, times, settings);
    const Eigen::VectorXd end = reference.states.back();
    const Eigen::VectorXd scale = model->state_scale();
    std::vector<double> differences;
    for (const double stokes : {0.02, 0.01, 0.005}) {
      const double lambda = stokes / G * model->resistance().normal;
      const Motion motion =
          simulate_inertial(model, flow, inertia_of(lambda, 0.0), q0, {}, times, settings);
      differences.push_back((motion.q.back() - end).cwiseQuotient(scale).norm());
    }
    for (std::size_t i = 0; i + 1 < differences.size(); ++i) {
      const double ratio = differences[i] / differences[i + 1];
      EXPECT_NEAR(ratio, 2.0, 0.2) << "St " << 0.02 / (1 << i);
      RecordProperty(model->kind() + "_ratio_" + std::to_string(i), sci(ratio));
    }
    EXPECT_LT(differences.back(), 1e-2);
  }
}

// ---- 3. energy ----------------------------------------------------------------

TEST(Inertia, PowerBalanceWithKineticEnergy) {
  // d(T + E)/dt = P_fluid: drag, the flow's acceleration force and the
  // added mass's (planar extension, where DU/Dt = eps^2 x is not zero). A
  // bending arc released at rest off the stagnation point; the work of the
  // fluid by Simpson's rule over 2000 intervals against the change of
  // T + E, relative to the work done either way (the integral of |P|):
  // 1e-6, the integrator's and the quadrature's error.
  const double L = 3e-3, eps = 200.0;
  const std::vector<std::shared_ptr<const FibreModel>> models = {
      testing::make_model(L, (pi / 3.0) / L, 4), make_rod(L, (pi / 3.0) / L, 8)};
  for (const auto& model : models) {
    SCOPED_TRACE(model->kind());
    const auto flow = std::make_shared<PlanarExtensionFlow>(eps, Vec2::Zero());
    const FibreInertia inertia = inertia_of(1500.0 * area, 1000.0);
    const Eigen::VectorXd q0 = model->rest_state({0.2e-3, 0.1e-3, 1.2});
    const int intervals = 2000;
    const Motion motion =
        simulate_inertial(model, flow, inertia, q0, Eigen::VectorXd::Zero(model->dof()),
                          testing::uniform_times(0.0, 4e-3, intervals));
    FibreDynamics probe(model, flow);
    probe.set_inertia(inertia);
    std::vector<double> power(motion.times.size());
    Eigen::VectorXd qddot;
    for (std::size_t i = 0; i < power.size(); ++i) {
      probe.acceleration(motion.q[i], motion.qdot[i], motion.times[i], qddot);
      power[i] = probe.fluid_power(motion.q[i], motion.qdot[i], qddot, motion.times[i]);
    }
    const double h = motion.times[1] - motion.times[0];
    double work = 0.0, gross = 0.0;
    for (int i = 0; i + 2 <= intervals; i += 2) {
      work += h / 3.0 * (power[i] + 4.0 * power[i + 1] + power[i + 2]);
      gross +=
          h / 3.0 * (std::abs(power[i]) + 4.0 * std::abs(power[i + 1]) + std::abs(power[i + 2]));
    }
    auto energy = [&](std::size_t i) {
      return probe.kinetic_energy(motion.q[i], motion.qdot[i]) + model->elastic_energy(motion.q[i]);
    };
    const double change = energy(power.size() - 1) - energy(0);
    EXPECT_GT(probe.kinetic_energy(motion.q.back(), motion.qdot.back()), 0.0);
    EXPECT_GT(model->elastic_energy(motion.q.back()), 0.0);
    EXPECT_LT(std::abs(change - work), 1e-6 * gross) << "change " << change << " work " << work;
    RecordProperty(model->kind() + "_relative_imbalance", sci(std::abs(change - work) / gross));
  }
}

// ---- 4. a heavy fibre crosses curved streamlines outward ---------------------

TEST(Inertia, HeavyFibreDriftsOutwardAsTheLeadingOrderCorrectionSays) {
  // In a fluid turning as a rigid body (circular streamlines), a short
  // heavy fibre moves at v = u - tau DU/Dt to first order (Maxey 1987),
  // DU/Dt = -omega^2 x: it drifts outward, r(t) = r0 exp(tau omega^2 t),
  // tau = (lambda - rho_f A) / k_n for a fibre lying along the streamline
  // (the added mass cancels to this order). Measured drift rate against
  // tau omega^2, St = tau omega from 0.005 to 0.04, without and with the
  // water's inertia: within tau_n omega (the next order; 0.6 to 0.75 of it
  // measured), sign always outward, growing with St; a neutrally buoyant
  // fibre does not drift (to 3 (tau_n omega)^2).
  const double L = 0.5e-3, omega = 100.0, r0 = 5e-3, duration = 0.02;
  const auto flow = std::make_shared<SolidBodyRotation>(omega);
  // A straight rod in a rigidly turning fluid is not bent (the normal part
  // of DU/Dt is the same all along it), so both models are rigid here.
  for (const std::shared_ptr<const FibreModel>& model :
       std::vector<std::shared_ptr<const FibreModel>>{testing::make_model(L, 0.0, 0),
                                                      make_rod(L, 0.0, 8)}) {
    SCOPED_TRACE(model->kind());
    const ResistanceCoefficients& k = model->resistance();
    const Eigen::VectorXd q0 = model->rest_state({r0, 0.0, pi / 2.0});  // along the streamline
    auto drift_rate = [&](const FibreInertia& inertia) {
      const Motion motion = simulate_inertial(model, flow, inertia, q0, {}, {duration});
      return std::log(model->centroid(motion.q.back()).norm() / r0) / duration;
    };
    double previous = 0.0;
    for (const double stokes : {0.005, 0.01, 0.02, 0.04}) {
      for (const double fluid_density : {0.0, 1000.0}) {
        // lambda chosen so that tau omega = St.
        const double lambda = stokes / omega * k.normal + fluid_density * area;
        const FibreInertia inertia = inertia_of(lambda, fluid_density);
        const double tau = (lambda - fluid_density * area) / k.normal;
        const double predicted = tau * omega * omega;
        const double measured = drift_rate(inertia);
        // The next order is O(tau_n omega), tau_n the relaxation time of the
        // whole normal mass (lambda + lambda_a: with water 4 to 6 x tau here).
        const double next_order = inertia.normal_relaxation_time(k) * omega;
        EXPECT_GT(measured, 0.0);
        EXPECT_NEAR(measured / predicted, 1.0, next_order)
            << "St " << stokes << " fluid " << fluid_density << " measured " << measured
            << " predicted " << predicted;
        if (fluid_density == 0.0) {
          EXPECT_GT(measured, previous);
          previous = measured;
          RecordProperty(model->kind() + "_drift_over_prediction_St_" + std::to_string(stokes),
                         sci(measured / predicted));
        }
      }
    }
    // Neutrally buoyant, lambda = rho_f A, tau_n omega = 0.04.
    const FibreInertia neutral = inertia_of(1000.0 * area, 1000.0);
    const double stokes = neutral.normal_relaxation_time(k) * omega;
    EXPECT_LT(std::abs(drift_rate(neutral)) / omega, 3.0 * stokes * stokes);
  }
}

// ---- 5. the two models with inertia -------------------------------------------

TEST(Inertia, ModalAndRodModelsAgreeAtSmallDeflection) {
  // A 60-degree arc, stiff enough that it bends little (0.4 % of L), in
  // shear at St = tau_n G = 0.3 (a wet pulp fibre in a fast screen), from
  // rest: the centroid and orientation of the modal (m = 8) and rod (N =
  // 8, few segments: with mass its bending modes ring and a finer rod costs
  // N^3.5) models after 5 ms. Inertialess the two differ by the rod's
  // discretisation (O(h^2)) and the modal model's small-deflection error,
  // 1.3e-3 L; with inertia they must differ by no more than twice that
  // (measured: 1.3e-3 L).
  const double L = 3e-3, G = 100.0, stiffness = 1e-10;
  const auto modal = testing::make_model(L, (pi / 3.0) / L, 8, {}, stiffness);
  const auto rod = make_rod(L, (pi / 3.0) / L, 8, stiffness);
  const auto flow = std::make_shared<SimpleShearFlow>(G, 0.0);
  const double lambda = 0.3 / G * modal->resistance().normal;  // St = 0.3
  const FibreInertia inertia = inertia_of(lambda, 0.0);
  const std::vector<double> times = {0.005};
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-8;
  settings.absolute_tolerance = 1e-11;
  auto compare = [&](bool inertial) {
    std::vector<Eigen::VectorXd> ends;
    for (const std::shared_ptr<const FibreModel>& model :
         std::vector<std::shared_ptr<const FibreModel>>{modal, rod}) {
      const Eigen::VectorXd q0 = model->rest_state({0.0, 0.0, 0.3});
      Eigen::VectorXd end;
      if (inertial) {
        end = simulate_inertial(model, flow, inertia, q0, Eigen::VectorXd::Zero(model->dof()),
                                times, settings)
                  .q.back();
      } else {
        end = testing::simulate(model, flow, q0, times, settings).states.back();
      }
      const Vec2 c = model->centroid(end);
      ends.push_back(Eigen::Vector3d(c.x() / L, c.y() / L, model->chord_angle(end)));
    }
    return (ends[0] - ends[1]).norm();
  };
  const double without = compare(false), with = compare(true);
  RecordProperty("inertialess_difference", sci(without));
  RecordProperty("inertial_difference", sci(with));
  EXPECT_LT(with, 2.0 * without + 1e-6) << "inertialess " << without;
  EXPECT_LT(with, 2e-3);
}

// ---- the start: settled in the flow --------------------------------------------

/// The kraft fibre of examples/inertia as a rod of N segments, 1500 kg/m^3
/// in water, in shear G = 500 1/s: St = tau_n G = 0.39.
struct HeavyRodInShear {
  explicit HeavyRodInShear(int segments)
      : rod(make_rod(3.6e-3, 1.0 / 6.875e-3, segments, 4.4e-12)),
        flow(std::make_shared<SimpleShearFlow>(500.0, 0.0)),
        dynamics(rod, flow) {
    dynamics.set_inertia(inertia_of(1500.0 * area, 1000.0));
  }
  double tau() const { return dynamics.inertia().normal_relaxation_time(rod->resistance()); }
  std::shared_ptr<RodModel> rod;
  FlowPtr flow;
  FibreDynamics dynamics;
};

TEST(Inertia, TheFastestBendingModeIsTheRodsShortestWave) {
  // omega tau_n of the fastest bending mode, measured from the massless
  // equations' fastest relaxation rate r as sqrt(r tau_n): it must grow as
  // N^2 (16 to 32 segments: 4 within 5 %) and lie between the continuum's
  // wave of length 2h, (pi N / L)^2 sqrt(EI / lambda_n) tau_n, and the
  // discrete chain's zigzag, (2 N / L)^2 sqrt(EI / lambda_n) tau_n.
  double quality[2];
  for (int i = 0; i < 2; ++i) {
    const int N = 16 << i;
    HeavyRodInShear heavy(N);
    FibreOdeSystem system(heavy.dynamics);
    quality[i] = system.measure_fastest_mode(heavy.rod->rest_state({0.0, 0.0, 0.3}), 0.0);
    const double omega_scale =
        std::sqrt(4.4e-12 / heavy.dynamics.inertia().normal_mass()) * heavy.tau();
    const double L = 3.6e-3;
    EXPECT_GT(quality[i], (2.0 * N / L) * (2.0 * N / L) * omega_scale) << "N " << N;
    EXPECT_LT(quality[i], (pi * N / L) * (pi * N / L) * omega_scale) << "N " << N;
    EXPECT_TRUE(system.has_stiff_oscillations()) << "N " << N;
    RecordProperty("quality_N" + std::to_string(N), sci(quality[i]));
  }
  EXPECT_NEAR(quality[1] / quality[0], 4.0, 0.2);
  // Eight segments ring less (omega tau_n about 40): BDF keeps its orders.
  HeavyRodInShear coarse(8);
  FibreOdeSystem coarse_system(coarse.dynamics);
  coarse_system.measure_fastest_mode(coarse.rod->rest_state({0.0, 0.0, 0.3}), 0.0);
  EXPECT_FALSE(coarse_system.has_stiff_oscillations());
}

TEST(Inertia, ASettledStartDoesNotSetTheBendingModesRinging) {
  // The rod of 32 segments released in its rest shape at the massless
  // velocity rings (its bending modes have omega tau_n about 660 and decay
  // over tau_n), and cvode-bdf follows the ringing step by step; settled
  // (FibreOdeSystem::settled_state) it starts on its slow motion. Over
  // 4 ms (5 tau_n): the settled run must take a fifth of the steps or
  // fewer, keep the placement it was given, and match a run at tolerances
  // 1e-10 / 1e-12 from the same start to 1e-5 L (the massless default
  // runs' accuracy, docs/numerics.md#default-tolerances).
  HeavyRodInShear heavy(32);
  FibreOdeSystem system(heavy.dynamics);
  const Eigen::VectorXd q0 = heavy.rod->rest_state({0.0, 0.0, 0.3});
  Eigen::VectorXd qdot0;
  heavy.dynamics.velocity(q0, 0.0, qdot0);
  const std::vector<double> ringing = system.to_scaled(q0, qdot0);
  const std::vector<double> settled = system.settled_state(q0, 0.0);
  const Eigen::Vector3d placed = heavy.rod->placement(system.to_physical(settled));
  EXPECT_LT((placed - heavy.rod->placement(q0)).norm(), 1e-12);
  IntegratorSettings settings;
  settings.method = IntegrationMethod::cvode_bdf;
  const std::vector<double> times = {0.0, 0.004};
  auto run = [&](std::vector<double> y, const IntegratorSettings& s, Eigen::VectorXd& end) {
    MotionRecorder recorder(system);
    const long steps = integrate(system, y, 0.0, times, s, recorder).accepted_steps;
    end = recorder.q.back();
    return steps;
  };
  Eigen::VectorXd end_ringing, end_settled, end_reference;
  const long steps_ringing = run(ringing, settings, end_ringing);
  const long steps_settled = run(settled, settings, end_settled);
  IntegratorSettings reference = tight();
  reference.method = IntegrationMethod::cvode_bdf;
  run(settled, reference, end_reference);
  const double L = 3.6e-3;
  const double error =
      (heavy.rod->centroid(end_settled) - heavy.rod->centroid(end_reference)).norm() / L;
  RecordProperty("steps_ringing", std::to_string(steps_ringing));
  RecordProperty("steps_settled", std::to_string(steps_settled));
  RecordProperty("settled_error_over_L", sci(error));
  EXPECT_LT(5 * steps_settled, steps_ringing);
  EXPECT_LT(error, 1e-5);
}

// ---- contact: a perfectly inelastic impact --------------------------------------

TEST(Inertia, WallImpactIsPerfectlyInelasticAndFrictionless) {
  // A rigid straight fibre thrown at the wall y = 0 at (0.3, -1) m/s in
  // still fluid. At contact its normal velocity is removed over the impact
  // time (a hundredth of tau_n): no rebound (v_y never above 1e-3 of the
  // impact speed afterwards), no penetration beyond 1e-3 of the radius
  // (the approach is slowed within the contact band already), and the
  // sliding velocity unchanged by the frictionless impact: it decays as in
  // free flight, exp(-k_t t / lambda), to 1e-3.
  const double L = 1e-3, radius = 0.5 * diameter;
  const auto model = testing::make_model(L, 0.0, 0);
  const Walls walls =
      walls_from_segments({{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_downstream}});
  const auto flow = std::make_shared<UniformFlow>(Vec2::Zero());
  const FibreInertia inertia = inertia_of(1500.0 * area, 1000.0);
  auto constraint = std::make_shared<ContactConstraint>(*model, walls, radius, radius, 2e4);
  const Eigen::VectorXd q0 = model->rest_state({0.0, radius + 20e-6, 0.0});
  const Eigen::Vector3d qdot0(0.3, -1.0, 0.0);
  const Motion motion =
      simulate_inertial(model, flow, inertia, q0, qdot0, testing::uniform_times(0.0, 1e-3, 1000),
                        tight(), constraint);
  const ResistanceCoefficients& k = model->resistance();
  const double tau_c = inertia.contact_time(k);
  double impact = -1.0, lowest = HUGE_VAL, worst_rebound = 0.0, worst_slide = 0.0;
  for (std::size_t i = 0; i < motion.times.size(); ++i) {
    const double t = motion.times[i], y = motion.q[i](1);
    lowest = std::min(lowest, y);
    if (impact < 0.0 && y - radius < 1e-7) impact = t;
    if (impact >= 0.0 && t > impact + 10.0 * tau_c)
      worst_rebound = std::max(worst_rebound, motion.qdot[i](1));
    const double slide = 0.3 * std::exp(-k.tangential * t / inertia.mass_per_length);
    worst_slide = std::max(worst_slide, std::abs(motion.qdot[i](0) - slide) / 0.3);
  }
  ASSERT_GT(impact, 0.0) << "the fibre never reached the wall";
  EXPECT_LT(worst_rebound, 1e-3 * 1.0);
  EXPECT_GT(lowest - radius, -1e-3 * radius);
  EXPECT_LT(worst_slide, 1e-3);
  EXPECT_NEAR(motion.q.back()(1), radius, 1e-7);  // resting on the wall
  RecordProperty("penetration_over_radius", sci((radius - lowest) / radius));
}

TEST(Inertia, AFibrePressedOnAWallDoesNotSinkIntoIt) {
  // A heavy rigid fibre released at rest 2 um above the wall y = 0 in a
  // uniform flow (0.5, -1) m/s that carries it along and presses it on the
  // wall. The contact force takes the drag's push as it comes, so the fibre
  // settles touching the wall, y = d/2 to 1e-9 m, and slides at the flow's
  // 0.5 m/s (frictionless), whatever the impact time (tau_n / 100 and
  // tau_n / 10). A force that only removed the velocity already reached
  // would let the drag hold it a_n t_c / k deep: 0.5 and 5 um here.
  const double L = 1e-3, radius = 0.5 * diameter;
  const auto model = testing::make_model(L, 0.0, 0);
  const Walls walls =
      walls_from_segments({{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_downstream}});
  const auto flow = std::make_shared<UniformFlow>(Vec2(0.5, -1.0));
  auto constraint = std::make_shared<ContactConstraint>(*model, walls, radius, radius, 2e4);
  for (const double fraction : {0.01, 0.1}) {
    FibreInertia inertia = inertia_of(1500.0 * area, 1000.0);
    inertia.impact_time = fraction * inertia.normal_relaxation_time(model->resistance());
    const Eigen::VectorXd q0 = model->rest_state({0.0, radius + 2e-6, 0.0});
    const Motion motion =
        simulate_inertial(model, flow, inertia, q0, Eigen::VectorXd::Zero(model->dof()),
                          testing::uniform_times(0.0, 20e-3, 40), tight(), constraint);
    double lowest = HUGE_VAL;
    for (const Eigen::VectorXd& q : motion.q) lowest = std::min(lowest, q(1));
    EXPECT_NEAR(motion.q.back()(1), radius, 1e-9) << "impact time " << fraction << " tau_n";
    EXPECT_GT(lowest, radius - 1e-9) << "impact time " << fraction << " tau_n";
    EXPECT_NEAR(motion.qdot.back()(0), 0.5, 1e-6);
    EXPECT_NEAR(motion.qdot.back()(1), 0.0, 1e-6);
    RecordProperty("pressed_end_gap_" + std::to_string(fraction), sci(motion.q.back()(1) - radius));
  }
}

// The inertial Jacobian (FibreDynamics::acceleration_jacobian) holds the
// drag and the bending stiffness exactly and leaves out the terms of size
// tau_n |qdot| / L. A curled rod at its rest shape moving with a uniform
// flow has no acceleration, no slip and no rotation, so every term left
// out vanishes there: the Jacobian equals the differenced one (to the
// differences' own error, sqrt(eps) relative). Away from that state it is
// an approximation, which cvode-bdf's Newton iterations take and the
// Rosenbrock methods do not (OdeSystem::jacobian_is_exact).
TEST(Inertia, TheJacobianIsExactWhereTheInertialTermsVanish) {
  for (const bool fluid : {false, true}) {
    const auto rod = make_rod(3e-3, (pi / 3.0) / 3e-3, 16, 1e-11);
    const Vec2 U(0.2, -0.05);
    FibreDynamics dynamics(rod, std::make_shared<UniformFlow>(U));
    dynamics.set_inertia(inertia_of(1500.0 * area, fluid ? 1000.0 : 0.0));
    FibreOdeSystem system(dynamics);
    const Eigen::VectorXd q = rod->rest_state({1e-3, 2e-3, 0.4});
    const Eigen::VectorXd qdot = dynamics.rigid_velocity(q, U, 0.0);
    const std::vector<double> y = system.to_scaled(q, qdot);
    const int n = system.size();
    ASSERT_FALSE(system.jacobian_is_exact());
    Eigen::MatrixXd analytic(n, n), differenced(n, n);
    ASSERT_TRUE(system.jacobian(y.data(), 0.0, analytic.data()));
    std::vector<double> f0(n), f1(n), shifted = y;
    system.rhs(y.data(), 0.0, f0.data());
    for (int j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(y[j]));
      shifted[j] = y[j] + h;
      system.rhs(shifted.data(), 0.0, f1.data());
      shifted[j] = y[j];
      for (int i = 0; i < n; ++i) differenced(i, j) = (f1[i] - f0[i]) / h;
    }
    const double size = differenced.cwiseAbs().maxCoeff();
    EXPECT_LT((analytic - differenced).cwiseAbs().maxCoeff(), 1e-5 * size)
        << (fluid ? "with" : "without") << " the fluid's inertia";
    // Not vacuous: the stiff blocks are there.
    EXPECT_GT(analytic.bottomRightCorner(n / 2, n / 2).cwiseAbs().maxCoeff(), 1.0);
  }
}

}  // namespace
}  // namespace fibreflow
