// The files of a run of many independent items (a population's fibres, a
// sweep's points): the folder claimed by rank 0, a table of one row per item
// written in index order as items finish, resumable after a kill, and a
// summary. Internal to the library (population_run.cpp, sweep.cpp).
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "fibreflow/base/parallel.hpp"
#include "fibreflow/io/output.hpp"

namespace fibreflow::detail {

class TableRun {
 public:
  /// Claims `folder` (rank 0; with `resume` an existing one, whose summary
  /// must hold the same `inputs`) and finds the first item to run: after the
  /// rows already in `table_name` when resuming. Collective under MPI.
  TableRun(const std::filesystem::path& folder, std::string table_name, std::string header,
           long count, nlohmann::ordered_json inputs, const std::string& command, bool resume,
           const Ranks* ranks, int threads);

  long first() const { return first_; }
  bool root() const { return root_; }
  int threads() const { return threads_; }
  int ranks() const { return rank_count_; }
  /// The summary, written by start() and finish() (rank 0).
  nlohmann::ordered_json& summary() { return summary_; }
  const std::filesystem::path& folder() const { return folder_; }
  std::filesystem::path table_path() const { return folder_ / table_name_; }

  /// Resuming: checks every kept row (rank 0) with `check`, which returns
  /// what is wrong with row `index` or "" (a row edited by hand, another
  /// run's rows); throws InputError naming the table's file and line.
  void check_kept_rows(
      const std::function<std::string(long, const std::vector<std::string>&)>& check) const;
  /// Removes a folder this run made if nothing was written to it.
  void abandon();
  /// Writes the "running" summary and opens the table (rank 0).
  void start();
  /// Computes the items left, rows to the table in order. On an error the
  /// summary says "failed"; on SIGINT or SIGTERM "interrupted" (and
  /// Interrupted is thrown, naming `what` as in "174 of 300 fibres").
  /// Returns the rows written now (0 off rank 0).
  long run(const std::function<std::string(long)>& compute, const std::string& what,
           const std::function<void(long, long)>& progress);
  /// The final summary (rank 0): "completed", or another ending status
  /// ("undecided": a population with no decided fibre).
  void complete(const std::string& status = "completed");
  /// The summary "failed" with `reason` (rank 0), after the table: a step
  /// after the rows (passage.csv) that could not be done. With no room for
  /// the summary, its essentials overwritten in place.
  void fail(const std::string& reason);

 private:
  void write_summary(const std::string& status);

  std::filesystem::path folder_;
  std::string table_name_, header_;
  long count_ = 0, first_ = 0, done_ = 0;
  const Ranks* ranks_ = nullptr;
  bool root_ = true;
  int rank_count_ = 1, threads_ = 1;
  std::optional<OutputFolder> claim_;
  std::optional<LineFile> table_;
  nlohmann::ordered_json summary_;
  std::chrono::steady_clock::time_point started_;
};

/// Text made safe as one unquoted CSV field: commas, quotes and line breaks
/// become spaces.
std::string csv_field(std::string text);
/// A CSV line's fields (no quoting: fibreflow's tables hold none).
std::vector<std::string> split_csv(const std::string& line);
/// A table's rows, the header skipped.
std::vector<std::vector<std::string>> read_table_rows(const std::filesystem::path& path);

}  // namespace fibreflow::detail
