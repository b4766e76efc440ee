// Output writers (docs/outputs.md): time series CSV, fibre shapes as CSV and
// VTK PolyData with a ParaView .pvd series, and the JSON run summary.
//
// Every writer writes whole lines and flushes them as it goes, so a run that
// stops early leaves readable files: a flush is one write of whole rows, and
// a write that fails (disk full, file size limit) is cut back to the last
// whole row before the error is reported. Files that are replaced (the
// summary, shapes.pvd, flow caches) go through a uniquely named temporary
// and a rename, so readers and concurrent writers never see half of one.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fibreflow/base/files.hpp"
#include "fibreflow/fibre/fibre_model.hpp"

namespace fibreflow {

/// An output folder claimed by one run for its whole life.
///
/// The claim creates the folder if needed and takes an exclusive lock on
/// `.fibreflow.lock` inside it (flock, released by the kernel if the
/// process dies). Without `allow_existing`, the lock file is created
/// exclusively in an empty folder, so of two runs started together into one
/// new folder exactly one wins; the other is refused (OutputError, status
/// 4) before writing anything. With `allow_existing` (--force, --resume,
/// hfcrit -o) an existing folder is reused, but never one another live run
/// holds. The lock file is removed when the claim ends.
class OutputFolder {
 public:
  /// `hint` ends the message that refuses a non-empty folder.
  OutputFolder(const std::filesystem::path& folder, bool allow_existing,
               const std::string& hint = "use --force to overwrite");
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  const std::filesystem::path& path() const { return folder_; }
  /// Ends the claim of a run that wrote nothing: removes the folder again if
  /// this claim created it and only the lock file is in it.
  void abandon();
  /// For a run that replaces what the folder holds (--force): removes the
  /// outputs any fibreflow command writes there (summary.json, the tables,
  /// shapes.pvd and the shapes/ files), so that none of an earlier run's is
  /// left beside the new run's or taken for it. Other files stay. Throws
  /// OutputError when one cannot be removed.
  void remove_earlier_outputs() const;

 private:
  std::filesystem::path folder_;
  std::filesystem::path lock_path_;
  int lock_fd_ = -1;
  bool created_ = false;
};

/// time_series.csv: one row per output time. Columns (units in the names):
/// time_s, the state (FibreModel::state_names: X_m, Y_m, phi_rad,
/// eta_<i>_m for the modal model; X_m, Y_m, theta_<k>_rad for the rod),
/// midpoint_deflection_m, centroid_x_m, centroid_y_m, orientation_rad,
/// elastic_energy_J, step_size_s.
/// Numbers in rows under named columns, row after row: what a CSV writer
/// wrote, kept in memory value for value (the files hold each double's
/// shortest round-trip decimal, so reading them back gives these).
struct NumericTable {
  std::vector<std::string> columns;
  std::vector<double> values;  // row-major
  std::size_t rows() const { return columns.empty() ? 0 : values.size() / columns.size(); }
  /// Column `c` of every row.
  std::vector<double> column(std::size_t c) const {
    std::vector<double> out;
    out.reserve(rows());
    for (std::size_t r = 0; r < rows(); ++r) out.push_back(values[r * columns.size() + c]);
    return out;
  }
};

/// A run's time series and shapes in memory (RunOptions::trajectory).
struct Trajectory {
  NumericTable time_series;  // time_series.csv
  NumericTable shapes;       // shapes.csv
};

class TimeSeriesWriter {
 public:
  /// `extra_columns`: further columns (before step_size_s), whose values
  /// each write() gives in the same order.
  TimeSeriesWriter(const std::filesystem::path& path, const FibreModel& model,
                   const std::vector<std::string>& extra_columns = {});
  void write(double t, const Eigen::VectorXd& q, double step_size,
             const std::vector<double>& extra = {});
  void flush() { file_.flush(); }
  long rows() const { return rows_; }
  /// From now on every row written is also appended to `table` (its
  /// columns set to the file's); null stops it.
  void mirror_into(NumericTable* table);

 private:
  const FibreModel& model_;
  LineFile file_;
  std::vector<std::string> columns_;
  NumericTable* mirror_ = nullptr;
  long rows_ = 0;
};

/// shapes.csv (time_s, point, s_m, x_m, y_m, deflection_m), one VTK
/// PolyData file per shape in shapes/, and shapes.pvd listing them by time.
class ShapeWriter {
 public:
  ShapeWriter(const std::filesystem::path& folder, const FibreModel& model, int points);
  void write(double t, const Eigen::VectorXd& q);
  long shapes() const { return static_cast<long>(entries_.size()); }
  /// Writes shapes.pvd listing every shape (also done as shapes are written:
  /// at once for the first 64, then at most every half second, so that many
  /// shapes do not cost a rewrite each).
  void close() { write_collection(); }
  /// As TimeSeriesWriter::mirror_into, for shapes.csv's rows.
  void mirror_into(NumericTable* table);

 private:
  void write_collection();
  NumericTable* mirror_ = nullptr;
  const FibreModel& model_;
  std::filesystem::path folder_;
  Eigen::VectorXd arc_lengths_;
  LineFile table_;
  std::vector<std::pair<double, std::string>> entries_;
  std::size_t listed_ = 0;  // entries in the shapes.pvd on disk
  std::chrono::steady_clock::time_point last_listed_;
};

/// Writes JSON to `path` through replace_file_atomically, so the file is
/// always either the old or the new summary, never half of one.
void write_json_atomically(const std::filesystem::path& path, const nlohmann::ordered_json& json);

/// The last resort when the disk is full: overwrites `path` in place
/// (truncate, then one write), reusing its blocks. Returns false if even
/// that failed.
bool overwrite_json_in_place(const std::filesystem::path& path,
                             const nlohmann::ordered_json& json) noexcept;

/// Shortest round-trip decimal form of a double (deterministic).
std::string format_number(double value);

}  // namespace fibreflow
