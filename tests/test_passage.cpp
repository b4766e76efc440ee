// The screen's decision (docs/passage.md): by where the fibre is, under
// both rules; the accept chamber below the slot; stapled fibres and the
// boundaries a fibre leaves through; how passage.csv counts them.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/contact/contact.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

// A rigid straight fibre of 0.25 mm (L/W = 0.5) over the thesis slot, on a
// coarse grid (the decision, not the field's accuracy, is under test).
std::string short_fibre_case(double length = 0.25e-3, const std::string& extra_flow = "") {
  return "[fibre]\nlength = " + std::to_string(length) +
         "\ndiameter = 3.0e-5\nbending_stiffness = 3.29e-10\nmodes = 0\n"
         "[flow]\ntype = \"slot-channel\"\nfine_spacing = 0.025e-3\ncoarse_spacing = 0.2e-3\n"
         "cache_file = \"\"\n" +
         extra_flow + "[initial]\nmidpoint = [-10.25e-3, 0.3e-3]\n[integrator]\nend_time = 0.1\n";
}

TEST(Passage, AShortFibreCarriedIntoTheSlotEntersUnderBothRules) {
  // Its centre starts at 0.3 mm, below the dividing streamline (H_EL =
  // 0.52 mm): a tracer-like fibre follows the flow into the slot without
  // touching a wall. Both rules must call that an entry, decided when every
  // point is the slot's width below the entrance, inside the slot.
  const CaseDescription c = read_case_text(short_fibre_case(), "short.toml");
  const FlowPtr flow = make_flow(c.flow);
  const double W = c.flow.slot().slot_width;
  for (const ContactRule rule : {ContactRule::first_contact, ContactRule::continued}) {
    const TrialResult t = run_contact_trial(c, flow, 0.3e-3, rule);
    EXPECT_EQ(to_string(t.outcome), "enters") << to_string(rule);
    EXPECT_EQ(t.wall, "(screen decided)") << to_string(rule);
    const auto model = make_fibre_model(c);
    for (double s : {-0.5, 0.0, 0.5}) {
      const Vec2 p = model->point(t.end_state, s * c.fibre.length);
      EXPECT_LE(p.y(), -W + 1e-9) << to_string(rule);          // wholly the entry depth down
      EXPECT_LT(std::abs(p.x()), 0.5 * W) << to_string(rule);  // inside the slot
    }
  }
}

TEST(Passage, AFibreCarriedPastTheSlotPassesByPosition) {
  // From 0.9 mm the fibre is carried over the slot: it passes once its
  // rearmost point is a fibre length beyond the downstream edge, without
  // travelling on to the outlet.
  const CaseDescription c = read_case_text(short_fibre_case(), "short.toml");
  const FlowPtr flow = make_flow(c.flow);
  for (const ContactRule rule : {ContactRule::first_contact, ContactRule::continued}) {
    const TrialResult t = run_contact_trial(c, flow, 0.9e-3, rule);
    EXPECT_EQ(to_string(t.outcome), "passes") << to_string(rule);
    const auto model = make_fibre_model(c);
    const Vec2 rear = model->point(t.end_state, -0.5 * c.fibre.length);
    const Vec2 front = model->point(t.end_state, 0.5 * c.fibre.length);
    EXPECT_NEAR(std::min(rear.x(), front.x()), 0.5 * c.flow.slot().slot_width + c.fibre.length,
                1e-8)
        << to_string(rule);
  }
}

