#include "fibreflow/driver/simulation.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <optional>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/io/output.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/screening.hpp"
#include "fibreflow/screen/sweep.hpp"
#include "fibreflow/version.hpp"

namespace fibreflow {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

/// Sends the state at each output time to the writers that asked for it.
class OutputObserver final : public IntegrationObserver {
 public:
  OutputObserver(const CaseDescription& c, const FibreOdeSystem& system, TimeSeriesWriter& series,
                 ShapeWriter& shapes, const RunOptions& options, ContactWatch* contact)
      : case_(c),
        system_(system),
        series_(series),
        shapes_(shapes),
        options_(options),
        contact_(contact),
        last_progress_(Clock::now()) {}

  bool locates_events() const override { return contact_ != nullptr; }
  double locate_event(const StepInterpolant& step) override {
    return contact_->locate(step, system_);
  }

  void at_output(double t, const std::vector<double>& y, double step_size) override {
    check_interrupt(last_step_time_);  // one step can deliver many outputs
    const auto started = Clock::now();
    const Eigen::VectorXd q = system_.to_physical(y);
    if (next_row_ < case_.output.times.size() && case_.output.times[next_row_] == t) {
      series_.write(t, q, step_size, motion_columns(y));
      ++next_row_;
    }
    if (next_shape_ < case_.output.shape_times.size() &&
        case_.output.shape_times[next_shape_] == t) {
      shapes_.write(t, q);
      ++next_shape_;
    }
    last_time_ = t;
    last_state_ = q;
    watch_deflection(t, q);
    output_seconds_ += std::chrono::duration<double>(Clock::now() - started).count();
  }

  void after_step(double t, const std::vector<double>& y, double step_size) override {
    last_step_time_ = t;
    check_interrupt(t);  // SIGINT or SIGTERM: stop after this whole step
    if (case_.output.every_step && t < case_.end_time) {
      const auto started = Clock::now();
      series_.write(t, system_.to_physical(y), step_size, motion_columns(y));
      output_seconds_ += std::chrono::duration<double>(Clock::now() - started).count();
    }
    if (options_.progress) {
      const auto now = Clock::now();
      if (std::chrono::duration<double>(now - last_progress_).count() >=
          options_.progress_interval) {
        last_progress_ = now;
        options_.progress(t, (t - case_.start_time) / (case_.end_time - case_.start_time));
      }
    }
  }

  /// With inertia: the centroid's velocity and the kinetic energy of y.
  std::vector<double> motion_columns(const std::vector<double>& y) const {
    if (!system_.inertial()) return {};
    const Eigen::VectorXd q = system_.to_physical(y), qdot = system_.velocity_of(y);
    FibreDynamics& dynamics = system_.dynamics();
    const Vec2 velocity = dynamics.centroid_velocity(q, qdot);
    return {velocity.x(), velocity.y(), dynamics.kinetic_energy(q, qdot)};
  }

  /// The largest max |deflection| / L seen at the outputs, and when.
  double largest_deflection() const { return largest_deflection_; }
  double largest_deflection_time() const { return largest_deflection_time_; }
  double last_time() const { return last_time_; }
  /// The end of the last accepted step (s): how far the run got.
  double last_step_time() const { return last_step_time_; }
  /// Wall time spent writing outputs (s), inside the integration.
  double output_seconds() const { return output_seconds_; }
  const Eigen::VectorXd& last_state() const { return last_state_; }

 private:
  const CaseDescription& case_;
  const FibreOdeSystem& system_;
  TimeSeriesWriter& series_;
  ShapeWriter& shapes_;
  const RunOptions& options_;
  ContactWatch* contact_;
  std::size_t next_row_ = 0;
  std::size_t next_shape_ = 0;
  double last_time_ = 0.0;
  double last_step_time_ = 0.0;
  double output_seconds_ = 0.0;
  Eigen::VectorXd last_state_;
  Clock::time_point last_progress_;
  double largest_deflection_ = 0.0, largest_deflection_time_ = 0.0;
  bool warned_ = false;

