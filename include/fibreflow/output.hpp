// Output writers (docs/outputs.md): time series CSV, fibre shapes as CSV and
// VTK PolyData with a ParaView .pvd series, and the JSON run summary.
//
// Every writer writes whole lines and flushes them as it goes, so a run that
// stops early leaves readable files; the summary is replaced atomically.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fibreflow/fibre_model.hpp"

namespace fibreflow {

/// A text file written line by line; throws OutputError on any failure.
class LineFile {
 public:
  explicit LineFile(const std::filesystem::path& path);
  ~LineFile();
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;
  void write_line(const std::string& line);  // appends '\n'
  void flush();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
};

/// time_series.csv: one row per output time. Columns (units in the names):
/// time_s, X_m, Y_m, phi_rad, eta_<i>_m (i = 1..m), midpoint_deflection_m,
/// centroid_x_m, centroid_y_m, orientation_rad, elastic_energy_J, step_size_s.
class TimeSeriesWriter {
 public:
  TimeSeriesWriter(const std::filesystem::path& path, const FibreModel& model);
  void write(double t, const Eigen::VectorXd& q, double step_size);
  void flush() { file_.flush(); }
  long rows() const { return rows_; }

 private:
  const FibreModel& model_;
  LineFile file_;
  long rows_ = 0;
};

/// shapes.csv (time_s, point, s_m, x_m, y_m, deflection_m), one VTK
/// PolyData file per shape in shapes/, and shapes.pvd listing them by time.
class ShapeWriter {
 public:
  ShapeWriter(const std::filesystem::path& folder, const FibreModel& model, int points);
  void write(double t, const Eigen::VectorXd& q);
  long shapes() const { return static_cast<long>(entries_.size()); }

 private:
  void write_collection() const;
  const FibreModel& model_;
  std::filesystem::path folder_;
  Eigen::VectorXd arc_lengths_;
  LineFile table_;
  std::vector<std::pair<double, std::string>> entries_;
};

/// Writes JSON to `path` through a temporary file and a rename, so the file
/// is always either the old or the new summary, never half of one.
void write_json_atomically(const std::filesystem::path& path, const nlohmann::ordered_json& json);

/// Shortest round-trip decimal form of a double (deterministic).
std::string format_number(double value);

}  // namespace fibreflow