TEST(Passage, ATracerLikeFibreCarriedBackAlongTheWallIntoTheSlotEnters) {
  // Strong suction (U_s/U_c = 1.2 through a 0.3 mm slot under a 3 mm
  // channel): the dividing streamline meets the slotted wall beyond the
  // downstream edge, 40-60 um on grids of 3.1-12.5 um (an independent
  // tracer through the probed field), and the flow along the wall there
  // runs back into the slot. A 4 um fibre from 0.635 mm, 2 % below the
  // dividing streamline (0.6486 mm from the developed profile), goes out
  // past the edge and back into the slot: it enters. Decided a fibre length
  // past the edge, as a longer fibre would be, it would be called passing.
  const std::string text =
      "[fibre]\nlength = 4e-6\ndiameter = 2e-7\nbending_stiffness = 1.28e-18\nmodes = 0\n"
      "[flow]\ntype = \"slot-channel\"\nchannel_height = 3e-3\nslot_width = 3e-4\n"
      "slot_velocity_ratio = 1.2\nmean_velocity = 0.5\nfine_spacing = 0.025e-3\n"
      "coarse_spacing = 0.2e-3\ncache_file = \"\"\n"
      "[initial]\nmidpoint = [-10.25e-3, 0.635e-3]\n[integrator]\nend_time = 0.2\n";
  const CaseDescription c = read_case_text(text, "suction.toml");
  const Scenario scenario = make_scenario(c);
  const double W = 3e-4;
  // Measured 0.1 W above the wall as well as nearer, where the crossing
  // lies further on than at the wall: 0.26 W on this grid.
  EXPECT_GT(scenario.backflow_length(), 0.13 * W);
  EXPECT_LT(scenario.backflow_length(), 0.4 * W);
  for (const ContactRule rule : {ContactRule::first_contact, ContactRule::continued}) {
    const TrialResult t = run_contact_trial(scenario, 0.635e-3, rule);
    EXPECT_EQ(to_string(t.outcome), "enters") << to_string(rule);
    EXPECT_EQ(t.wall, "(screen decided)") << to_string(rule);
  }
  CaseDescription length_only = c;
  length_only.contact.pass_distance = c.fibre.length;
  const TrialResult early = run_contact_trial(make_scenario(length_only, scenario.flow()), 0.635e-3,
                                              ContactRule::first_contact);
  EXPECT_EQ(to_string(early.outcome), "passes");
  // The thesis's slot (U_s/U_c = 0.67) turns its dividing streamline about
  // 15 um past the edge: a 0.25 mm fibre still passes a length beyond it.
  const Scenario thesis = make_scenario(read_case_text(short_fibre_case(), "short.toml"));
  EXPECT_LT(thesis.backflow_length(), 0.1 * thesis.description().flow.slot().slot_width);
}

