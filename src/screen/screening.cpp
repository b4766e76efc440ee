#include "fibreflow/screen/screening.hpp"
#include "fibreflow/io/ranges.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/periodic_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"

namespace fibreflow {
namespace {

/// Only the event function: trials write nothing.
class WatchOnly final : public IntegrationObserver {
 public:
  WatchOnly(ContactWatch& watch, const FibreOdeSystem& system) : watch_(watch), system_(system) {}
  void at_output(double, const std::vector<double>&, double) override {}
  void after_step(double t, const std::vector<double>&, double) override { check_interrupt(t); }
  bool locates_events() const override { return true; }
  double locate_event(const StepInterpolant& step) override { return watch_.locate(step, system_); }

 private:
  ContactWatch& watch_;
  const FibreOdeSystem& system_;
};

std::string wall_name(const Walls& walls, const Clearance& clearance) {
  return clearance.at_outlet ? "outlet" : to_string(walls.segments[clearance.segment].role);
}

constexpr const char* held_across_edge = "(held across the slot's downstream edge)";
constexpr const char* steps_collapsed = "(steps collapsed)";
constexpr const char* screen_decided = "(screen decided)";

}  // namespace

bool is_trial_wall_name(const std::string& name) {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> all = {"",
                                    "outlet",
                                    "inlet",
                                    "channel-outlet",
                                    "domain-top",
                                    "domain-bottom",
                                    "slot-outlet",
                                    "x-min",
                                    "x-max",
                                    "y-min",
                                    "y-max",
                                    held_across_edge,
                                    steps_collapsed,
                                    screen_decided};
    for (WallRole role :
         {WallRole::slot_downstream, WallRole::slot_upstream, WallRole::channel_downstream,
          WallRole::channel_upstream, WallRole::channel_upper, WallRole::other})
      all.push_back(to_string(role));
    return all;
  }();
  return std::find(names.begin(), names.end(), name) != names.end();
}

ContactWatch::ContactWatch(const CaseDescription& c, std::shared_ptr<const FibreModel> model,
                           const FlowField& flow, const Eigen::VectorXd& q0, ContactRule rule,
                           bool deciding_walls_only)
    : ContactWatch(c, std::move(model), flow, make_walls(c, flow), q0, rule, deciding_walls_only) {}

ContactWatch::ContactWatch(const CaseDescription& c, std::shared_ptr<const FibreModel> model,
                           const FlowField& flow, Walls walls, const Eigen::VectorXd& q0,
                           ContactRule rule, bool deciding_walls_only, double backflow_length)
    : rule_(rule), walls_(std::move(walls)) {
  // A gridded field's fibre must start in the fluid, walls or not.
  if (const auto* gridded = gridded_geometry(flow)) {
    for (int k = 0; k <= 64; ++k) {
      const double s = model->length() * (k / 64.0 - 0.5);
      const Vec2 point = model->point(q0, s);
      if (!gridded->in_fluid(point))
        throw InputError(fmt::format(
            "{}: [initial] the fibre starts outside the fluid: its point at s = {:.6g} m "
            "lies at ({:.6g}, {:.6g}) m, inside a wall or beyond the flow field",
            c.source.string(), s, point.x(), point.y()));
    }
  }
  // Without a screen a finite domain (an imported grid) still ends a run
  // whose fibre reaches its edge.
  if (!screen_geometry(walls_) &&
      (std::isfinite(walls_.inlet_x) || std::isfinite(walls_.outlet_x) ||
       std::isfinite(walls_.bottom_y) || std::isfinite(walls_.top_y)))
    domain_ = std::make_unique<DomainMonitor>(model, walls_);
  if (walls_.segments.empty()) return;
  {
    const ContactMonitor all_walls(model, walls_);
    const Clearance start = all_walls.clearance(q0);
    if (!(start.value > 0.0))
      throw InputError(fmt::format(
          "{}: [initial] the fibre starts touching or inside the {}: clearance {:.3g} m at "
          "({:.6g}, {:.6g}) m",
          c.source.string(), wall_name(walls_, start), start.value, start.fibre_point.x(),
          start.fibre_point.y()));
  }
  const std::optional<ScreenGeometry> screen = screen_geometry(walls_);
  if (rule == ContactRule::first_contact) {
    first_contact_ = std::make_unique<ContactMonitor>(model, walls_);
    // The thesis's first-contact rule: only the walls that decide screening
    // are watched; the fibre may graze the others (it has no contact forces).
    if (deciding_walls_only)
      first_contact_->ignore(
          {WallRole::channel_upstream, WallRole::slot_upstream, WallRole::channel_upper});
  } else {
    if (!screen)
      throw InputError(
          fmt::format("{}: the continued-contact rule needs a screen: a slot-channel flow, or "
                      "[walls] with a slot-downstream wall",
                      c.source.string()));
    constraint_ = std::make_shared<ContactConstraint>(
        *model, walls_, 0.5 * c.fibre.diameter, 0.5 * c.fibre.diameter, c.contact.approach_rate);
  }
  // Under either rule the screen decides by where the fibre is: a fibre
  // carried into the slot without touching a wall enters, one carried on
  // past it passes (docs/passage.md#the-decision).
  if (screen) {
    decision_ = screen_decision(c, rule, flow, *model, *screen, walls_, backflow_length);
    screening_ = std::make_unique<ScreeningMonitor>(model, walls_, *screen, decision_);
  }
}

