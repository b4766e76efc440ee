// Wall geometry, contact location and classification, and the critical
// starting height of the screen slot (thesis 7.2).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/contact/contact.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/screening.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

TEST(Walls, SegmentDistances) {
  using V = Eigen::Vector2d;
  EXPECT_DOUBLE_EQ(segment_distance(V(0, 0), V(1, 0), V(0, 1), V(1, 1)), 1.0);      // parallel
  EXPECT_DOUBLE_EQ(segment_distance(V(0, 0), V(1, 1), V(0, 1), V(1, 0)), 0.0);      // crossing
  EXPECT_DOUBLE_EQ(segment_distance(V(0, 0), V(1, 0), V(2, 0), V(3, 1)), 1.0);      // end to end
  EXPECT_NEAR(segment_distance(V(0, 0), V(2, 0), V(1, 0.5), V(1, 3)), 0.5, 1e-15);  // end to side
  V on_p, on_q;
  segment_distance(V(0, 0), V(2, 0), V(1, 0.5), V(1, 3), &on_p, &on_q);
  EXPECT_TRUE(on_p.isApprox(V(1, 0)));
  EXPECT_TRUE(on_q.isApprox(V(1, 0.5)));
  // Pieces of one straight line a gap apart, at angles where the nodes'
  // rounding leaves the cross product a few ulps from 0 (a straight rod's
  // segments): the gap, not a crossing (found by a kinked rod of a drawn
  // length that was refused as crossing itself).
  for (int k = 1; k <= 2000; ++k) {
    const double angle = -0.5235987755982988 + 1e-4 * k, h = 1.39826e-3 / 16 * (1 + 1e-3 * k);
    const V t(std::cos(angle), std::sin(angle));
    std::vector<V> nodes(6, V::Zero());
    for (int i = 0; i < 5; ++i) nodes[i + 1] = nodes[i] + h * t;
    ASSERT_NEAR(segment_distance(nodes[2], nodes[3], nodes[4], nodes[5]), h, 1e-9 * h) << k;
  }
}

class Watch final : public IntegrationObserver {
 public:
  Watch(ContactMonitor& monitor, const FibreOdeSystem& system)
      : monitor_(monitor), system_(system) {}
  void at_output(double, const std::vector<double>&, double) override {}
  bool locates_events() const override { return true; }
  double locate_event(const StepInterpolant& step) override {
    return monitor_.locate(step, system_);
  }

 private:
  ContactMonitor& monitor_;
  const FibreOdeSystem& system_;
};

struct CarryResult {
  ContactEvent event;
  bool found = false;
  double end_time = 0.0;
};

// A rigid straight fibre (L = 3 mm, d = 30 um) carried by a uniform flow
// toward the given walls.
CarryResult carry(const Vec2& velocity, const Eigen::Vector3d& placement, Walls walls,
                  IntegrationMethod method) {
  auto model = testing::make_model(3e-3, 0.0, 0);
  auto flow = std::make_shared<UniformFlow>(velocity);
  FibreDynamics dynamics(model, flow);
  FibreOdeSystem system(dynamics);
  ContactMonitor monitor(model, std::move(walls));
  std::vector<double> y = system.to_scaled(placement);
  Watch watch(monitor, system);
  IntegratorSettings settings;
  settings.method = method;
  const IntegrationStats stats = integrate(system, y, 0.0, {0.1}, settings, watch);
  CarryResult run;
  run.found = monitor.event().has_value();
  if (run.found) run.event = *monitor.event();
  run.end_time = stats.end_time;
  return run;
}

TEST(Contact, PlacementBoundNeverExceedsTheClearance) {
  // The contact watch skips a step when this bound, from (X, Y, phi, eta)
  // alone, rules a wall out; it must stay below the exact clearance for
  // any placement and deflection: 2000 random ones over the slot channel
  // (a curled, deflected fibre, all walls watched, the outlet included).
  auto model = testing::make_model(3.6e-3, 1.0 / 6.875e-3, 3);
  const ContactMonitor monitor(model, slot_channel_walls(SlotChannelSpec{}));
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int tight = 0;
  for (int k = 0; k < 2000; ++k) {
    Eigen::VectorXd q(model->dof());
    q << -12e-3 + 20e-3 * unit(random), -0.5e-3 + 2.5e-3 * unit(random),
        2.0 * std::numbers::pi * unit(random), 2e-4 * (unit(random) - 0.5),
        1e-4 * (unit(random) - 0.5), 5e-5 * (unit(random) - 0.5);
    const double bound = monitor.placement_lower_bound(q);
    const double exact = monitor.clearance(q).value;
    EXPECT_LE(bound, exact + 1e-15) << "placement " << q.transpose();
    if (exact > 0.0 && bound > 0.5 * exact) ++tight;
  }
  // Not vacuous: for a good share of the fibres clear of the walls the
  // bound is within a factor 2 of the clearance.
  EXPECT_GT(tight, 100);
}

