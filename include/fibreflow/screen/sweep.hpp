// Parameter sweeps (docs/population.md#sweeps): the cartesian product of
// listed values of any case-file key, each point a single screening
// trajectory or an hfcrit search, one row per point in sweep.csv. The same
// machinery as populations: threads, MPI ranks, rows in index order,
// --resume, results independent of thread and rank counts.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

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
};

/// Reads [sweep] and checks every point's case (so a bad value is refused
/// before any work). Returns the number of points. Throws InputError.
long check_sweep(const CaseDescription& description);

/// Runs the sweep of a case with [sweep] into `folder` (sweep.csv and
/// summary.json). Call it on every rank under MPI.
SweepReport run_sweep(const CaseDescription& description, const std::filesystem::path& folder,
                      const SweepOptions& options, const Ranks* ranks);

}  // namespace fibreflow
