// The population command's files: claim, resume, rows in order, passage table
// and summary (docs/outputs.md#populations).
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <sstream>

#include "fibreflow/errors.hpp"
#include "fibreflow/interrupt.hpp"
#include "fibreflow/output.hpp"
#include "fibreflow/parallel.hpp"
#include "fibreflow/population.hpp"
#include "fibreflow/version.hpp"

namespace fibreflow {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

/// The whole rows of an existing fibres.csv: checks the header and that row
/// k is fibre k; cuts off a last line without its newline (a write that a
/// kill interrupted). Returns the number of fibres in it.
long existing_rows(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::size_t whole = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  if (whole < text.size()) {
    if (::truncate(path.c_str(), static_cast<off_t>(whole)) != 0)
      throw OutputError(fmt::format("{}: cannot cut off its unfinished last row", path.string()));
  }
  std::istringstream lines(text.substr(0, whole));
  std::string line;
  if (!std::getline(lines, line) || line != Population::csv_header())
    throw InputError(fmt::format(
        "{}: not a fibres.csv of this version (its header differs): cannot resume",
        path.string()));
  long rows = 0;
  while (std::getline(lines, line)) {
    const std::vector<std::string> fields = split_csv(line);
    if (fields.size() != split_csv(Population::csv_header()).size() ||
        fields[0] != std::to_string(rows))
      throw InputError(fmt::format("{}:{}: expected the row of fibre {}: cannot resume",
                                   path.string(), rows + 2, rows));
    ++rows;
  }
  return rows;
}

nlohmann::ordered_json read_json(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return nlohmann::ordered_json::parse(in, nullptr, /*allow_exceptions=*/false);
}

}  // namespace

std::vector<std::vector<std::string>> read_fibre_rows(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OutputError(fmt::format("{}: cannot read", path.string()));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(split_csv(line));
  return rows;
}

