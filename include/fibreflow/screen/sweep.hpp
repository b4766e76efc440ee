// Parameter sweeps (docs/population.md#sweeps): the cartesian product of
// listed values of any case-file key, each point a single screening
// trajectory or an hfcrit search, one row per point in sweep.csv. The same
// machinery as populations: threads, MPI ranks, rows in index order,
// --resume, results independent of thread and rank counts.
#pragma once

#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "fibreflow/io/case_file.hpp"

namespace fibreflow {

class Ranks;

struct SweepOptions {
  int threads = 0;  // 0: all cores over the job's ranks here
  bool resume = false;
  std::function<void(long, long)> progress;  // (points done, points in all), rank 0
};

struct SweepReport {
  std::string status;
  long points = 0, run_now = 0, resumed_from = 0;
  double wall_time = 0.0;
  int threads = 1, ranks = 1;
  int flows = 0;  // distinct flows made (slot solves, field imports)
};

/// One point's sweep.csv row: its swept values and what the point's run
/// found, a single trial (mode "trial") or an H_fcrit search ("hfcrit").
struct SweepRow {
  long index = 0;
  std::vector<std::string> values;  // each swept key's value, as printed in [sweep.values]
  bool hfcrit = false;
  // mode "trial": a ContactOutcome's name, or "invalid-start" (the fibre
  // cannot start there) or "failed" (the integration failed); the
  // numbers are NaN, and the wall empty, for those two.
  static constexpr double none = std::numeric_limits<double>::quiet_NaN();
  std::string outcome;
  double start_height = none;  // m
  double time = none;          // the decision's (or end) time (s)
  std::string wall;
  long rhs_evaluations = -1;  // -1: none
  double max_deflection_over_length = none;
  double end_x = none, end_y = none, end_phi = none;  // the end placement (m, m, rad)
  // mode "hfcrit": the height reference's name, H_fcrit and the lowest
  // passing height (m; NaN without a bracket), the trials run (-1: none).
  std::string height_reference;
  double critical_height = none, lowest_passing = none;
  long trials = -1;
  std::string note;  // why a point has no result (an error's message), or ""
};

/// The row as sweep.csv holds it (NaN and -1 as empty fields).
std::string format_row(const SweepRow& row);

/// Reads [sweep] and checks every point's case (so a bad value is refused
/// before any work). Returns the number of points. Throws InputError.
long check_sweep(const CaseDescription& description);

/// Runs the sweep of a case with [sweep] into `folder` (sweep.csv and
/// summary.json). Call it on every rank under MPI.
SweepReport run_sweep(const CaseDescription& description, const std::filesystem::path& folder,
                      const SweepOptions& options, const Ranks* ranks);

}  // namespace fibreflow