double backflow_beyond_edge(const FlowField& flow, const ScreenGeometry& screen, double time) {
  const double scale = std::isfinite(screen.width()) ? screen.width() : 0.5 * screen.depth;
  if (!(scale > 0.0) || !std::isfinite(scale)) return 0.0;
  std::vector<double> times{time};
  if (const auto* periodic = dynamic_cast<const PeriodicFlowField*>(&flow)) {
    times.clear();
    for (int k = 0; k < 16; ++k)
      times.push_back(periodic->period_start() + periodic->period() * k / 16.0);
  }
  const double step = 0.01 * scale;
  const int samples = static_cast<int>(
      std::min(400.0, std::floor((screen.outlet_x - screen.downstream_edge_x) / step)));
  double longest = 0.0;
  for (const double t : times) {
    // At three heights (a gridded field's wall cell may wiggle at one): the
    // run of samples where the flow goes back toward the slot (u < 0) that
    // starts within a tenth of the slot's width of the edge.
    for (const double above : {0.02, 0.05, 0.1}) {
      const double y = screen.entrance_y + above * scale;
      auto back_at = [&](int k) {
        return flow.velocity(Vec2(screen.downstream_edge_x + k * step, y), t).x() < 0.0;
      };
      int k = 1;
      while (k <= std::min(10, samples) && !back_at(k)) ++k;
      if (k > std::min(10, samples)) continue;
      while (k + 1 <= samples && back_at(k + 1)) ++k;
      longest = std::max(longest, k * step);
    }
  }
  return longest;
}