TEST(Passage, ASearchBracketOutsideTheChannelIsRefusedBeforeAnyTrial) {
  const Scenario scenario = make_scenario(read_case_text(short_fibre_case(), "short.toml"));
  auto message = [&](double low, double high) {
    int trials = 0;
    try {
      find_critical_height(scenario, low, high, 1e-6, 12, [&](const TrialResult&) { ++trials; });
    } catch (const InputError& error) {
      EXPECT_EQ(trials, 0);
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(0.1e-3, 3e-3).find("reaches the channel's top wall (0.002 m above"),
            std::string::npos);
  EXPECT_NE(message(-1.0, 1e-3).find("below the slotted wall"), std::string::npos);
}

TEST(Passage, TheAcceptChamberContinuesTheSlotsOutletFlow) {
  // Default chamber: the fibre's length plus the slot width below the
  // slot's outlet. In it the flow is the outlet's (a developed flow does
  // not change along a straight slot), solid beside the slot; the slot's
  // walls run down to the chamber's bottom, the domain's bottom.
  const CaseDescription c = read_case_text(short_fibre_case(1.0e-3), "chamber.toml");
  const SlotChannelSpec& s = c.flow.slot();
  EXPECT_DOUBLE_EQ(s.chamber_depth, 1.0e-3 + s.slot_width);
  const FlowPtr flow = make_flow(c.flow);
  const auto* gridded = dynamic_cast<const GriddedFlowField*>(flow.get());
  ASSERT_NE(gridded, nullptr);
  const double bottom = -(s.slot_depth + s.chamber_depth);
  EXPECT_DOUBLE_EQ(gridded->field().y.front(), bottom);
  for (double x : {-0.2e-3, 0.0, 0.1e-3}) {
    const Vec2 outlet = flow->velocity(Vec2(x, -s.slot_depth), 0.0);
    for (double depth : {0.3, 0.7, 1.0}) {
      const Vec2 below = flow->velocity(Vec2(x, -s.slot_depth - depth * s.chamber_depth), 0.0);
      EXPECT_NEAR((below - outlet).norm(), 0.0, 1e-12 * outlet.norm()) << x << " " << depth;
    }
    EXPECT_LT(outlet.y(), 0.0);  // downward, into the chamber
  }
  EXPECT_FALSE(gridded->in_fluid(Vec2(0.3e-3, -s.slot_depth - 0.5 * s.chamber_depth)));
  const Walls walls = make_walls(c, *flow);
  EXPECT_DOUBLE_EQ(walls.bottom_y, bottom);
  bool downstream_wall_to_bottom = false;
  for (const WallSegment& w : walls.segments)
    if (w.role == WallRole::slot_downstream)
      downstream_wall_to_bottom = std::min(w.start.y(), w.end.y()) == bottom;
  EXPECT_TRUE(downstream_wall_to_bottom);
  // An entry depth that leaves the fibre no room is refused, naming the key.
  const std::string text =
      short_fibre_case(1.0e-3, "chamber_depth = 0.5e-3\n") + "[contact]\nentry_depth = 1.0e-3\n";
  try {
    read_case_text(text, "deep.toml");
    FAIL() << "accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("entry_depth"), std::string::npos) << error.what();
  }
}

// The monitor's account of stapling in a pulse, on scripted paths of a
// rigid 1 mm fibre: bridging the slot's mouth (held across the edge) from
// t = 0, lifted off at `release`, then carried into the slot or downstream.
// A hold of at least min_hold (0.1 s) that ends in a backflush (here
// 0.5 <= t < 0.6) makes the decision re-entered or cleared; a hold shorter
// than min_hold (0.6 s), or one that ends outside a backflush, leaves it
// enters or passes.
TEST(Passage, AHoldEndedByABackflushMakesTheDecisionClearedOrReEntered) {
  SlotChannelSpec spec;
  spec.chamber_depth = 1.0e-3;
  const Walls walls = slot_channel_walls(spec);
  const ScreenGeometry screen = *screen_geometry(walls);
  auto model = testing::make_model(1.0e-3, 0.0, 0);
  const double r = 0.5 * model->diameter();
  FibreDynamics dynamics(model, std::make_shared<UniformFlow>(Vec2(1.0, 0.0)));
  FibreOdeSystem system(dynamics);
  // A step moving the placement (X, Y, phi) linearly from a to b.
  struct Move final : StepInterpolant {
    Move(const FibreOdeSystem& s, double begin, double end, const Eigen::Vector3d& from,
         const Eigen::Vector3d& to)
        : system(&s), t0(begin), t1(end), a(from), b(to) {}
    const FibreOdeSystem* system;
    double t0, t1;
    Eigen::Vector3d a, b;
    double t_begin() const override { return t0; }
    double t_end() const override { return t1; }
    void state(double t, std::vector<double>& y) const override {
      const double u = (t - t0) / (t1 - t0);
      y = system->to_scaled(system->model().rest_state((1.0 - u) * a + u * b));
    }
  };
  const Eigen::Vector3d bridging(0.0, r, 0.0), lifted(0.0, 1.0e-3, 0.5 * M_PI);
  auto run = [&](double release, bool into_slot, double min_hold = 0.1) {
    ScreenDecision decision;
    decision.entry_depth = spec.slot_width;
    decision.pass_distance = 1.0e-3;
    decision.staple_time = 10.0;
    decision.min_hold = min_hold;
    decision.backflush = [](double t) { return t >= 0.5 && t < 0.6; };
    ScreeningMonitor monitor(model, walls, screen, decision);
    const Eigen::Vector3d end =
        into_slot ? Eigen::Vector3d(0.0, -1.5e-3, 0.5 * M_PI) : Eigen::Vector3d(3e-3, 1e-3, 0.0);
    const Move steps[] = {Move(system, 0.0, 0.5 * release, bridging, bridging),
                          Move(system, 0.5 * release, release - 0.01, bridging, bridging),
                          Move(system, release - 0.01, release, bridging, lifted),
                          Move(system, release, 1.5, lifted, end)};
    for (const Move& step : steps)
      if (monitor.locate(step, system) >= 0.0) break;
    return monitor;
  };
  const ScreeningMonitor re_entered = run(0.55, true);
  ASSERT_TRUE(re_entered.event());
  EXPECT_EQ(to_string(re_entered.event()->outcome), "re-entered");
  EXPECT_TRUE(enters_slot(re_entered.event()->outcome));
  EXPECT_EQ(re_entered.backflush_releases(), 1);
  EXPECT_NEAR(re_entered.released_hold_time(), 0.55, 1e-12);
  const ScreeningMonitor cleared = run(0.55, false);
  ASSERT_TRUE(cleared.event());
  EXPECT_EQ(to_string(cleared.event()->outcome), "cleared");
  EXPECT_FALSE(enters_slot(cleared.event()->outcome));
  // Released outside the backflush, or after too short a hold: no release.
  auto outcome = [](const ScreeningMonitor& m) {
    return m.event() ? to_string(m.event()->outcome) : std::string("undecided");
  };
  EXPECT_EQ(outcome(run(0.7, true)), "enters");
  EXPECT_EQ(outcome(run(0.7, false)), "passes");
  EXPECT_EQ(outcome(run(0.55, true, 0.6)), "enters");
  EXPECT_EQ(outcome(run(0.55, false, 0.6)), "passes");
  EXPECT_EQ(run(0.55, false, 0.6).backflush_releases(), 0);
}

TEST(Passage, BoundariesAndTheEdgeThatHoldsAFibre) {
  // A rigid straight fibre (L = 1 mm, d = 30 um) placed by hand against the
  // slot-channel's walls (chamber 1 mm): which boundary each placement is
  // beyond, and whether it is held across the downstream edge.
  SlotChannelSpec spec;
  spec.chamber_depth = 1.0e-3;
  const Walls walls = slot_channel_walls(spec);
  const ScreenGeometry screen = *screen_geometry(walls);
  EXPECT_DOUBLE_EQ(screen.width(), spec.slot_width);
  auto model = testing::make_model(1.0e-3, 0.0, 0);
  ScreenDecision decision;
  decision.entry_depth = spec.slot_width;
  decision.pass_distance = 1.0e-3;
  const ScreeningMonitor monitor(model, walls, screen, decision);
  const double r = 0.5 * model->diameter(), w = 0.5 * spec.slot_width;
  // Below the chamber's bottom, inside the slot: the slot's outlet.
  EXPECT_EQ(monitor.boundary(model->rest_state({0.0, -2.3e-3, 0.5 * M_PI})), "slot-outlet");
  // Beyond the channel's end.
  EXPECT_EQ(monitor.boundary(model->rest_state({spec.downstream_length, 1.0e-3, 0.0})),
            "channel-outlet");
  // Lying through the corner at 45 degrees, one radius off it on the
  // fluid's side: half in the slot, half beyond the edge: held.
  const Vec2 along(std::cos(0.25 * M_PI), std::sin(0.25 * M_PI));
  const Vec2 off(-along.y(), along.x());  // up and to the left: the fluid's side
  const Vec2 centre = Vec2(w, 0.0) + r * off;
  EXPECT_TRUE(monitor.across_the_edge(model->rest_state({centre.x(), centre.y(), 0.25 * M_PI})));
  // The same a fibre radius higher: not touching the corner.
  const Vec2 higher = centre + 2.0 * r * off;
  EXPECT_FALSE(monitor.across_the_edge(model->rest_state({higher.x(), higher.y(), 0.25 * M_PI})));
  // Flat on the wall beyond the slot: touching nothing in the slot.
  EXPECT_FALSE(monitor.across_the_edge(model->rest_state({w + 0.5e-3, r, 0.0})));
  // Flat across the slot's mouth, resting on both edges: bridging, held.
  EXPECT_TRUE(monitor.across_the_edge(model->rest_state({0.0, r, 0.0})));
  // The same two radii higher: over the slot, touching neither edge.
  EXPECT_FALSE(monitor.across_the_edge(model->rest_state({0.0, 3.0 * r, 0.0})));
  // Margins: all positive upstream; the entry margin closes wholly below.
  EXPECT_GT(monitor.margins(model->rest_state({-5e-3, 1e-3, 0.0})).minCoeff(), 0.0);
  EXPECT_LT(monitor.margins(model->rest_state({0.0, -1.2e-3, 0.5 * M_PI}))(0), 0.0);
  EXPECT_GT(monitor.margins(model->rest_state({0.0, -0.9e-3, 0.5 * M_PI}))(0), 0.0);
}

TEST(Passage, TheSlotOutletCountsAsEnteringAndStapledFibresApart) {
  // 100 fed: 10 enter, 5 leave through the slot's outlet (accepted), 5 are
  // stapled, 70 pass, 10 leave through the channel's outlet: 15 entered, 5
  // stapled, 80 not entered, none undecided.
  std::vector<std::vector<std::string>> rows;
  for (int i = 0; i < 100; ++i) {
    std::vector<std::string> row(fibre_column::count, "0");
    row[fibre_column::length] = "0.002";
    row[fibre_column::curl_index] = "0.01";
    row[fibre_column::bending_stiffness] = "1e-12";
    row[fibre_column::outcome] = i < 10   ? "enters"
                                 : i < 20 ? "left-domain"
                                 : i < 25 ? "stapled"
                                          : "passes";
    row[fibre_column::wall] = i < 15 ? "slot-outlet" : "channel-outlet";
    rows.push_back(row);
  }
  PopulationSpec spec;
  const std::vector<PassageRow> table = passage_table(rows, spec, 0.15);
  ASSERT_EQ(table.size(), 1u);
  EXPECT_EQ(table[0].fed, 100);
  EXPECT_EQ(table[0].entered, 15);
  EXPECT_EQ(table[0].stapled, 5);
  EXPECT_EQ(table[0].not_entered, 80);
  EXPECT_EQ(table[0].undecided, 0);
  EXPECT_DOUBLE_EQ(table[0].ratio, 1.0);
}

TEST(Passage, APopulationWhoseLongestFibreCannotFitIsRefused) {
  // A chamber set by hand must hold the longest fibre wholly below the
  // entry depth; left out, it is made deep enough.
  const std::string population =
      "[population]\ncount = 2\n[population.length]\ndistribution = \"uniform\"\n"
      "min = 0.5e-3\nmax = 4.0e-3\n";
  const CaseDescription shallow = read_case_text(
      short_fibre_case(1.0e-3, "chamber_depth = 1.0e-3\n") + population, "shallow.toml");
  EXPECT_THROW(Population(shallow, read_population_spec(shallow)), InputError);
  const CaseDescription automatic =
      read_case_text(short_fibre_case(1.0e-3) + population, "automatic.toml");
  const Population p(automatic, read_population_spec(automatic));
  const auto* gridded = dynamic_cast<const GriddedFlowField*>(p.flow().get());
  ASSERT_NE(gridded, nullptr);
  EXPECT_DOUBLE_EQ(gridded->field().y.front(),
                   -(automatic.flow.slot().slot_depth + 4.0e-3 + automatic.flow.slot().slot_width));
}

}  // namespace
}  // namespace fibreflow
