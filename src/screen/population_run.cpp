// The population command's files (docs/outputs.md#populations): fibres.csv
// through the shared table run, then passage.csv and the summary's totals.
#include <fmt/format.h>

#include <fstream>
#include <map>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/parallel.hpp"
#include "fibreflow/io/output.hpp"
#include "fibreflow/screen/population.hpp"
#include "screen/table_run.hpp"

namespace fibreflow {
namespace fs = std::filesystem;

std::vector<std::vector<std::string>> read_fibre_rows(const fs::path& path) {
  return detail::read_table_rows(path);
}

void for_each_fibre_row(const fs::path& path, const RowVisitor& visit) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OutputError(fmt::format("{}: cannot read", path.string()));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    if (!line.empty()) visit(detail::split_csv(line));
}

namespace {

// passage.csv, replaced atomically.
void write_passage(const fs::path& path, const std::vector<PassageRow>& table) {
  replace_file_atomically(path, [&](const fs::path& temporary) {
    LineFile out(temporary);
    out.write_line(
        "group,lower,upper,unit,fed,entered,not_entered,stapled,undecided,fraction_entering,"
        "passage_ratio,passage_ratio_ci95_low,passage_ratio_ci95_high");
    for (const PassageRow& r : table) {
      // A class none of whose fibres was decided has no passage ratio.
      const std::string ratio =
          r.fed > r.undecided
              ? fmt::format("{},{},{},{}", r.fraction, r.ratio, r.ratio_low, r.ratio_high)
              : std::string(",,,");
      out.write_line(fmt::format("{},{},{},{},{},{},{},{},{},{}", r.group, r.lower, r.upper, r.unit,
                                 r.fed, r.entered, r.not_entered, r.stapled, r.undecided, ratio));
    }
    out.flush();
  });
}

}  // namespace

PopulationReport run_population(const CaseDescription& c, const fs::path& folder,
                                const PopulationOptions& options, const Ranks* ranks) {
  const PopulationSpec spec = read_population_spec(c);
  nlohmann::ordered_json inputs = c.echo;
  inputs["population"] = spec.echo;
  detail::TableRun run(folder, "fibres.csv", Population::csv_header(), spec.count, inputs,
                       "population", options.resume, ranks, options.threads);
  PopulationReport report;
  report.fibres = spec.count;
  report.threads = run.threads();
  report.ranks = run.ranks();
  report.resumed_from = run.first();

  // The flow, walls and feed: solved or read once per process, shared.
  std::optional<Population> population;
  try {
    population.emplace(c, spec);
  } catch (...) {
    run.abandon();
    throw;
  }
  // Kept rows are this population's own, as drawn (docs/population.md).
  run.check_kept_rows([&](long index, const std::vector<std::string>& row) {
    return population->check_row(index, row);
  });
  const double flux_ratio = population->slot_flux() / population->band_flux();
  nlohmann::ordered_json& summary = run.summary();
  summary["flow"] = population->flow()->describe();
  summary["slot_flux_m2_s"] = population->slot_flux();
  summary["band_flux_m2_s"] = population->band_flux();
  summary["flux_ratio"] = flux_ratio;
  summary["files"] = {"fibres.csv", "passage.csv"};
  run.start();
  report.run_now =
      run.run([&](long index) { return population->run_fibre(index); }, "fibres", options.progress);
  report.wall_time = summary.value("wall_time_s", 0.0);
  summary["fibres_per_second"] = summary.value("items_per_second", 0.0);
  if (!run.root()) {
    report.status = "completed";
    return report;
  }
  // Two passes over fibres.csv, no row held: memory does not grow with count.
  std::map<std::string, long> outcome_counts;
  std::vector<PassageRow> table;
  try {
    table =
        passage_table([&](const RowVisitor& visit) { for_each_fibre_row(run.table_path(), visit); },
                      spec, flux_ratio, &outcome_counts);
    write_passage(folder / "passage.csv", table);
  } catch (const Error& error) {
    // The fibres are all in fibres.csv; the summary says what is missing.
    run.fail(fmt::format("{} (fibres.csv holds every fibre; --resume writes passage.csv again)",
                         error.what()));
    throw;
  }
  nlohmann::ordered_json outcomes = nlohmann::ordered_json::object();
  for (const auto& [outcome, n] : outcome_counts) outcomes[outcome] = n;
  const PassageRow& all = table.front();
  report.entered = all.entered;
  report.undecided = all.undecided;
  report.passage_ratio = all.ratio;
  summary["outcomes"] = outcomes;
  const long decided = all.fed - all.undecided;
  if (decided == 0) {
    // A passage ratio from no decided fibre is not a result. Every draw
    // invalid is the population's inputs' fault, not the run's length.
    const bool no_fibre = outcome_counts["invalid-draw"] == all.fed;
    const std::string reason =
        no_fibre ? fmt::format(
                       "none of the {} draws made a valid fibre or placement: no passage ratio; "
                       "see the reasons in fibres.csv's warnings column",
                       all.fed)
                 : fmt::format(
                       "none of the {} fibres was decided (outcomes {}): no passage ratio; raise "
                       "[integrator] end_time, or see the draws' warnings in fibres.csv",
                       all.fed, outcomes.dump());
    summary["passage_ratio"] = nullptr;
    summary["failure"] = {{"reason", reason}};
    run.complete("undecided");
    throw Error(fmt::format("population: {}", reason),
                no_fibre ? ExitStatus::input_error : ExitStatus::numerical_failure);
  }
  summary["passage_ratio"] = {{"value", all.ratio},
                              {"ci95", {all.ratio_low, all.ratio_high}},
                              {"fraction_entering", all.fraction},
                              {"entered", all.entered},
                              {"fed", all.fed}};
  nlohmann::ordered_json warnings = nlohmann::ordered_json::array();
  if (all.undecided > 0)
    warnings.push_back(fmt::format(
        "{} of {} fibres were undecided (out of time, stalled, failed or invalid draws): P counts "
        "them as fed and not entered",
        all.undecided, all.fed));
  // Classes that hold no fibre at all (edges beyond what was drawn).
  std::map<std::string, long> in_classes;
  for (const PassageRow& r : table)
    if (r.group != "all") in_classes[r.group] += r.fed;
  for (const auto& [group, fed] : in_classes)
    if (fed == 0 && outcome_counts["invalid-draw"] < all.fed)
      warnings.push_back(fmt::format(
          "no fibre fell within the {} classes' edges: passage.csv's {} rows are all empty "
          "(check [population.classes] {} against the drawn values in fibres.csv)",
          group, group,
          group == "curl"        ? "curl_index"
          : group == "stiffness" ? "bending_stiffness"
                                 : group));
  if (!warnings.empty()) {
    summary["warnings"] = warnings;
    for (const auto& text : warnings) warn(text.get<std::string>());
  }
  run.complete();
  report.status = "completed";
  return report;
}

}  // namespace fibreflow