  void watch_deflection(double t, const Eigen::VectorXd& q) {
    const double deflection = system_.model().deflection_over_length(q);
    if (deflection > largest_deflection_) {
      largest_deflection_ = deflection;
      largest_deflection_time_ = t;
    }
    if (!warned_ && deflection > small_deflection_limit && system_.model().kind() == "modal") {
      warned_ = true;
      warn(small_deflection_warning(deflection, t));
    }
  }
};

std::vector<double> merged_times(const OutputSpec& output) {
  std::vector<double> times;
  std::merge(output.times.begin(), output.times.end(), output.shape_times.begin(),
             output.shape_times.end(), std::back_inserter(times));
  times.erase(std::unique(times.begin(), times.end()), times.end());
  return times;
}

/// The integration's targets: every output time, and the end time (listed
/// output times may end before it; the run still goes on to end_time).
std::vector<double> integration_times(const CaseDescription& c) {
  std::vector<double> times = merged_times(c.output);
  if (times.empty() || times.back() < c.end_time) times.push_back(c.end_time);
  return times;
}

nlohmann::ordered_json state_json(const FibreModel& model, double t, const Eigen::VectorXd& q) {
  nlohmann::ordered_json state;
  state["time_s"] = t;
  state["q"] = std::vector<double>(q.data(), q.data() + q.size());
  state["midpoint_deflection_m"] = model.midpoint_deflection(q);
  const Vec2 centroid = model.centroid(q);
  state["centroid_m"] = {centroid.x(), centroid.y()};
  state["elastic_energy_J"] = model.elastic_energy(q);
  return state;
}

nlohmann::ordered_json stats_json(const IntegrationStats& stats, double wall_time) {
  nlohmann::ordered_json json;
  json["accepted_steps"] = stats.accepted_steps;
  json["rejected_steps"] = stats.rejected_steps;
  json["rhs_evaluations"] = stats.rhs_evaluations;
  json["jacobian_evaluations"] = stats.jacobian_evaluations;
  json["analytic_jacobians"] = stats.analytic_jacobians;
  json["wall_time_s"] = wall_time;
  return json;
}

}  // namespace

namespace {

/// The fibre, its flow and what watches the walls, for one run.
struct RunSetup {
  RunSetup(const CaseDescription& c)
      : model(make_fibre_model(c)),
        dynamics(model, make_flow(c.flow)),
        watch(c, model, dynamics.flow(), initial_state(c, *model), c.contact.rule,
              /*deciding_walls_only=*/false) {
    dynamics.set_inertia(fibre_inertia(c));
    watch.install(dynamics);
  }
  std::shared_ptr<FibreModel> model;
  FibreDynamics dynamics;
  ContactWatch watch;
};

/// The summary, replaced atomically; if that fails (a full disk has no
/// room for the temporary) it is overwritten in place with the essentials,
/// reusing the blocks of the one written at the start, so a run never
/// stops with a summary that still says "running" when anything can be
/// written at all.
void write_summary(const fs::path& path, const nlohmann::ordered_json& summary) {
  try {
    write_json_atomically(path, summary);
  } catch (const OutputError&) {
    nlohmann::ordered_json essentials;
    for (const char* key : {"tool", "version", "status", "finished", "failure", "interrupted",
                            "time_series_rows", "shapes_written", "last_output"})
      if (summary.contains(key)) essentials[key] = summary[key];
    overwrite_json_in_place(path, essentials);
  }
}

}  // namespace

nlohmann::ordered_json check_case(CaseDescription description) {
  if (description.has_population) {
    // What the population sets up before its first fibre: its flow, walls
    // and feed (a band that reaches no slot, fibres too long to start
    // upstream of it, a slot that takes no flow).
    const PopulationSpec spec = read_population_spec(description);
    description.echo["population"] = spec.echo;
    const Population population(description, spec);
  } else if (description.has_sweep) {
    description.echo["sweep_points"] = check_sweep(description);
    make_walls(description, *make_flow(description.flow));
  } else {
    // What run sets up, its start checks included (RunSetup).
    const RunSetup setup(description);
  }
  return description.echo;
}