ScreenDecision screen_decision(const CaseDescription& c, ContactRule rule, const FlowField& flow,
                               const FibreModel& model, const ScreenGeometry& screen,
                               const Walls& walls, double backflow_length) {
  ScreenDecision d;
  const double L = model.length();
  d.entry_depth = c.contact.entry_depth > 0.0     ? c.contact.entry_depth
                  : std::isfinite(screen.width()) ? screen.width()
                                                  : 0.5 * screen.depth;
  // Passed once the rearmost point is a fibre length beyond the edge, and
  // beyond where the dividing streamline meets the wall with as much again
  // to spare: short of it the flow along the wall still turns back into
  // the slot, and a short fibre there has not passed.
  if (c.contact.pass_distance > 0.0) {
    d.pass_distance = c.contact.pass_distance;
  } else {
    const double back = std::isnan(backflow_length)
                            ? backflow_beyond_edge(flow, screen, c.start_time)
                            : backflow_length;
    d.pass_distance = std::max(L, 2.0 * back);
  }
  if (rule != ContactRule::continued) return d;  // without contact forces nothing holds a fibre
  if (c.contact.staple_time > 0.0) {
    d.staple_time = c.contact.staple_time;
    return d;
  }
  // 20 times the time the channel flow takes to carry the fibre its length.
  double speed = 0.0;
  if (c.flow.type() == FlowKind::slot_channel) {
    speed = c.flow.slot().mean_velocity;
  } else if (walls.has_corner) {
    const double above = std::min(0.5 * L, 0.5 * (channel_top(walls) - screen.entrance_y));
    speed = flow.velocity(walls.corner + Vec2(L, above), c.start_time).norm();
  }
  if (speed > 0.0 && std::isfinite(speed)) d.staple_time = 20.0 * L / speed;
  if (dynamic_cast<const PeriodicFlowField*>(&flow) && std::isfinite(d.staple_time) &&
      std::isfinite(screen.width())) {
    // A backflush: the flow up out of the slot at the middle of its mouth,
    // half a slot width down. Stapling: a hold of a tenth of staple_time
    // (by default twice the time the channel carries the fibre its length;
    // a fibre pivoting over the edge into the slot is held about one).
    const Vec2 mouth(0.5 * (screen.upstream_edge_x + screen.downstream_edge_x),
                     screen.entrance_y - 0.5 * screen.width());
    d.backflush = [&flow, mouth](double t) { return flow.velocity(mouth, t).y() > 0.0; };
    d.min_hold = 0.1 * d.staple_time;
  }
  return d;
}

void ContactWatch::install(FibreDynamics& dynamics) const {
  if (constraint_) dynamics.set_constraint(constraint_);
}

double ContactWatch::locate(const StepInterpolant& step, const FibreOdeSystem& system) {
  const double touch = first_contact_ ? first_contact_->locate(step, system) : -1.0;
  const double decided = screening_ ? screening_->locate(step, system)
                         : domain_  ? domain_->locate(step, system)
                                    : -1.0;
  if (touch < 0.0 && decided < 0.0) return -1.0;
  // The earlier of the two; a touch wins a tie (the thesis's rule).
  const bool by_touch = touch >= 0.0 && (decided < 0.0 || touch <= decided);
  decided_by_touch_ = by_touch;
  return by_touch ? touch : decided;
}

std::optional<ContactEvent> ContactWatch::event() const {
  if (decided_by_touch_ && first_contact_ && first_contact_->event())
    return first_contact_->event();
  if (screening_ && screening_->event()) return screening_->event();
  if (domain_ && domain_->event()) return domain_->event();
  return std::nullopt;
}

int ContactWatch::backflush_releases() const {
  return screening_ ? screening_->backflush_releases() : 0;
}

double ContactWatch::released_hold_time() const {
  return screening_ ? screening_->released_hold_time() : 0.0;
}

double ContactWatch::arrival_height() const {
  return screening_ ? screening_->arrival_height() : std::numeric_limits<double>::quiet_NaN();
}

void ContactWatch::finish(double time, const Eigen::VectorXd& q) {
  if (screening_ && !event()) screening_->finish(time, q);
}