PopulationReport run_population(const CaseDescription& c, const fs::path& folder,
                                const PopulationOptions& options, const Ranks* ranks) {
  const auto started = Clock::now();
  const bool root = !ranks || ranks->is_root();
  const int rank_count = ranks ? ranks->size() : 1;
  PopulationReport report;
  report.threads = options.threads > 0 ? options.threads : default_threads(ranks);
  report.ranks = rank_count;
  const PopulationSpec spec = read_population_spec(c);
  report.fibres = spec.count;

  nlohmann::ordered_json inputs = c.echo;
  inputs["population"] = spec.echo;
  const fs::path fibres_path = folder / "fibres.csv", summary_path = folder / "summary.json";

  // Rank 0 claims the folder and finds where to start; the others learn it
  // (a negative value: rank 0 stopped with that status).
  std::optional<OutputFolder> claim;
  long first = 0;
  if (root) {
    try {
      claim.emplace(folder, options.resume, "use --resume to continue its population");
      if (options.resume && fs::exists(fibres_path)) {
        const nlohmann::ordered_json previous = read_json(summary_path);
        if (previous.is_discarded() || !previous.contains("inputs"))
          throw InputError(fmt::format("{}: missing or unreadable: cannot resume",
                                       summary_path.string()));
        if (previous["inputs"] != inputs)
          throw InputError(fmt::format(
              "{}: the population in this folder was run from other inputs: resume it with "
              "the same case file, or write to another folder",
              folder.string()));
        first = std::min(existing_rows(fibres_path), spec.count);
      }
    } catch (const Error& error) {
      if (ranks) ranks->broadcast(-static_cast<long>(error.status()));
      throw;
    }
    if (ranks) ranks->broadcast(first);
  } else {
    first = ranks->broadcast(0);
    if (first < 0)
      throw Error("stopped: rank 0 reported an error", static_cast<ExitStatus>(-first));
  }
  report.resumed_from = first;

  // The flow, walls and feed: solved or read once per process, shared.
  std::optional<Population> population;
  try {
    population.emplace(c, spec);
  } catch (...) {
    if (claim && first == 0 && !fs::exists(fibres_path)) claim->abandon();
    throw;
  }
  const double flux_ratio = population->slot_flux() / population->band_flux();

  nlohmann::ordered_json summary;
  std::optional<LineFile> fibres;
  auto write_summary = [&](const std::string& status) {
    summary["status"] = status;
    summary["finished"] = status != "running";
    write_json_atomically(summary_path, summary);
  };
  if (root) {
    summary["tool"] = "fibreflow";
    summary["version"] = std::string(version);
    summary["command"] = "population";
    summary["status"] = "running";
    summary["finished"] = false;
    summary["inputs"] = inputs;
    summary["flow"] = population->flow()->describe();
    summary["threads"] = report.threads;
    summary["ranks"] = rank_count;
    summary["fibres"] = spec.count;
    summary["resumed_from_fibre"] = first;
    summary["slot_flux_m2_s"] = population->slot_flux();
    summary["band_flux_m2_s"] = population->band_flux();
    summary["flux_ratio"] = flux_ratio;
    summary["files"] = {"fibres.csv", "passage.csv"};
    write_summary("running");
    const bool append = first > 0;
    fibres.emplace(fibres_path, append);
    if (!append) {
      fibres->write_line(Population::csv_header());
      fibres->flush();
    }
  }

  long done = first;
  auto last_progress = Clock::now();
  long committed = 0;
  try {
    committed = run_in_index_order(
        first, spec.count, report.threads, ranks,
        [&](long index) { return population->run_fibre(index); },
        [&](long, const std::string& row) {
          fibres->write_line(row);
          fibres->flush();
          ++done;
          if (options.progress &&
              std::chrono::duration<double>(Clock::now() - last_progress).count() >= 1.0) {
            last_progress = Clock::now();
            options.progress(done, spec.count);
          }
        });
  } catch (const Error& error) {
    if (root) {
      summary["fibres_done"] = done;
      summary["failure"] = {{"reason", error.what()}};
      try {
        write_summary("failed");
      } catch (const OutputError&) {
      }
    }
    throw;
  }
  report.run_now = committed;
  report.wall_time = std::chrono::duration<double>(Clock::now() - started).count();
  if (!root) {
    report.status = interrupt_signal() ? "interrupted" : "completed";
    return report;
  }
  summary["fibres_done"] = done;
  summary["fibres_run_now"] = committed;
  summary["wall_time_s"] = report.wall_time;
  summary["fibres_per_second"] =
      report.wall_time > 0 ? static_cast<double>(committed) / report.wall_time : 0.0;
  if (done < spec.count) {
    const int signal_number = interrupt_signal() ? interrupt_signal() : SIGTERM;
    summary["interrupted"] = {{"signal", signal_number == SIGINT ? "SIGINT" : "SIGTERM"},
                              {"fibres_done", done}};
    write_summary("interrupted");
    throw Interrupted(signal_number, fmt::format("after {} of {} fibres (fibres.csv holds them; "
                                                 "--resume runs the rest)",
                                                 done, spec.count));
  }
  fibres->flush();
  const std::vector<std::vector<std::string>> rows = read_fibre_rows(fibres_path);
  const std::vector<PassageRow> table = passage_table(rows, spec, flux_ratio);
  replace_file_atomically(folder / "passage.csv", [&](const fs::path& temporary) {
    LineFile out(temporary);
    out.write_line(
        "group,lower,upper,unit,fed,entered,not_entered,undecided,fraction_entering,passage_ratio,"
        "passage_ratio_ci95_low,passage_ratio_ci95_high");
    for (const PassageRow& r : table)
      out.write_line(fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}", r.group, r.lower, r.upper,
                                 r.unit, r.fed, r.entered, r.not_entered, r.undecided, r.fraction, r.ratio,
                                 r.ratio_low, r.ratio_high));
    out.flush();
  });
  nlohmann::ordered_json outcomes = nlohmann::ordered_json::object();
  for (const auto& row : rows) {
    const std::string& outcome = row[10];
    outcomes[outcome] = outcomes.value(outcome, 0) + 1;
  }
  const PassageRow& all = table.front();
  report.entered = all.entered;
  report.undecided = all.undecided;
  report.passage_ratio = all.ratio;
  summary["outcomes"] = outcomes;
  summary["passage_ratio"] = {{"value", all.ratio},
                              {"ci95", {all.ratio_low, all.ratio_high}},
                              {"fraction_entering", all.fraction},
                              {"entered", all.entered},
                              {"fed", all.fed}};
  write_summary("completed");
  report.status = "completed";
  return report;
}

}  // namespace fibreflow
