// fibreflow: command-line front end (docs/cli.md). Thin by design: parse the
// command line, call the library, map errors to exit statuses.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <new>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/base/parallel.hpp"
#include "fibreflow/driver/simulation.hpp"
#include "fibreflow/geometry/walls.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/io/output.hpp"
#include "fibreflow/io/probe.hpp"
#include "fibreflow/screen/hfcrit.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/screening.hpp"
#include "fibreflow/screen/sweep.hpp"
#include "fibreflow/version.hpp"

namespace fs = std::filesystem;
using fibreflow::ExitStatus;

namespace {

int report_error(const fibreflow::Error& error) {
  fmt::print(stderr, "fibreflow: error: {}\n", error.what());
  return static_cast<int>(error.status());
}

/// The command line's conventions put into the case: the starting height's
/// reference point and which way an arc's ends face.
void apply_conventions(fibreflow::CaseDescription& c, const std::string& reference,
                       const std::string& ends) {
  if (!reference.empty())
    fibreflow::set_height_reference(
        c, *fibreflow::value_named(fibreflow::height_reference_names, reference));
  if (!ends.empty()) {
    if (c.fibre.curvature == 0.0 && !c.fibre.shaped_rod())
      throw fibreflow::InputError(fmt::format(
          "{}: --ends {}: a straight fibre has no ends to face the slotted wall or away from it; "
          "give [initial] orientation_deg",
          c.source.string(), ends));
    // The arc horizontal, its centre of curvature below the midpoint (ends
    // toward the slotted wall, phi = 180 deg) or above it (away, phi = 0).
    c.initial.placement(2) = ends == "toward" ? std::numbers::pi : 0.0;
    c.echo["initial"]["placement"][2] = c.initial.placement(2);
    c.echo["initial"]["arc_ends"] = ends;
  }
}

int run_command(const std::string& case_path, std::string output, bool force, bool quiet,
                const std::optional<double>& start_height, const std::string& reference,
                const std::string& ends) {
  fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  apply_conventions(description, reference, ends);
  // H_f studies: the same case released from another height, of the
  // reference point above the slotted wall.
  if (start_height) fibreflow::set_start_height(description, *start_height);
  if (output.empty()) output = fs::path(case_path).stem().string() + ".out";
  fibreflow::RunOptions options;
  options.overwrite = force;
  if (!quiet) {
    options.progress = [&description](double t, double fraction) {
      fmt::print(stderr, "fibreflow: t = {:.6g} s of {:.6g} s ({:.0f} %)\n", t,
                 description.end_time, 100.0 * fraction);
    };
  }
  const fibreflow::RunReport report = fibreflow::run_case(description, output, options);
  if (!quiet)
    fmt::print(
        "fibreflow: {} '{}' with {}: {} steps ({} rejected), {} right-hand sides, "
        "{:.3g} s; output in {}\n",
        report.status, description.name, fibreflow::to_string(description.integrator.method),
        report.stats.accepted_steps, report.stats.rejected_steps, report.stats.rhs_evaluations,
        report.wall_time, output);
  if (!quiet && !report.contact_outcome.empty())
    fmt::print("fibreflow: contact outcome: {} at t = {:.6g} s\n", report.contact_outcome,
               report.stats.end_time);
  return 0;
}

int hfcrit_command(const std::string& case_path, std::optional<double> low_given, double high,
                   double tolerance, std::optional<int> scan_given, const std::string& rule_given,
                   const std::string& output, const std::string& reference,
                   const std::string& ends) {
  fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  apply_conventions(description, reference, ends);
  const fibreflow::Scenario scenario(description);
  fibreflow::HfcritRequest request;
  request.low = low_given;
  request.high = high;
  request.tolerance = tolerance;
  request.scan_points = scan_given;
  if (!rule_given.empty())
    request.rule = *fibreflow::value_named(fibreflow::contact_rule_names, rule_given);
  const fibreflow::HfcritPlan plan = fibreflow::plan_hfcrit(scenario, request);
  fmt::print(
      "fibreflow: H_fcrit of '{}': scan of {} heights in [{:g}, {:g}] m (finer beside touches of "
      "the slot's mouth above the highest that enters), then bisection to {:g} m "
      "({} rule; height of the {} above the slotted wall)\n",
      description.name, plan.scan_points, plan.low, plan.high, plan.tolerance,
      fibreflow::to_string(plan.rule), fibreflow::to_string(description.contact.height_reference));
  fmt::print("{:>6} {:>14} {:>12} {:>14} {:>26}\n", "trial", "H_f (m)", "outcome", "time (s)",
             "wall");
  int number = 0;
  const fibreflow::HfcritReport report =
      fibreflow::run_hfcrit(scenario, plan, output, [&](const fibreflow::TrialResult& t) {
        fmt::print("{:>6} {:>14.9f} {:>12} {:>14.6g} {:>26}\n", ++number, t.height,
                   fibreflow::to_string(t.outcome), t.time, t.wall);
        std::fflush(stdout);
      });
  // The bracket's top: the lowest height tried that does not enter (it
  // passes, touches the corner or another wall, or is stapled).
  fmt::print("fibreflow: H_fcrit = {:.6f} mm (enters at {:.9g} m, does not enter at {:.9g} m)\n",
             report.result.critical_height * 1e3, report.result.critical_height,
             report.result.lowest_passing);
  return 0;
}

int check_command(const std::string& case_path) {
  fmt::print("{}\n", fibreflow::check_case(fibreflow::read_case_file(case_path)).dump(2));
  return 0;
}

/// The case's flow at the points of a CSV file (docs/cli.md#probe).
int probe_command(const std::string& case_path, const std::string& points_path,
                  const std::string& output, bool force) {
  const fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  const std::vector<fibreflow::ProbePoint> points = fibreflow::read_probe_points(points_path);
  std::error_code ec;
  // Never into a run's output folder while it is claimed, nor over a file
  // of one (--force or not): the run's files and its summary would no
  // longer agree.
  const fs::path folder = fs::absolute(fs::path(output), ec).parent_path();
  if (fs::exists(folder / ".fibreflow.lock", ec))
    throw fibreflow::OutputError(fmt::format(
        "{}: its folder is claimed by a run (.fibreflow.lock: running, or killed); write the "
        "probe elsewhere",
        output));
  if (fs::exists(folder / "summary.json", ec) && fs::exists(output, ec))
    throw fibreflow::OutputError(fmt::format(
        "{}: a file of the run in its folder (summary.json is there); write the probe elsewhere",
        output));
  if (!force && fs::exists(output, ec))
    throw fibreflow::OutputError(fmt::format("{}: exists; give --force to replace it", output));
  const fibreflow::FlowPtr flow = fibreflow::make_flow(description.flow);
  fibreflow::write_probe(*flow, points, output);
  fmt::print("fibreflow: {} points of '{}' ({}) in {}\n", points.size(), description.name,
             flow->describe(), output);
  return 0;
}

/// What population and sweep share: the thread count checked, the default
/// output folder, and the progress line (rank 0 only, unless quiet).
std::function<void(long, long)> many_items(const std::string& case_path, std::string& output,
                                           int threads, bool quiet, const fibreflow::Ranks& ranks,
                                           const std::string& items) {
  if (threads < 0 || threads > 1024)
    throw fibreflow::InputError("--threads must lie in [0, 1024] (0: all cores)");
  if (output.empty()) output = fs::path(case_path).stem().string() + ".out";
  if (quiet || !ranks.is_root()) return {};
  return [items](long done, long total) {
    fmt::print(stderr, "fibreflow: {} of {} {} ({:.0f} %)\n", done, total, items,
               100.0 * static_cast<double>(done) / static_cast<double>(total));
  };
}

int sweep_command(const std::string& case_path, std::string output, int threads, bool resume,
                  bool quiet, const fibreflow::Ranks& ranks) {
  const fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  if (!description.has_sweep)
    throw fibreflow::InputError(
        fmt::format("{}: no [sweep] table: see docs/population.md#sweeps", case_path));
  fibreflow::SweepOptions options;
  options.threads = threads;
  options.resume = resume;
  options.progress = many_items(case_path, output, threads, quiet, ranks, "points");
  const fibreflow::SweepReport report = fibreflow::run_sweep(description, output, options, &ranks);
  if (!quiet && ranks.is_root())
    fmt::print(
        "fibreflow: {} sweep '{}': {} points ({} run now, {} resumed) on {} threads x {} "
        "ranks in {:.3g} s; output in {}\n",
        report.status, description.name, report.points, report.run_now, report.resumed_from,
        report.threads, report.ranks, report.wall_time, output);
  return 0;
}

int population_command(const std::string& case_path, std::string output, int threads, bool resume,
                       bool quiet, const fibreflow::Ranks& ranks) {
  const fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  if (!description.has_population)
    throw fibreflow::InputError(
        fmt::format("{}: no [population] table: see docs/population.md", case_path));
  fibreflow::PopulationOptions options;
  options.threads = threads;
  options.resume = resume;
  options.progress = many_items(case_path, output, threads, quiet, ranks, "fibres");
  const fibreflow::PopulationReport report =
      fibreflow::run_population(description, output, options, &ranks);
  if (!quiet && ranks.is_root())
    fmt::print(
        "fibreflow: {} population '{}': {} fibres ({} run now, {} resumed) on {} threads x {} "
        "ranks in {:.3g} s; {} entered, {} undecided; passage ratio P = {:.4g}; output in {}\n",
        report.status, description.name, report.fibres, report.run_now, report.resumed_from,
        report.threads, report.ranks, report.wall_time, report.entered, report.undecided,
        report.passage_ratio, output);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // MPI starts only under mpirun (parallel.hpp); one Ranks per process.
  const fibreflow::Ranks ranks(argc, argv);
  CLI::App app{"fibreflow: a curled flexible fibre in 2-D viscous flow"};
  app.set_version_flag("--version", std::string("fibreflow ") + fibreflow::version);
  app.require_subcommand(1);

  std::string case_path;
  std::string output;
  bool force = false;
  bool quiet = false;
  // An empty -o would silently mean the default folder.
  const CLI::Validator non_empty(
      [](const std::string& text) {
        return text.empty() ? std::string("an empty path; leave -o out for the default") : "";
      },
      "PATH");
  CLI::App* run = app.add_subcommand("run", "Run a case file and write its outputs");
  run->add_option("case", case_path, "Case file (TOML), see docs/case-file.md")->required();
  run->add_option("-o,--output", output, "Output folder (default: <case name>.out)")
      ->check(non_empty);
  run->add_flag("-f,--force", force, "Write into an existing, non-empty output folder");
  run->add_flag("-q,--quiet", quiet, "No progress or closing report");
  std::optional<double> start_height;
  const CLI::Validator finite(
      [](const std::string& text) {
        try {
          std::size_t used = 0;
          const double value = std::stod(text, &used);
          if (used == text.size() && std::isfinite(value)) return std::string();
        } catch (const std::exception&) {
        }
        return "'" + text + "' is not a finite number";
      },
      "FINITE");
  CLI::Option* start_height_option =
      run->add_option("--start-height", start_height,
                      "Start with the reference point (--reference) this far above the slotted "
                      "wall (m), for slot studies")
          ->check(finite);
  std::string reference, ends;
  const std::vector<std::string> references = {"midpoint", "lowest", "centroid", "leading-end"};
  run->add_option("--reference", reference,
                  "Starting height's reference point (default: the case's [contact] "
                  "height_reference, midpoint); with --start-height")
      ->check(CLI::IsMember(references))
      ->needs(start_height_option);
  run->add_option("--ends", ends, "An arc's ends toward or away from the slotted wall")
      ->check(CLI::IsMember({"toward", "away"}));

  std::optional<double> low;
  double high = 1.0e-3, tolerance = 1e-6;
  std::optional<int> scan_points;
  std::string hfcrit_output;
  CLI::App* hfcrit =
      app.add_subcommand("hfcrit", "Critical starting height H_fcrit of a slot case");
  hfcrit->add_option("case", case_path, "Case file (TOML) with a slot-channel flow")->required();
  hfcrit
      ->add_option("--low", low,
                   "Lowest H_f tried, must enter (m; default: the lowest at which it fits)")
      ->check(finite);
  hfcrit->add_option("--high", high, "Highest H_f tried, must not enter (m)")
      ->capture_default_str();
  hfcrit->add_option("--tolerance", tolerance, "Bisection tolerance on H_f (m)")
      ->capture_default_str();
  hfcrit->add_option("--scan", scan_points,
                     "Heights scanned before bisection (default 12; 48 in a pulsating flow)");
  std::string rule;
  hfcrit
      ->add_option("--rule", rule,
                   "first-contact or continued (default: the case's [contact] rule)")
      ->check(CLI::IsMember({"first-contact", "continued"}));
  hfcrit->add_option("-o,--output", hfcrit_output, "Folder for hfcrit.json (optional)")
      ->check(non_empty);
  hfcrit
      ->add_option("--reference", reference,
                   "H_f's reference point (default: the case's [contact] height_reference, "
                   "midpoint)")
      ->check(CLI::IsMember(references));
  hfcrit->add_option("--ends", ends, "An arc's ends toward or away from the slotted wall")
      ->check(CLI::IsMember({"toward", "away"}));

  CLI::App* population =
      app.add_subcommand("population", "Screen a fibre population: passage ratio by class");
  population->add_option("case", case_path, "Case file (TOML) with a [population] table")
      ->required();
  population->add_option("-o,--output", output, "Output folder (default: <case name>.out)")
      ->check(non_empty);
  int threads = 0;
  population->add_option("--threads", threads, "Threads (default 0: all cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  bool resume = false;
  population->add_flag("--resume", resume,
                       "Continue the population in the output folder: run only what is missing");
  population->add_flag("-q,--quiet", quiet, "No progress or closing report");

  CLI::App* sweep = app.add_subcommand("sweep", "Run a grid of parameter values ([sweep])");
  sweep->add_option("case", case_path, "Case file (TOML) with a [sweep] table")->required();
  sweep->add_option("-o,--output", output, "Output folder (default: <case name>.out)")
      ->check(non_empty);
  sweep->add_option("--threads", threads, "Threads (default 0: all cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  sweep->add_flag("--resume", resume, "Continue the sweep in the output folder");
  sweep->add_flag("-q,--quiet", quiet, "No progress or closing report");

  CLI::App* check = app.add_subcommand("check", "Validate a case file and print it resolved");
  check->add_option("case", case_path, "Case file (TOML)")->required();

  std::string points_path, probe_output;
  CLI::App* probe =
      app.add_subcommand("probe", "The case's flow velocity at points and times of a CSV file");
  probe->add_option("case", case_path, "Case file (TOML)")->required();
  probe->add_option("--points", points_path, "CSV with columns x, y (m) and optionally t (s)")
      ->required();
  probe->add_option("-o,--output", probe_output, "CSV written: x, y, t, u, v")
      ->required()
      ->check(non_empty);
  probe->add_flag("-f,--force", force, "Replace an existing output file");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int status = app.exit(error);
    return status == 0 ? 0 : static_cast<int>(ExitStatus::usage);
  }

  // SIGINT and SIGTERM stop a run gracefully (docs/cli.md#interrupts); a
  // file size limit (ulimit -f) is a write error like a full disk, not a
  // silent kill by SIGXFSZ.
  fibreflow::install_interrupt_handlers();
  std::signal(SIGXFSZ, SIG_IGN);
  // One process's commands under mpirun would each write the same folder
  // (and the loser's error abort the winner): refused on every rank, said
  // once, before any work.
  if (ranks.size() > 1 && !*population && !*sweep) {
    if (ranks.is_root())
      fmt::print(stderr,
                 "fibreflow: error: {} is one process: under mpirun ({} ranks) only population "
                 "and sweep share their work; start it without mpirun\n",
                 app.get_subcommands().front()->get_name(), ranks.size());
    return static_cast<int>(ExitStatus::usage);
  }
  try {
    if (*run) return run_command(case_path, output, force, quiet, start_height, reference, ends);
    if (*check) return check_command(case_path);
    if (*probe) return probe_command(case_path, points_path, probe_output, force);
    if (*population) return population_command(case_path, output, threads, resume, quiet, ranks);
    if (*sweep) return sweep_command(case_path, output, threads, resume, quiet, ranks);
    if (*hfcrit)
      return hfcrit_command(case_path, low, high, tolerance, scan_points, rule, hfcrit_output,
                            reference, ends);
  } catch (const fibreflow::Error& error) {
    const int status = report_error(error);
    // Under MPI, an error on one rank ends them all (the others may wait).
    if (ranks.size() > 1 && error.status() != ExitStatus::interrupted_sigint &&
        error.status() != ExitStatus::interrupted_sigterm)
      ranks.abort(status);
    return status;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr, "fibreflow: error: out of memory\n");
    if (ranks.size() > 1) ranks.abort(static_cast<int>(ExitStatus::numerical_failure));
    return static_cast<int>(ExitStatus::numerical_failure);
  } catch (const std::exception& error) {
    fmt::print(stderr, "fibreflow: internal error: {}\n", error.what());
    if (ranks.size() > 1) ranks.abort(static_cast<int>(ExitStatus::internal_error));
    return static_cast<int>(ExitStatus::internal_error);
  }
  return static_cast<int>(ExitStatus::usage);
}