class ContactMethods : public ::testing::TestWithParam<IntegrationMethod> {};

TEST_P(ContactMethods, ContactTimeIsLocatedToTheTolerance) {
  // Moving at 0.1 m/s, the leading end (radius included) reaches the wall
  // x = 3 mm when X + L/2 + d/2 = 3 mm: t = 14.85 ms. The monitor bisects
  // to 1e-9 s; the step's interpolant is exact for this linear motion.
  Walls walls;
  walls.segments = {{Vec2(3e-3, -1e-3), Vec2(3e-3, 1e-3), WallRole::slot_downstream}};
  const CarryResult run = carry({0.1, 0.0}, Eigen::Vector3d(0.0, 0.0, 0.0), walls, GetParam());
  ASSERT_TRUE(run.found);
  EXPECT_NEAR(run.event.time, 14.85e-3, 2e-9);
  EXPECT_EQ(run.event.outcome, ContactOutcome::enters);
  EXPECT_NEAR(run.event.clearance.value, 0.0, 1e-9 * 0.1 + 1e-15);
  EXPECT_DOUBLE_EQ(run.end_time, run.event.time);  // the run stops there
}

INSTANTIATE_TEST_SUITE_P(Methods, ContactMethods,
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

// A step over [0, 1] along which a point passes through a thin wall at
// x = 0.5: the unsigned distance |x - 0.5| is zero once, between two of
// the eight samples of a plain scan (x = t / 8 + 0.43, passing 0.5 at
// t = 0.56). With its speed bound (|dg/dt| = 1/8) first_zero finds it, to
// the tolerance, in fewer evaluations than the scan has samples when the
// wall is far.
TEST(Contact, FirstZeroFindsACrossingBetweenSamples) {
  struct Line final : StepInterpolant {
    double t_begin() const override { return 0.0; }
    double t_end() const override { return 1.0; }
    void state(double t, std::vector<double>& y) const override { y.assign(1, t / 8 + 0.43); }
  } step;
  int evaluations = 0;
  auto distance = [&](double wall) {
    return [&, wall](double t) {
      std::vector<double> y;
      step.state(t, y);
      ++evaluations;
      return std::abs(y[0] - wall);
    };
  };
  EXPECT_LT(first_zero(step, distance(0.5), 1e-12), 0.0) << "the plain scan misses it";
  const double hit = first_zero(step, distance(0.5), 1e-12, 8, 1.0 / 8);
  EXPECT_NEAR(hit, 0.56, 1e-11);
  evaluations = 0;
  EXPECT_LT(first_zero(step, distance(2.0), 1e-12, 8, 1.0 / 8), 0.0);
  EXPECT_LE(evaluations, 2) << "far from the wall: one sample decides";
}

// The per-axis bounds the watch uses for a fibre carried along a wall:
// each at least every sampled point's move along its axis, at most the
// whole-move bound, and for a pure translation along x nothing along y.
TEST(Contact, AxisDisplacementBoundsHoldForEveryPoint) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const std::shared_ptr<const FibreModel> models[] = {
      testing::make_model(3.6e-3, 1.0 / 6.875e-3, 3), testing::make_rod(3.6e-3, 150.0, 16)};
  for (const auto& model : models) {
    const FibreSamples samples(*model, 65);
    Eigen::Matrix2Xd pa, pb;
    // Moves of 0.2 mm, turns of 0.05 rad and mode amplitudes of 10 um (the
    // rod's state is all angles after its middle joint).
    const bool rod = dynamic_cast<const RodModel*>(model.get()) != nullptr;
    for (int k = 0; k < 500; ++k) {
      const Eigen::VectorXd a = model->rest_state(
          Eigen::Vector3d(1e-3 * unit(random), 1e-3 * unit(random), 3.0 * unit(random)));
      Eigen::VectorXd b = a;
      for (Eigen::Index i = 0; i < b.size(); ++i)
        b(i) += (i < 2 ? 2e-4 : i == 2 || rod ? 0.05 : 1e-5) * unit(random);
      const Eigen::Vector2d axis = model->axis_displacement_bounds(a, b);
      samples.points(a, pa);
      samples.points(b, pb);
      const Eigen::Array2d moved = (pb - pa).cwiseAbs().rowwise().maxCoeff().array();
      EXPECT_TRUE((moved <= axis.array() + 1e-15).all())
          << moved.transpose() << " > " << axis.transpose();
      EXPECT_LE(axis.maxCoeff(), model->displacement_bound(a, b) + 1e-15);
    }
    const Eigen::VectorXd a = model->rest_state(Eigen::Vector3d(0.0, 1e-4, 0.3));
    const Eigen::VectorXd b = model->rest_state(Eigen::Vector3d(5e-4, 1e-4, 0.3));
    EXPECT_NEAR(model->axis_displacement_bounds(a, b).x(), 5e-4, 1e-15);
    EXPECT_EQ(model->axis_displacement_bounds(a, b).y(), 0.0);
  }
}