nlohmann::ordered_json ContactWatch::to_json(double end_time) const {
  nlohmann::ordered_json json;
  json["rule"] = to_string(rule_);
  const std::optional<ContactEvent> e = event();
  if (!e) {
    json["outcome"] = to_string(ContactOutcome::out_of_time);
    json["time_s"] = end_time;
    return json;
  }
  json["outcome"] = to_string(e->outcome);
  json["time_s"] = e->time;
  if (e->outcome == ContactOutcome::left_domain) json["boundary"] = e->boundary;
  if (decided_by_touch_ && e->outcome != ContactOutcome::left_domain) {
    json["wall"] = wall_name(walls_, e->clearance);
    json["wall_point_m"] = {e->clearance.wall_point.x(), e->clearance.wall_point.y()};
    json["fibre_point_m"] = {e->clearance.fibre_point.x(), e->clearance.fibre_point.y()};
    json["clearance_m"] = e->clearance.value;
  } else if (screening_) {
    json["decided_by"] = "position";
  }
  if (screening_) {
    json["entry_depth_m"] = decision_.entry_depth;
    json["pass_distance_m"] = decision_.pass_distance;
  }
  if (decision_.backflush) {
    json["backflush_releases"] = backflush_releases();
    json["released_hold_time_s"] = released_hold_time();
  }
  return json;
}

namespace {

double reference_offset(const FibreModel& model, const Eigen::VectorXd& q,
                        HeightReference reference) {
  if (reference == HeightReference::midpoint) return model.placement(q)(1);
  if (reference == HeightReference::centroid) return model.centroid(q).y();
  const double L = model.length();
  if (reference == HeightReference::leading_end) {
    const Vec2 a = model.point(q, -0.5 * L), b = model.point(q, 0.5 * L);
    return a.x() >= b.x() ? a.y() : b.y();
  }

  double lowest = HUGE_VAL;  // HeightReference::lowest
  for (int k = 0; k <= 256; ++k)
    lowest = std::min(lowest, model.point(q, L * (k / 256.0 - 0.5)).y());
  return lowest;
}

}  // namespace

double reference_height(const FibreModel& model, const Eigen::VectorXd& q, double entrance_y,
                        HeightReference reference) {
  return reference_offset(model, q, reference) - entrance_y;
}

double midpoint_y_for_height(const CaseDescription& c, double entrance_y, double height,
                             HeightReference reference) {
  const auto model = make_fibre_model(c);
  return midpoint_y_for_height(*model, initial_state(c, *model), entrance_y, height, reference);
}

void set_height_reference(CaseDescription& c, HeightReference reference) {
  c.contact.height_reference = reference;
  c.echo["contact"]["height_reference"] = to_string(reference);
}

void set_start_height(CaseDescription& c, double height) {
  if (!(std::abs(height) <= ranges::max_position))
    throw InputError(fmt::format(
        "{}: a start height of {:g} m: heights must be finite and within {:g} m of the wall",
        c.source.string(), height, ranges::max_position));
  const double y = midpoint_y_for_height(c, entrance_level(c), height, c.contact.height_reference);
  c.initial.placement(1) = y;
  c.echo["initial"]["placement"][1] = y;
  c.echo["initial"]["start_height_override"] = height;
  c.echo["initial"]["start_height_reference"] = to_string(c.contact.height_reference);
}

double midpoint_y_for_height(const FibreModel& model, const Eigen::VectorXd& q0, double entrance_y,
                             double height, HeightReference reference) {
  const Eigen::Vector3d placement = model.placement(q0);
  const Eigen::VectorXd q = model.rest_state({placement(0), 0.0, placement(2)});  // undeflected
  return entrance_y + height - reference_offset(model, q, reference);
}

