#include "fibreflow/screening.hpp"

#include <fmt/format.h>

#include "fibreflow/errors.hpp"
#include "fibreflow/fibre_dynamics.hpp"

namespace fibreflow {
namespace {

class ContactOnly final : public IntegrationObserver {
 public:
  ContactOnly(ContactMonitor& monitor, const FibreOdeSystem& system)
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

class Screening final : public IntegrationObserver {
 public:
  Screening(ScreeningMonitor& monitor, const FibreOdeSystem& system)
      : monitor_(monitor), system_(system) {}
  void at_output(double, const std::vector<double>&, double) override {}
  bool locates_events() const override { return true; }
  double locate_event(const StepInterpolant& step) override {
    return monitor_.locate(step, system_);
  }

 private:
  ScreeningMonitor& monitor_;
  const FibreOdeSystem& system_;
};

}  // namespace

TrialResult run_contact_trial(const CaseDescription& description, FlowPtr flow, double height,
                              const std::string& rule) {
  if (description.flow.type != "slot-channel")
    throw InputError(
        fmt::format("{}: critical heights need a slot-channel flow", description.source.string()));
  CaseDescription c = description;
  c.initial.placement(1) = height;
  auto model = make_fibre_model(c);
  FibreDynamics dynamics(model, flow);
  FibreOdeSystem system(dynamics);
  const Eigen::VectorXd start_state = initial_state(c);
  {
    // The start must clear every wall, watched or not.
    const ContactMonitor all_walls(model, slot_channel_walls(c.flow.slot));
    const Clearance start = all_walls.clearance(start_state);
    if (!(start.value > 0.0))
      throw InputError(fmt::format(
          "{}: at H_f = {:.6g} m the fibre starts touching or inside the {} (clearance {:.3g} m)",
          c.source.string(), height,
          start.at_outlet ? "outlet" : to_string(all_walls.walls().segments[start.segment].role),
          start.value));
  }
  if (rule == "continued") {
    dynamics.set_constraint(
        std::make_shared<ContactConstraint>(slot_channel_walls(c.flow.slot), 0.5 * c.fibre.diameter,
                                            0.5 * c.fibre.diameter, c.contact.approach_rate));
    ScreeningMonitor screening(model, c.flow.slot, c.contact.entry_depth, c.contact.pass_distance);
    std::vector<double> y = system.to_scaled(start_state);
    Screening observer(screening, system);
    const IntegrationStats stats =
        integrate(system, y, c.start_time, {c.end_time}, c.integrator, observer);
    TrialResult result;
    result.height = height;
    result.rhs_evaluations = stats.rhs_evaluations;
    result.outcome = screening.event() ? screening.event()->outcome : ContactOutcome::out_of_time;
    result.time = stats.end_time;
    result.wall = screening.event() ? "(screen decided)" : "";
    return result;
  }
  if (rule != "first-contact")
    throw InputError("screening rule must be first-contact or continued, got " + rule);
  ContactMonitor monitor(model, slot_channel_walls(c.flow.slot));
  // The thesis's first-contact rule: only the walls that decide screening
  // are watched; the fibre may graze the others (it has no contact forces).
  monitor.ignore({WallRole::channel_upstream, WallRole::slot_upstream, WallRole::channel_upper});
  std::vector<double> y = system.to_scaled(start_state);
  ContactOnly observer(monitor, system);
  const IntegrationStats stats =
      integrate(system, y, c.start_time, {c.end_time}, c.integrator, observer);
  TrialResult result;
  result.height = height;
  result.rhs_evaluations = stats.rhs_evaluations;
  if (monitor.event()) {
    const ContactEvent& e = *monitor.event();
    result.outcome = e.outcome;
    result.time = e.time;
    result.wall = e.clearance.at_outlet ? "outlet" : to_string(e.role);
  } else {
    result.outcome = ContactOutcome::out_of_time;
    result.time = stats.end_time;
  }
  return result;
}

CriticalHeight find_critical_height(const CaseDescription& c, double low, double high,
                                    double tolerance, int scan_points,
                                    const std::function<void(const TrialResult&)>& on_trial,
                                    const std::string& rule) {
  if (!(low < high))
    throw InputError(fmt::format("hfcrit: need low < high, got {:g} and {:g} m", low, high));
  if (!(tolerance > 0.0)) throw InputError("hfcrit: the tolerance must be positive");
  if (scan_points < 2) throw InputError("hfcrit: the scan needs at least 2 heights");
  const FlowPtr flow = make_flow(c.flow);
  CriticalHeight result;
  auto trial = [&](double height) {
    TrialResult t = run_contact_trial(c, flow, height, rule);
    result.trials.push_back(t);
    if (on_trial) on_trial(t);
    return t.outcome == ContactOutcome::enters;
  };
  // Entry need not be monotone in H_f (corner touches interleave), so scan
  // first: the largest scanned height that enters and the next one above
  // bracket H_fcrit; bisection then narrows that bracket.
  double entering = -1.0, above = -1.0;
  for (int k = 0; k < scan_points; ++k) {
    const double height = low + (high - low) * k / (scan_points - 1);
    if (trial(height)) {
      entering = height;
      above = -1.0;
    } else if (entering >= 0.0 && above < 0.0) {
      above = height;
    }
  }
  if (entering < 0.0)
    throw InputError(fmt::format(
        "hfcrit: the fibre enters the slot from none of the {} heights in [{:g}, {:g}] m",
        scan_points, low, high));
  if (above < 0.0)
    throw InputError(
        fmt::format("hfcrit: the fibre still enters from H_f = {:g} m: raise --high", high));
  while (above - entering > tolerance) {
    const double mid = 0.5 * (entering + above);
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

}  // namespace fibreflow