// A step whose path dips toward the wall and comes back: a rigid straight
// fibre carried 1 mm along a wall, its height r + 1 um at the step's
// start, middle and end, y = y0 + c u (1 - u) (u - 1/2) in between (u the
// step's fraction, a cubic like the integrator's dense output), c such
// that the dip (0.0481 c) is 2 um. Bounds from the step's ends and middle
// alone would see no move toward the wall; the watch finds the touch at
// the first u where the dip reaches 1 um.
TEST(Contact, ATouchWithinAStepWhosePathReturnsIsFound) {
  const double r = 0.5 * testing::validation_diameter, y0 = r + 1e-6, c = 2e-6 / 0.0481125;
  auto model = testing::make_model(3e-3, 0.0, 0);
  FibreDynamics dynamics(model, std::make_shared<UniformFlow>(Vec2(1.0, 0.0)));
  const FibreOdeSystem system(dynamics);
  struct Dip final : StepInterpolant {
    const FibreOdeSystem* system = nullptr;
    double y0 = 0.0, c = 0.0;
    double t_begin() const override { return 0.0; }
    double t_end() const override { return 1e-3; }
    void state(double t, std::vector<double>& y) const override {
      const double u = t / t_end();
      y = system->to_scaled(
          Eigen::Vector3d(-5e-3 + 1e-3 * u, y0 + c * u * (1 - u) * (u - 0.5), 0.0));
    }
  } step;
  step.system = &system;
  step.y0 = y0;
  step.c = c;
  Walls walls;
  walls.segments = {{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_upstream}};
  walls.outlet_x = 30e-3;
  ContactMonitor monitor(model, walls);
  const double hit = monitor.locate(step, system);
  // The touch: c u (1 - u) (u - 1/2) = -1 um, by bisection on u in (0, 0.2113).
  double lo = 0.0, hi = 0.5 - 0.5 / std::sqrt(3.0);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (c * mid * (1 - mid) * (mid - 0.5) > -1e-6 ? lo : hi) = mid;
  }
  ASSERT_GE(hit, 0.0) << "the dip into the wall is missed";
  EXPECT_NEAR(hit, hi * 1e-3, 2e-9);
}

// A fibre carried fast along a wall 1e-10 m clear of it. Bounded by its
// whole speed, the watch's samples would shrink to the 1e-9 s time
// tolerance (a million a step); by the speed toward each wall a step
// takes a few. Drifting toward the wall at 1e-6 m/s it touches it at
// 1e-4 s, which the watch still finds to its tolerance.
TEST(Contact, AFibreCarriedAlongAWallCloseToItIsWatchedInFewSamples) {
  const double r = 0.5 * testing::validation_diameter, clearance = 1e-10;
  auto run = [&](double drift, long& evaluations) {
    Walls walls;
    walls.segments = {{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_upstream}};
    walls.outlet_x = 30e-3;
    auto model = testing::make_model(3e-3, 0.0, 0);
    auto flow = std::make_shared<UniformFlow>(Vec2(0.5, -drift));
    FibreDynamics dynamics(model, flow);
    FibreOdeSystem system(dynamics);
    ContactMonitor monitor(model, std::move(walls));
    std::vector<double> y = system.to_scaled(Eigen::Vector3d(-10e-3, r + clearance, 0.0));
    Watch watch(monitor, system);
    const IntegrationStats stats = integrate(system, y, 0.0, {0.01}, IntegratorSettings{}, watch);
    evaluations = monitor.clearance_evaluations();
    return std::make_pair(monitor.event(), stats.end_time);
  };
  long parallel = 0, drifting = 0;
  const auto [no_touch, end] = run(0.0, parallel);
  EXPECT_FALSE(no_touch.has_value());
  EXPECT_DOUBLE_EQ(end, 0.01);
  EXPECT_LT(parallel, 50);
  const auto [touch, at] = run(1e-6, drifting);
  ASSERT_TRUE(touch.has_value());
  EXPECT_EQ(touch->outcome, ContactOutcome::other_wall);
  EXPECT_NEAR(touch->time, clearance / 1e-6, 2e-9);
  EXPECT_LT(drifting, 100);
}