double lowest_fitting_height(const Scenario& scenario, HeightReference reference) {
  const CaseDescription& c = scenario.description();
  const std::optional<ScreenGeometry>& screen = scenario.screen();
  if (!screen)
    throw InputError(fmt::format("{}: starting heights need a screen", c.source.string()));
  const FibreModel& model = *scenario.model();
  const ContactMonitor monitor(scenario.model(), scenario.walls());
  Eigen::VectorXd q = scenario.initial_state();
  const Eigen::VectorXd q0 = q;
  const double top = c.flow.type() == FlowKind::slot_channel ? c.flow.slot().channel_height
                                                             : 10.0 * c.fibre.length;
  auto clear = [&](double height) {
    const Eigen::Vector3d at = model.placement(q0);
    q = model.placed(
        q0,
        {at(0), midpoint_y_for_height(model, q0, screen->entrance_y, height, reference), at(2)});
    return monitor.clearance(q).value > 0.0;
  };
  // With its lowest point on the slotted wall's level the fibre touches it;
  // somewhat higher it clears every wall: bisection between the two.
  const Eigen::Vector3d placement = model.placement(q);
  const Eigen::VectorXd rest = model.rest_state({placement(0), 0.0, placement(2)});
  double low = reference_offset(model, rest, reference) -
               reference_offset(model, rest, HeightReference::lowest);
  double high = low + 0.5 * c.fibre.diameter * (1.0 + 1e-6);
  while (!clear(high)) {
    high += std::max(high - low, 1e-9);
    if (high > top)
      throw InputError(
          fmt::format("{}: the fibre fits at no starting height below {:g} m at its initial x and "
                      "orientation",
                      c.source.string(), top));
  }
  for (int k = 0; k < 100 && high - low > 1e-12 * top; ++k) {
    const double mid = 0.5 * (low + high);
    (clear(mid) ? high : low) = mid;
  }
  return high;
}

FibreInertia fibre_inertia(const CaseDescription& c) {
  FibreInertia inertia;
  if (!(c.fibre.mass_per_length > 0.0)) return inertia;
  const double area = 0.25 * std::numbers::pi * c.fibre.diameter * c.fibre.diameter;
  inertia.mass_per_length = c.fibre.mass_per_length;
  inertia.displaced_mass_per_length = c.fluid.density * area;
  inertia.added_mass_per_length = c.fluid.added_mass_coefficient * c.fluid.density * area;
  inertia.impact_time = c.contact.impact_time;
  return inertia;
}

std::vector<double> initial_ode_state(const CaseDescription& c, FibreOdeSystem& system,
                                      const Eigen::VectorXd& q0) {
  if (!system.inertial()) return system.to_scaled(q0);
  FibreDynamics& dynamics = system.dynamics();
  Eigen::VectorXd qdot;
  if (c.initial.velocity == StartVelocity::rest) {
    qdot = Eigen::VectorXd::Zero(q0.size());
  } else if (c.initial.velocity == StartVelocity::given) {
    qdot = dynamics.rigid_velocity(q0, c.initial.centroid_velocity, c.initial.angular_velocity);
  } else {
    return system.settled_state(q0, c.start_time);
  }
  system.measure_fastest_mode(q0, c.start_time);
  return system.to_scaled(q0, qdot);
}

FlowTimeScale flow_time_scale(const CaseDescription& c, const FlowField& flow,
                              const FibreModel& model, const Eigen::VectorXd& q0) {
  // The flow's own scale if it has one; a uniform or imported flow's
  // follows the fibre.
  if (std::optional<FlowTimeScale> own = c.flow.time_scale()) return *own;
  auto over = [](double length, double speed) {
    return speed > 0.0 ? length / speed : std::numeric_limits<double>::infinity();
  };
  const double speed = flow.velocity(model.centroid(q0), c.start_time).norm();
  return {over(model.length(), speed), "fibre length / flow speed at the fibre's start"};
}