RunReport run_case(const CaseDescription& c, const fs::path& folder, const RunOptions& options) {
  // The output folder first, claimed for the run's life: an unwritable or
  // taken one is refused before any work (a flow solve can take a while);
  // one made here is removed again if the case then proves unusable.
  OutputFolder claim(folder, options.overwrite);
  if (options.overwrite) claim.remove_earlier_outputs();
  // The whole run's wall time, the flow's solve or read included.
  const auto started = Clock::now();
  std::unique_ptr<RunSetup> setup;
  try {
    setup = std::make_unique<RunSetup>(c);
  } catch (...) {
    claim.abandon();
    throw;
  }
  auto& model = setup->model;
  FibreDynamics& dynamics = setup->dynamics;
  FibreOdeSystem system(dynamics);
  ContactWatch* contact = setup->watch.active() ? &setup->watch : nullptr;

  nlohmann::ordered_json summary;
  summary["tool"] = "fibreflow";
  summary["version"] = std::string(version);
  // Left "running" (and finished false) by a run that was killed.
  summary["status"] = "running";
  summary["finished"] = false;
  summary["flow"] = dynamics.flow().describe();
  summary["inputs"] = c.echo;
  summary["integrator"] = {{"method", to_string(c.integrator.method)},
                           {"relative_tolerance", c.integrator.relative_tolerance},
                           {"absolute_tolerance", c.integrator.absolute_tolerance}};
  summary["inertia"] = inertia_json(c, dynamics.flow(), *model, initial_state(c, *model));
  // The slot's exit layer (docs/pulsation.md): the height below which the
  // inflow enters the slot, steady or over the pulse's period.
  const auto* slot = c.flow.as<SlotChannelFlowSpec>();
  if (slot && c.flow.rotation == 0.0 && c.flow.translation == Vec2::Zero()) {
    if (const auto* pulsed = dynamic_cast<const PeriodicFlowField*>(&dynamics.flow())) {
      const ExitLayer layer = pulse_exit_layer(*pulsed, slot->slot);
      summary["exit_layer"] = {{"steady_m", layer.steady},
                               {"period_mean_m", layer.mean},
                               {"least_m", layer.least},
                               {"largest_m", layer.largest}};
    } else {
      // Also at the fibre's start, where the profile has developed from a
      // plug inflow: the height to set a start height against.
      const double start_x = c.initial.placement(0);
      summary["exit_layer"] = {{"steady_m", exit_layer_height(dynamics.flow(), slot->slot, 0.0)}};
      if (start_x > -slot->slot.upstream_length && start_x < -0.5 * slot->slot.slot_width)
        summary["exit_layer"]["at_start_m"] =
            exit_layer_height(dynamics.flow(), slot->slot, 0.0, start_x);
    }
  }
  summary["files"] = {"time_series.csv", "shapes.csv", "shapes.pvd", "shapes/"};
  const fs::path summary_path = folder / "summary.json";
  write_json_atomically(summary_path, summary);  // early and small: see write_summary

  std::optional<TimeSeriesWriter> series_or_none;
  std::optional<ShapeWriter> shapes_or_none;
  try {
    std::vector<std::string> motion;
    if (system.inertial()) motion = {"centroid_u_m_s", "centroid_v_m_s", "kinetic_energy_J"};
    series_or_none.emplace(folder / "time_series.csv", *model, motion);
    shapes_or_none.emplace(folder, *model, c.output.shape_points);
  } catch (const OutputError& error) {
    summary["status"] = "failed";
    summary["finished"] = true;
    summary["failure"] = {{"reason", error.what()}, {"time_s", c.start_time}};
    write_summary(summary_path, summary);
    throw;
  }
  TimeSeriesWriter& series = *series_or_none;
  ShapeWriter& shapes = *shapes_or_none;
  if (options.trajectory) {
    *options.trajectory = Trajectory{};
    series.mirror_into(&options.trajectory->time_series);
    shapes.mirror_into(&options.trajectory->shapes);
  }
  OutputObserver observer(c, system, series, shapes, options, contact);

  RunReport report;
  report.output_folder = folder;
  std::vector<double> y;
  try {
    y = initial_ode_state(c, system, initial_state(c, *model));
  } catch (const NumericalFailure& failure) {
    summary["status"] = "failed";
    summary["finished"] = true;
    summary["failure"] = {{"reason", failure.reason()}, {"time_s", failure.time()}};
    write_summary(summary_path, summary);
    throw;
  }
  const std::vector<double> times = integration_times(c);
  double integration_time = -1.0;  // s, once the integration has ended
  auto finish = [&](const std::string& status) {
    report.status = status;
    report.wall_time = std::chrono::duration<double>(Clock::now() - started).count();
    summary["status"] = status;
    summary["finished"] = true;
    summary["statistics"] = stats_json(report.stats, report.wall_time);
    // The integration alone (the engine and its contact watch), without
    // set-up and without writing outputs: what the benchmarks compare.
    if (integration_time >= 0.0) {
      summary["statistics"]["integration_wall_time_s"] =
          integration_time - observer.output_seconds();
      summary["statistics"]["output_wall_time_s"] = observer.output_seconds();
    }
    try {
      shapes.close();  // the last shapes.pvd
    } catch (const OutputError&) {
      // Reported by the write that failed first; the .vtp files are there.
    }
    summary["largest_deflection"] = {{"over_length", observer.largest_deflection()},
                                     {"time_s", observer.largest_deflection_time()}};
    summary["time_series_rows"] = series.rows();
    summary["shapes_written"] = shapes.shapes();
    if (observer.last_state().size() > 0)
      summary["last_output"] = state_json(*model, observer.last_time(), observer.last_state());
    if (contact && status == "completed") {
      contact->finish(report.stats.end_time, system.to_physical(y));
      summary["contact"] = contact->to_json(report.stats.end_time);
      summary["end_state"] = state_json(*model, report.stats.end_time, system.to_physical(y));
    }
    write_summary(summary_path, summary);
  };
  try {
    const auto integration_started = Clock::now();
    report.stats = integrate(system, y, c.start_time, times, c.integrator, observer, &report.stats);
    integration_time = std::chrono::duration<double>(Clock::now() - integration_started).count();
  } catch (const NumericalFailure& failure) {
    series.flush();
    summary["failure"] = {
        {"reason", failure.reason()}, {"time_s", failure.time()}, {"state", failure.state()}};
    report.failure = failure.what();
    finish("failed");
    throw;
  } catch (const Interrupted& interrupt) {
    // The rows up to the last whole step are written; say how far it got.
    summary["interrupted"] = {
        {"signal", interrupt.signal_number() == SIGINT ? "SIGINT" : "SIGTERM"},
        {"time_s", interrupt.time()}};
    report.failure = interrupt.what();
    finish("interrupted");
    throw;
  } catch (const OutputError& error) {
    // Disk full or a file size limit: the files end at their last whole
    // row; the summary says why the run stopped, if it can be written.
    summary["failure"] = {{"reason", error.what()}, {"time_s", observer.last_step_time()}};
    report.failure = error.what();
    finish("failed");
    throw;
  }
  if (report.stats.stopped_by_event) {
    // The run ended at the contact: its state is the last row and shape.
    const Eigen::VectorXd q_end = system.to_physical(y);
    series.write(report.stats.end_time, q_end, report.stats.last_step_size,
                 observer.motion_columns(y));
    shapes.write(report.stats.end_time, q_end);
  }
  finish("completed");
  if (contact) {
    const std::optional<ContactEvent> e = contact->event();
    report.contact_outcome = to_string(e ? e->outcome : ContactOutcome::out_of_time);
    if (e && e->outcome == ContactOutcome::left_domain)
      report.contact_outcome += " through " + e->boundary;
  }
  return report;
}

}  // namespace fibreflow