// The watch against a dense scan: straight and curled, flexible fibres
// (modal and rod models) carried by a shear tilted toward the slotted
// wall, so that they turn and bend while they approach it, every wall of
// the slot channel watched. The states at 2001 times come from the same
// integration without the watch; no sample before the watch's first touch
// may be inside a wall (the watch missed nothing), and a run the watch
// lets finish has no sample inside one.
TEST(Contact, TheWatchMissesNoTouchADenseScanFinds) {
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Walls walls = slot_channel_walls(SlotChannelSpec{});
  int touched = 0, cases = 0;
  for (int k = 0; k < 120; ++k) {
    const double curvature = (k % 2 ? 1.0 : 0.0) / 6.875e-3 * (0.5 + unit(random));
    // Every fourth a rod of 16 segments, the others the modal model.
    const std::shared_ptr<const FibreModel> model =
        k % 4 == 3
            ? std::shared_ptr<const FibreModel>(testing::make_rod(3e-3, curvature, 16, 1e-10))
            : testing::make_model(3e-3, curvature, 3, {}, 1e-10);
    const double tilt = -0.1 - 0.4 * unit(random), shear = 200.0 + 800.0 * unit(random);
    const auto flow = std::make_shared<TransformedFlow>(
        std::make_shared<SimpleShearFlow>(shear, -1e-3 * unit(random)), tilt, Vec2::Zero());
    // Within 0.4 rad of the channel's axis, an arc's ends toward or away
    // from the slotted wall, so that the fibre fits in the channel.
    const Eigen::Vector3d placement(-4e-3 + 8e-3 * unit(random), 0.4e-3 + 1.2e-3 * unit(random),
                                    0.8 * (unit(random) - 0.5) + (k % 3 ? 0.0 : std::numbers::pi));
    const double end = 0.02;
    FibreDynamics dynamics(model, flow);
    FibreOdeSystem system(dynamics);
    ContactMonitor monitor(model, walls);
    if (monitor.clearance(model->rest_state(placement)).value <= 0.0) continue;  // starts inside
    ++cases;
    auto integrate_case = [&](IntegrationObserver& observer, const std::vector<double>& times) {
      std::vector<double> y = system.to_scaled(model->rest_state(placement));
      integrate(system, y, 0.0, times, IntegratorSettings{}, observer);
    };
    Watch watch(monitor, system);
    integrate_case(watch, {end});
    testing::Recorder recorder(system);
    integrate_case(recorder, testing::uniform_times(0.0, end, 2000));
    const double touch = monitor.event() ? monitor.event()->time : HUGE_VAL;
    if (monitor.event()) ++touched;
    for (std::size_t i = 0; i < recorder.times.size() && recorder.times[i] < touch - 1e-9; ++i)
      ASSERT_GT(monitor.clearance(recorder.states[i]).value, 0.0)
          << "case " << k << ": inside a wall at t = " << recorder.times[i] << " s, the watch's "
          << (monitor.event() ? fmt::format("first touch at {} s", touch) : "run untouched");
  }
  EXPECT_GT(touched, cases / 2) << "not vacuous: most of the " << cases << " fibres reach a wall";
}

TEST(Contact, OutcomesFollowTheWallTouched) {
  Walls walls;
  walls.segments = {{Vec2(0.0, -1e-3), Vec2(0.0, 0.0), WallRole::slot_downstream},
                    {Vec2(0.0, 0.0), Vec2(10e-3, 0.0), WallRole::channel_downstream}};
  walls.has_corner = true;
  walls.corner = Vec2::Zero();
  walls.outlet_x = 20e-3;
  // Falling onto the channel wall beyond the slot: passes.
  CarryResult run =
      carry({0.0, -0.1}, Eigen::Vector3d(5e-3, 1e-3, 0.0), walls, IntegrationMethod::rosenbrock4);
  ASSERT_TRUE(run.found);
  EXPECT_EQ(run.event.outcome, ContactOutcome::passes);
  EXPECT_NEAR(run.event.time, (1e-3 - 15e-6) / 0.1, 2e-9);
  // Moving along below the corner into the slot's downstream wall: enters.
  run = carry({0.1, 0.0}, Eigen::Vector3d(-3e-3, -0.5e-3, 0.0), walls,
              IntegrationMethod::rosenbrock4);
  EXPECT_EQ(run.event.outcome, ContactOutcome::enters);
  // Tilted so that its upper end meets the corner point itself: corner.
  const double angle = 0.3;
  const double offset = 1.5e-3 * std::sin(angle);  // end 1.5 mm along the fibre
  run = carry({0.1, 0.0}, Eigen::Vector3d(-5e-3, -offset + 0.0, angle), walls,
              IntegrationMethod::rosenbrock4);
  EXPECT_EQ(run.event.outcome, ContactOutcome::corner);
  // Carried out through the outlet.
  Walls open = walls;
  open.segments.resize(1);
  open.segments[0] = {Vec2(0.0, -1e-3), Vec2(0.0, -0.9e-3), WallRole::slot_downstream};
  run = carry({0.5, 0.0}, Eigen::Vector3d(1e-3, 1e-3, 0.0), open, IntegrationMethod::rosenbrock4);
  EXPECT_EQ(run.event.outcome, ContactOutcome::left_domain);
  EXPECT_NEAR(run.event.time, (20e-3 - 1e-3 - 1.5e-3) / 0.5, 2e-9);
  // Nothing in the way: out of time.
  run = carry({0.0, 0.1}, Eigen::Vector3d(5e-3, 1e-3, 0.0), open, IntegrationMethod::rosenbrock4);
  EXPECT_FALSE(run.found);
}

// ---- the thesis's screen-slot result (7.2) ---------------------------------