nlohmann::ordered_json inertia_json(const CaseDescription& c, const FlowField& flow,
                                    const FibreModel& model, const Eigen::VectorXd& q0) {
  nlohmann::ordered_json json;
  const FibreInertia inertia = fibre_inertia(c);
  json["included"] = inertia.active();
  if (!inertia.active()) {
    json["stokes_number"] = 0.0;
    return json;
  }
  const ResistanceCoefficients& k = model.resistance();
  const FlowTimeScale scale = flow_time_scale(c, flow, model, q0);
  const double tau = inertia.normal_relaxation_time(k);
  json["mass_per_length_kg_m"] = inertia.mass_per_length;
  json["added_mass_per_length_kg_m"] = inertia.added_mass_per_length;
  json["displaced_mass_per_length_kg_m"] = inertia.displaced_mass_per_length;
  json["normal_relaxation_time_s"] = tau;
  json["tangential_relaxation_time_s"] = inertia.tangential_relaxation_time(k);
  json["initial_velocity"] = c.initial.velocity;
  if (c.contact.rule == ContactRule::continued) json["impact_time_s"] = inertia.contact_time(k);
  json["flow_time_s"] = std::isfinite(scale.seconds) ? nlohmann::ordered_json(scale.seconds)
                                                     : nlohmann::ordered_json(nullptr);
  json["flow_time_basis"] = scale.basis;
  json["stokes_number"] = std::isfinite(scale.seconds) ? tau / scale.seconds : 0.0;
  // What carries a fibre across curved streamlines at first order:
  // v = u - tau_d DU/Dt, tau_d = (lambda - rho_f A) / k across the fibre
  // (k_n) and along it (k_t) (docs/inertia.md#stokes-numbers).
  const double excess = inertia.mass_per_length - inertia.displaced_mass_per_length;
  const double drift = excess / k.normal;
  json["drift_relaxation_time_s"] = drift;
  json["tangential_drift_relaxation_time_s"] = excess / k.tangential;
  json["drift_stokes_number"] = std::isfinite(scale.seconds) ? drift / scale.seconds : 0.0;
  return json;
}

TrialResult run_contact_trial(const Scenario& scenario, double height, ContactRule rule) {
  if (!scenario.screen())
    throw InputError(
        fmt::format("{}: critical heights need a screen: a slot-channel flow, or [walls] with a "
                    "slot-downstream wall",
                    scenario.description().source.string()));
  try {
    TrialResult result = run_screening_trial(scenario.with_start_height(height), rule);
    result.height = height;
    return result;
  } catch (const InputError& error) {
    throw InputError(fmt::format("at H_f = {:.6g} m: {}", height, error.what()));
  }
}

TrialResult run_contact_trial(const CaseDescription& description, FlowPtr flow, double height,
                              ContactRule rule) {
  return run_contact_trial(Scenario(description, std::move(flow)), height, rule);
}

TrialResult run_screening_trial(const Scenario& scenario) {
  return run_screening_trial(scenario, scenario.rule());
}

TrialResult run_screening_trial(const Scenario& scenario, ContactRule rule) {
  const CaseDescription& c = scenario.description();
  const std::shared_ptr<const FibreModel>& model = scenario.model();
  const FlowPtr& flow = scenario.flow();
  FibreDynamics dynamics(model, flow);
  dynamics.set_inertia(scenario.inertia());
  FibreOdeSystem system(dynamics);
  const Eigen::VectorXd& start_state = scenario.initial_state();
  ContactWatch watch(c, model, *flow, scenario.walls(), start_state, rule,
                     /*deciding_walls_only=*/true, scenario.backflow_length());
  watch.install(dynamics);
  std::vector<double> y = initial_ode_state(c, system, start_state);
  WatchOnly observer(watch, system);
  TrialResult result;
  if (const std::optional<ScreenGeometry>& screen = scenario.screen())
    result.height =
        reference_height(*model, start_state, screen->entrance_y, scenario.height_reference());
  IntegrationStats stats;
  auto max_deflection = [&]() { return model->deflection_over_length(system.to_physical(y), 33); };
  if (rule == ContactRule::continued) {
    // Contact switching at a corner can make the steps collapse: a trial
    // that needs more than 100 000 steps is called stalled (not entered).
    IntegratorSettings settings = c.integrator;
    settings.max_steps = std::min<long>(settings.max_steps, 100000);
    try {
      stats = integrate(system, y, c.start_time, {c.end_time}, settings, observer);
    } catch (const NumericalFailure& failure) {
      result.end_state = system.to_physical(y);
      result.end_placement = model->placement(result.end_state);
      result.time = failure.time();
      result.max_deflection_over_length = max_deflection();
      result.arrival_height = watch.arrival_height();
      // A fibre held on the edge whose contacts chatter is stapled.
      watch.finish(failure.time(), result.end_state);
      if (const std::optional<ContactEvent> e = watch.event()) {
        result.outcome = e->outcome;
        result.wall = held_across_edge;
      } else {
        result.outcome = ContactOutcome::stalled;
        result.wall = steps_collapsed;
      }
      return result;
    }
  } else {
    stats = integrate(system, y, c.start_time, {c.end_time}, c.integrator, observer);
  }
  result.rhs_evaluations = stats.rhs_evaluations;
  result.accepted_steps = stats.accepted_steps;
  result.time = stats.end_time;
  result.max_deflection_over_length = max_deflection();
  result.end_state = system.to_physical(y);
  result.end_placement = model->placement(result.end_state);
  watch.finish(stats.end_time, result.end_state);
  result.arrival_height = watch.arrival_height();
  result.backflush_releases = watch.backflush_releases();
  result.released_hold_time = watch.released_hold_time();
  if (const std::optional<ContactEvent> e = watch.event()) {
    result.outcome = e->outcome;
    result.time = e->time;
    result.wall = e->outcome == ContactOutcome::left_domain ? e->boundary
                  : e->outcome == ContactOutcome::stapled   ? held_across_edge
                  : watch.decided_by_touch()                ? wall_name(watch.walls(), e->clearance)
                                                            : screen_decided;
  }
  return result;
}

