// One run of a case: model + flow -> integrator -> observers -> writers.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "fibreflow/integrate/integrator.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/io/output.hpp"

namespace fibreflow {

struct RunOptions {
  bool overwrite = false;  // allow an existing, non-empty output folder
  /// Called now and then with (t, fraction done); empty for silence.
  std::function<void(double, double)> progress;
  double progress_interval = 1.0;  // s of wall time between progress calls
  /// When given, the run also keeps its time series and shapes here, row
  /// for row and value for value as time_series.csv and shapes.csv hold
  /// them (what the Python module returns).
  Trajectory* trajectory = nullptr;
};

struct RunReport {
  std::string status;           // "completed", "failed" or "interrupted"
  std::string contact_outcome;  // slot flows: enters, passes, corner, ... ("" otherwise)
  IntegrationStats stats;
  double wall_time = 0.0;  // s
  std::optional<std::string> failure;
  std::filesystem::path output_folder;
};

/// Runs the case, writing time_series.csv, shapes.csv, shapes/, shapes.pvd
/// and summary.json into `folder`, claimed for the run (OutputFolder). A
/// numerical failure is reported in the summary (status "failed", with its
/// time and state) after everything computed so far has been written, then
/// rethrown as NumericalFailure; an output failure (disk full) likewise as
/// OutputError; SIGINT or SIGTERM (interrupt.hpp) ends the run after its
/// current step with status "interrupted" and rethrows Interrupted.
RunReport run_case(const CaseDescription& description, const std::filesystem::path& folder,
                   const RunOptions& options);

/// What `fibreflow check` prints: the case resolved (its echo), with its
/// [population] as read and its sweep's point count (every point's case
/// read). Throws InputError for what `run` would refuse before its first
/// step: the flow is made (its files read, or solved or read from its
/// cache) with the walls it makes or the case gives, and for a case that
/// is not a population or a sweep the fibre's start checked against them
/// (in the fluid, clear of every wall).
nlohmann::ordered_json check_case(CaseDescription description);

}  // namespace fibreflow