std::string slot_case(double length, double stiffness, double radius) {
  const std::string curvature = radius > 0 ? fmt::format("radius_of_curvature = {}\n", radius) : "";
  return fmt::format("[fibre]\nlength = {}\ndiameter = 3.0e-5\nbending_stiffness = {}\n", length,
                     stiffness) +
         curvature +
         "modes = 3\n[flow]\ntype = \"slot-channel\"\nfine_spacing = 0.025e-3\ncoarse_spacing = "
         "0.2e-3\n"
         "cache_file = \"\"\n[initial]\nmidpoint = [-10.25e-3, 0.8e-3]\norientation_deg = 180.0\n"
         "[integrator]\nend_time = 0.1\n";
}

TEST(CriticalHeight, CurledFibresEnterFromHigherThanStraightOnes) {
  // Thesis 7.2: with the same length and stiffness, the 30 deg arcs' H_fcrit
  // lies 35-80 % above the straight fibres'. Our flow differs from the
  // thesis's, so only the ordering is asserted, with a margin far above the
  // 5 um bisection tolerance: curled above straight by more than 20 %.
  struct Fibre {
    const char* name;
    double length, stiffness, radius;
  };
  for (const auto& [name, length, stiffness, radius] :
       {Fibre{"nylon", 3.0e-3, 3.29e-10, 5.730e-3}, Fibre{"kraft", 3.6e-3, 4.4e-12, 6.875e-3}}) {
    const CaseDescription straight =
        read_case_text(slot_case(length, stiffness, 0.0), "straight.toml");
    const CaseDescription curled =
        read_case_text(slot_case(length, stiffness, radius), "curled.toml");
    const double h_straight =
        find_critical_height(straight, 0.05e-3, 1.0e-3, 5e-6, 12).critical_height;
    const double h_curled = find_critical_height(curled, 0.3e-3, 1.0e-3, 5e-6, 12).critical_height;
    EXPECT_GT(h_curled, 1.2 * h_straight)
        << name << ": straight " << h_straight << " m, curled " << h_curled;
  }
}

TEST(CriticalHeight, ContinuedRuleDecidesLikeTheFirstContactForAStiffStraightFibre) {
  // The nylon fibre (stiff, straight) released well below its first-contact
  // H_fcrit (0.23 mm on this grid) touches the slot's downstream wall and,
  // held there by the contact forces, is drawn into the slot: enters; from
  // well above it slides along the wall beyond the slot: passes. The
  // screen's decision must agree with the first-contact rule away from
  // H_fcrit (the two rules' H_fcrit differ by 1 % on the default grid,
  // docs/slot.md).
  const CaseDescription c = read_case_text(slot_case(3.0e-3, 3.29e-10, 0.0), "nylon.toml");
  const FlowPtr flow = make_flow(c.flow);
  for (const auto& [height, expected] :
       {std::pair{0.12e-3, ContactOutcome::enters}, std::pair{0.45e-3, ContactOutcome::passes}}) {
    EXPECT_EQ(to_string(run_contact_trial(c, flow, height, ContactRule::first_contact).outcome),
              to_string(expected))
        << height;
    EXPECT_EQ(to_string(run_contact_trial(c, flow, height, ContactRule::continued).outcome),
              to_string(expected))
        << height;
  }
}

TEST(CriticalHeight, ReferencePointsFollowTheArcsGeometry) {
  // The 30 deg kraft arc (L = 3.6 mm, r = 6.875 mm), ends toward the wall
  // (phi = 180 deg): its ends lie a sagitta r (1 - cos(alpha/2)) below the
  // midpoint, its centroid r (1 - sin(alpha/2) / (alpha/2)) below it.
  const double L = 3.6e-3, r = 6.875e-3, half = 0.5 * L / r;
  const double sagitta = r * (1.0 - std::cos(half));
  const double centroid_drop = r * (1.0 - std::sin(half) / half);
  const CaseDescription c = read_case_text(slot_case(L, 4.4e-12, r), "curled.toml");
  const double H = 0.4e-3;
  EXPECT_NEAR(midpoint_y_for_height(c, 0.0, H, HeightReference::midpoint), H, 1e-15);
  EXPECT_NEAR(midpoint_y_for_height(c, 0.0, H, HeightReference::lowest), H + sagitta, 1e-12);
  EXPECT_NEAR(midpoint_y_for_height(c, 0.0, H, HeightReference::leading_end), H + sagitta, 1e-12);
  EXPECT_NEAR(midpoint_y_for_height(c, 0.0, H, HeightReference::centroid), H + centroid_drop,
              1e-12);
  // hfcrit's default low end: the lowest height at which the fibre, radius
  // included, clears the slotted wall: d/2 above it for its lowest point.
  const Scenario scenario(c);
  EXPECT_NEAR(lowest_fitting_height(scenario, HeightReference::lowest), 0.5 * c.fibre.diameter,
              1e-9);
  EXPECT_NEAR(lowest_fitting_height(scenario, HeightReference::midpoint),
              sagitta + 0.5 * c.fibre.diameter, 1e-9);
}