int default_scan_points(const CaseDescription& description) {
  return description.flow.pulsating() ? 48 : 12;
}

void check_critical_height_search(double low, double high, double tolerance, int scan_points) {
  if (!(low < high))
    throw InputError(fmt::format("hfcrit: need low < high, got {:g} and {:g} m", low, high));
  if (!(tolerance > 0.0)) throw InputError("hfcrit: the tolerance must be positive");
  if (!std::isfinite(low) || !std::isfinite(high) || !std::isfinite(tolerance))
    throw InputError("hfcrit: low, high and the tolerance must be finite");
  if (!(low >= 0.0))
    throw InputError(fmt::format(
        "hfcrit: low = {:g} m is below the slotted wall (heights are measured up from it)", low));
  // Bisection cannot narrow the bracket below the spacing of doubles at
  // its ends: a smaller tolerance would repeat one trial for ever.
  const double top = std::max(std::abs(low), std::abs(high));
  const double resolution = 4.0 * (std::nextafter(top, HUGE_VAL) - top);
  if (tolerance < resolution)
    throw InputError(fmt::format(
        "hfcrit: the tolerance {:g} m is below the floating-point resolution of heights near "
        "{:g} m; use at least {:.3g} m",
        tolerance, top, resolution));
  if (scan_points < 2 || scan_points > 100000)
    throw InputError(
        fmt::format("hfcrit: the scan needs 2 to 100000 heights, got {}", scan_points));
}

CriticalHeight find_critical_height(const CaseDescription& c, double low, double high,
                                    double tolerance, int scan_points,
                                    const std::function<void(const TrialResult&)>& on_trial,
                                    ContactRule rule, FlowPtr given_flow) {
  check_critical_height_search(low, high, tolerance, scan_points);
  return find_critical_height(Scenario(c, std::move(given_flow)), low, high, tolerance, scan_points,
                              on_trial, rule);
}