TEST(CriticalHeight, ShorterOrMoreFlexibleStraightFibresEnterFromHigher) {
  // Lawryshyn's result for straight fibres, which the thesis cites: shorter
  // or more flexible fibres have higher H_fcrit. On the default grid the
  // model gives 0.398 mm at L = 1 mm against 0.208 mm at 4 mm (EI = 1e-11
  // N m^2), and at L = 4 mm 0.270 mm at EI = 1e-12 against 0.192 mm at 1e-9
  // (docs/slot.md); asserted here on a coarser grid with margins of a third
  // of those differences, far above the 5 um bisection tolerance.
  auto hfcrit = [](double length, double stiffness) {
    const CaseDescription c = read_case_text(slot_case(length, stiffness, 0.0), "straight.toml");
    return find_critical_height(c, 0.05e-3, 1.0e-3, 5e-6, 12).critical_height;
  };
  const double short_fibre = hfcrit(1.0e-3, 1e-11), long_fibre = hfcrit(4.0e-3, 1e-11);
  EXPECT_GT(short_fibre, 1.3 * long_fibre) << short_fibre << " " << long_fibre;
  const double flexible = hfcrit(4.0e-3, 1e-12), stiff = hfcrit(4.0e-3, 1e-9);
  EXPECT_GT(flexible, 1.12 * stiff) << flexible << " " << stiff;
}

TEST(CriticalHeight, AnEnteringWindowBetweenScannedHeightsIsFound) {
  // A stiff 2 mm straight fibre enters only from a window about 70 um wide
  // (0.214-0.283 mm on the default grid; its top 0.285 mm on this test's),
  // with corner touches below it and a thin band of them above: the 12
  // scanned heights from 20 um, 89 um apart, touch the corner (0.109, 0.198
  // and 0.287 mm on this grid) or pass. Beside a corner touch above the
  // highest scanned height that enters, the search refines the scan
  // (critical_height_refinement), so H_fcrit is the window's top: against
  // the highest of 61 heights 0.5 um apart over 0.265-0.295 mm that enters,
  // within the bisection's tolerance plus that spacing (1.5 um; measured
  // 0.3 um). Without the refinement the search finds no entering height.
  const CaseDescription c = read_case_text(slot_case(2.0e-3, 1e-10, 0.0), "straight.toml");
  const Scenario scenario(c);
  const double low = 20e-6, high = 1.0e-3, tolerance = 1e-6;
  const CriticalHeight search = find_critical_height(scenario, low, high, tolerance, 12);
  int scanned_entering = 0;
  for (int k = 0; k < 12; ++k) scanned_entering += enters_slot(search.trials[k].outcome);
  double top = -1.0;
  for (int k = 0; k <= 60; ++k) {
    const double height = 0.265e-3 + 0.5e-6 * k;
    if (enters_slot(run_contact_trial(scenario, height).outcome)) top = height;
  }
  std::printf(
      "2 mm, EI = 1e-10: %d of 12 scanned enter; H_fcrit %.6f mm (%zu trials); the "
      "highest of 61 heights to enter %.6f mm\n",
      scanned_entering, search.critical_height * 1e3, search.trials.size(), top * 1e3);
  EXPECT_EQ(scanned_entering, 0);  // the case this test is about
  ASSERT_GT(top, 0.265e-3);        // the window's top lies in the fine scan
  EXPECT_LT(top, 0.295e-3);
  EXPECT_NEAR(search.critical_height, top, tolerance + 0.5e-6);
  EXPECT_LT(search.trials.size(), 60u);  // the refinement is local
}

TEST(CriticalHeight, AStraightFibreTurnedByHalfTurnsIsTheSameFibre) {
  // A straight fibre at 0, 180 and 360 deg is one fibre: the same trial
  // over the slot must take the same steps (the orientation's tolerance is
  // taken of one radian, not of its value; within 2 % for a rounding of
  // sin(phi) that tips a step's choice) and decide at the same time, to
  // the event search's 1e-9 s (measured: 50 steps each, 3.3e-10 s apart).
  // Weighed against its own value the three took 58, 48 and 48 steps on
  // the default grid, their contact times 5e-9 s apart.
  std::vector<TrialResult> trials;
  for (const double degrees : {0.0, 180.0, 360.0}) {
    std::string text = slot_case(3.6e-3, 4.4e-12, 0.0);
    text.replace(text.find("orientation_deg = 180.0"), 23,
                 fmt::format("orientation_deg = {}", degrees));
    const CaseDescription c = read_case_text(text, "straight.toml");
    trials.push_back(run_contact_trial(Scenario(c), 0.3e-3));
  }
  for (const TrialResult& t : trials) {
    EXPECT_EQ(to_string(t.outcome), to_string(trials[0].outcome));
    EXPECT_NEAR(t.time, trials[0].time, 1e-9);
    EXPECT_NEAR(static_cast<double>(t.accepted_steps),
                static_cast<double>(trials[0].accepted_steps),
                0.02 * static_cast<double>(trials[0].accepted_steps));
  }
  std::printf("straight at 0, 180, 360 deg: %ld, %ld, %ld steps; %s at %.10f s\n",
              trials[0].accepted_steps, trials[1].accepted_steps, trials[2].accepted_steps,
              to_string(trials[0].outcome).c_str(), trials[0].time);
}