CriticalHeight find_critical_height(const Scenario& scenario, double low, double high,
                                    double tolerance, int scan_points,
                                    const std::function<void(const TrialResult&)>& on_trial,
                                    ContactRule rule) {
  check_critical_height_search(low, high, tolerance, scan_points);
  const double room = channel_top(scenario.walls()) - scenario.entrance_y();
  if (std::isfinite(room) && !(high < room))
    throw InputError(fmt::format(
        "{}: hfcrit: high = {:g} m reaches the channel's top wall ({:g} m above the slotted wall)",
        scenario.description().source.string(), high, room));
  CriticalHeight result;
  auto trial = [&](double height) {
    TrialResult t = run_contact_trial(scenario, height, rule);
    result.trials.push_back(t);
    if (on_trial) on_trial(t);
    return enters_slot(t.outcome);
  };
  // Entry need not be monotone in H_f (corner touches interleave), so scan
  // first: the largest scanned height that enters and the next one above
  // bracket H_fcrit; bisection then narrows that bracket.
  for (int k = 0; k < scan_points; ++k) trial(low + (high - low) * k / (scan_points - 1));
  // An entering window narrower than the scan's spacing lies next to
  // heights whose fibres reach the slot's mouth without entering (a corner
  // touch, held across the downstream edge, or pinned there): the scan is
  // made `critical_height_refinement` times finer on both sides of each
  // such height above the highest scanned height that enters, so that the
  // window is found and the bracket is its top.
  auto at_mouth = [](ContactOutcome o) {
    return o == ContactOutcome::corner || o == ContactOutcome::stapled ||
           o == ContactOutcome::cleared || o == ContactOutcome::stalled;
  };
  int top_entering = -1;
  for (int k = 0; k < scan_points; ++k)
    if (enters_slot(result.trials[k].outcome)) top_entering = k;
  std::vector<bool> refine(static_cast<std::size_t>(scan_points - 1), false);  // [k, k + 1]
  for (int k = top_entering + 1; k < scan_points; ++k)
    if (at_mouth(result.trials[k].outcome)) {
      if (k > 0) refine[k - 1] = true;
      if (k + 1 < scan_points) refine[k] = true;
    }
  for (int k = 0; k + 1 < scan_points; ++k)
    if (refine[k])
      for (int r = 1; r < critical_height_refinement; ++r)
        trial(result.trials[k].height + (result.trials[k + 1].height - result.trials[k].height) *
                                            r / critical_height_refinement);
  // The largest height tried that enters, and the smallest above it.
  double entering = -1.0, above = -1.0;
  for (const TrialResult& t : result.trials)
    if (enters_slot(t.outcome)) entering = std::max(entering, t.height);
  for (const TrialResult& t : result.trials)
    if (entering >= 0.0 && t.height > entering && (above < 0.0 || t.height < above))
      above = t.height;
  if (entering < 0.0) {
    // Trials that ran out of time decided nothing: say so, with the cure.
    const auto undecided =
        std::count_if(result.trials.begin(), result.trials.end(), [](const TrialResult& t) {
          return t.outcome == ContactOutcome::out_of_time || t.outcome == ContactOutcome::stalled;
        });
    throw InputError(fmt::format(
        "hfcrit: the fibre enters the slot from none of the {} heights in [{:g}, {:g}] m{}",
        result.trials.size(), low, high,
        undecided > 0 ? fmt::format(" ({} of them undecided, out of time or stalled: raise "
                                    "[integrator] end_time, or --low)",
                                    undecided)
                      : std::string()));
  }
  if (above < 0.0)
    throw InputError(
        fmt::format("hfcrit: the fibre still enters from H_f = {:g} m: raise --high", high));
  while (above - entering > tolerance) {
    const double mid = 0.5 * (entering + above);
    if (!(mid > entering && mid < above)) break;  // the bracket stopped shrinking
    if (trial(mid)) {
      entering = mid;
    } else {
      above = mid;
    }
  }
  result.critical_height = entering;
  result.lowest_passing = above;
  return result;
}

double entrance_level(const CaseDescription& c) {
  if (c.flow.type() == FlowKind::slot_channel || c.walls.segments.empty()) return 0.0;
  const auto screen = screen_geometry(walls_from_segments(c.walls.segments, c.walls.outlet_x));
  return screen ? screen->entrance_y : 0.0;
}

double default_search_low(const Scenario& scenario) {
  return lowest_fitting_height(scenario, scenario.height_reference()) +
         0.01 * scenario.description().fibre.diameter;
}

}  // namespace fibreflow