TEST(CriticalHeight, StartInsideAWallIsRefused) {
  // The 30 deg kraft arc, ends down, sags 0.23 mm: from H_f = 0.1 mm its
  // ends would start inside the slotted wall.
  const CaseDescription c = read_case_text(slot_case(3.6e-3, 4.4e-12, 6.875e-3), "curled.toml");
  EXPECT_THROW(run_contact_trial(c, make_flow(c.flow), 0.1e-3), InputError);
  EXPECT_THROW(find_critical_height(c, 0.5e-3, 0.4e-3, 1e-6), InputError);  // low above high
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

class Positions final : public IntegrationObserver {
 public:
  explicit Positions(const FibreOdeSystem& system) : system_(system) {}
  void at_output(double, const std::vector<double>& y, double) override {
    states.push_back(system_.to_physical(y));
  }
  std::vector<Eigen::VectorXd> states;

 private:
  const FibreOdeSystem& system_;
};

TEST(ContinuedContact, FibreLandsOnAWallAndSlidesWithoutPenetrating) {
  // A rigid straight fibre (d = 30 um) carried down and along by U = (0.1,
  // -0.1) m/s onto the wall y = 0. The contact force stops the normal
  // motion (its midpoint settles at y = d/2, to 1e-7 m: the approach is
  // exponential at rate k = 2e4 1/s) and, being frictionless, leaves the
  // sliding at the flow's 0.1 m/s; nowhere does it penetrate (clearance
  // >= -1e-9 m at every output).
  auto model = testing::make_model(3e-3, 0.0, 0);
  Walls walls;
  walls.segments = {{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_downstream}};
  FibreDynamics dynamics(model, std::make_shared<UniformFlow>(Vec2(0.1, -0.1)));
  dynamics.set_constraint(std::make_shared<ContactConstraint>(*model, walls, 15e-6, 15e-6, 2e4));
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(Eigen::Vector3d(0.0, 0.5e-3, 0.0));
  Positions positions(system);
  IntegratorSettings settings;
  settings.method = IntegrationMethod::cash_karp54;
  integrate(system, y, 0.0, testing::uniform_times(0.0, 0.02, 200), settings, positions);
  const ContactMonitor monitor(model, walls);
  for (const auto& q : positions.states) EXPECT_GT(monitor.clearance(q).value, -1e-9);
  const Eigen::VectorXd& last = positions.states.back();
  EXPECT_NEAR(last(1), 15e-6, 1e-7);
  EXPECT_NEAR(last(2), 0.0, 1e-9);
  const Eigen::VectorXd& before = positions.states[positions.states.size() - 11];
  EXPECT_NEAR((last(0) - before(0)) / 1e-3, 0.1, 1e-6);  // sliding at the flow speed
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(ContinuedContact, AFibreThatSlippedBehindAWallIsPushedBackOut) {
  // Walls are one-sided (fluid on the left): a rigid fibre whose centreline
  // starts 2 um behind the wall y = 0, carried along it at 0.1 m/s, is
  // pushed back to the fluid side at the approach rate k = 2e4 1/s and
  // settles touching it, y = d/2, to 1e-7 m within 2 ms (17 relaxation
  // times). A two-sided wall would push it further in.
  auto model = testing::make_model(3e-3, 0.0, 0);
  const Walls walls =
      walls_from_segments({{Vec2(-20e-3, 0.0), Vec2(20e-3, 0.0), WallRole::channel_downstream}});
  FibreDynamics dynamics(model, std::make_shared<UniformFlow>(Vec2(0.1, 0.0)));
  dynamics.set_constraint(std::make_shared<ContactConstraint>(*model, walls, 15e-6, 15e-6, 2e4));
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(Eigen::Vector3d(0.0, -2e-6, 0.0));
  Positions positions(system);
  IntegratorSettings settings;
  settings.method = IntegrationMethod::cash_karp54;
  integrate(system, y, 0.0, {2e-3}, settings, positions);
  ASSERT_FALSE(positions.states.empty());
  EXPECT_NEAR(positions.states.back()(1), 15e-6, 1e-7);
  EXPECT_NEAR(positions.states.back()(0), 0.1 * 2e-3, 1e-6);  // frictionless sliding
}

NodalField strip_with_solid_floor() {
  // 5 x 5 nodes on [0, 4] x [0, 4] mm; the row y = 0 is solid.
  NodalField f;
  for (int k = 0; k < 5; ++k) {
    f.x.push_back(1e-3 * k);
    f.y.push_back(1e-3 * k);
  }
  f.u = Eigen::ArrayXXd::Ones(5, 5);
  f.v = Eigen::ArrayXXd::Zero(5, 5);
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(5, 5);
  f.solid.col(0).setOnes();
  return f;
}

TEST(Walls, ClosureOfTheFluidRegionIsChecked) {
  // The built-in slot field and its own outline close the fluid region.
  SlotChannelSpec spec;
  spec.fine_spacing = 0.05e-3;
  spec.coarse_spacing = 0.4e-3;
  const NodalField slot = solve_slot_channel(spec).field;
  EXPECT_EQ(walls_closure_problem(slot_channel_walls(spec), slot), "");
  // Without the slot's downstream wall the channel wall beyond it dangles.
  std::vector<WallSegment> segments = slot_channel_walls(spec).segments;
  segments.erase(segments.begin() + 2);
  EXPECT_NE(walls_closure_problem(walls_from_segments(segments), slot)
                .find("the walls do not close the fluid region: wall 3 ends at (0.00025, 0)"),
            std::string::npos);
  // A solid floor needs a wall within a cell (1.41 mm here) of its edge.
  const NodalField strip = strip_with_solid_floor();
  const Walls floor = walls_from_segments({{Vec2(0, 0.5e-3), Vec2(4e-3, 0.5e-3)}});
  EXPECT_EQ(walls_closure_problem(floor, strip), "");
  const Walls high = walls_from_segments({{Vec2(0, 3.5e-3), Vec2(4e-3, 3.5e-3)}});
  EXPECT_NE(walls_closure_problem(high, strip).find("from the nearest wall"), std::string::npos);
}

namespace fs = std::filesystem;

TEST(Walls, ImportedFieldWithItsWallsDecidesAsTheBuiltInSlot) {
  // The slot flow written to a VTK file and imported as "gridded", with the
  // slot's outline given as [walls] with roles: first contact and
  // continued-rule outcome are those of the built-in slot case (same field,
  // same walls: to 1e-12 s, round-off).
  const fs::path folder = fs::temp_directory_path() / "fibreflow-imported-walls";
  fs::remove_all(folder);
  fs::create_directories(folder);
  // The nylon fibre (stiff, straight) from 0.12 mm: it enters.
  const std::string fibre =
      "[fibre]\nlength = 3.0e-3\ndiameter = 3.0e-5\nbending_stiffness = 3.29e-10\nmodes = 3\n";
  const std::string rest =
      "[initial]\nmidpoint = [-10.25e-3, 0.12e-3]\n[integrator]\nend_time = 0.1\n";
  const std::string slot_flow =
      "[flow]\ntype = \"slot-channel\"\nfine_spacing = 0.025e-3\ncoarse_spacing = 0.2e-3\n"
      "cache_file = \"slot.vtk\"\n";
  const CaseDescription built_in =
      read_case_text(fibre + slot_flow + rest, (folder / "a.toml").string());
  const FlowPtr flow = make_flow(built_in.flow);  // writes slot.vtk
  ASSERT_TRUE(fs::exists(folder / "slot.vtk"));
  // The field the fibre sees, its accept chamber below the slot included.
  const auto* field = dynamic_cast<const GriddedFlowField*>(flow.get());
  ASSERT_NE(field, nullptr);
  write_vtk_rectilinear(folder / "slot_chamber.vtk", field->field(), "the slot with its chamber");
  std::string walls = "[walls]\nsegments = [\n";
  for (const WallSegment& w : slot_channel_walls(built_in.flow.slot()).segments) {
    std::string role = to_string(w.role);
    role = role.substr(0, role.size() - 5);
    walls +=
        fmt::format("  {{start = [{:.17g}, {:.17g}], end = [{:.17g}, {:.17g}], role = \"{}\"}},\n",
                    w.start.x(), w.start.y(), w.end.x(), w.end.y(), role);
  }
  walls += "]\n";
  const CaseDescription imported = read_case_text(
      fibre + "[flow]\ntype = \"gridded\"\nfile = \"slot_chamber.vtk\"\n" + walls + rest,
      (folder / "b.toml").string());
  const FlowPtr imported_flow = make_flow(imported.flow);
  for (const ContactRule rule : {ContactRule::first_contact, ContactRule::continued}) {
    const TrialResult a = run_contact_trial(built_in, flow, 0.12e-3, rule);
    const TrialResult b = run_contact_trial(imported, imported_flow, 0.12e-3, rule);
    EXPECT_EQ(to_string(a.outcome), to_string(b.outcome)) << to_string(rule);
    EXPECT_NEAR(a.time, b.time, 1e-12) << to_string(rule);
    EXPECT_EQ(a.outcome, ContactOutcome::enters) << to_string(rule);
  }
  fs::remove_all(folder);
}

}  // namespace
}  // namespace fibreflow
