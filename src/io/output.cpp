#include "fibreflow/io/output.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {
namespace fs = std::filesystem;

std::string format_number(double value) {
  return fmt::format("{}", value);
}

OutputFolder::OutputFolder(const fs::path& folder, bool allow_existing, const std::string& hint)
    : folder_(folder), lock_path_(folder / ".fibreflow.lock") {
  std::error_code ec;
  const fs::file_status status = fs::status(folder, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw OutputError(
        fmt::format("{}: cannot use as output folder: {}", folder.string(), ec.message()));
  if (fs::exists(status) && !fs::is_directory(status))
    throw OutputError(fmt::format("{}: exists and is not a folder", folder.string()));
  // A symbolic link to nothing: said as such, not as "File exists".
  if (!fs::exists(status) && fs::is_symlink(fs::symlink_status(folder, ec)))
    throw OutputError(fmt::format("{}: a symbolic link to {}, which does not exist",
                                  folder.string(), fs::read_symlink(folder, ec).string()));
  if (!fs::exists(status)) {
    created_ = fs::create_directories(folder, ec);
    // The creation's own error (a read-only or immutable parent: permission
    // denied), not the one of the check that follows it.
    const std::error_code created = ec;
    std::error_code check;
    if (created && !fs::is_directory(folder, check))
      throw OutputError(
          fmt::format("{}: cannot create output folder: {}", folder.string(), created.message()));
  }
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    throw OutputError(fmt::format("{}: output folder is not writable", folder.string()));
  const std::string taken =
      fmt::format("{}: output folder exists and is not empty ({})", folder.string(), hint);
  if (!allow_existing && !fs::is_empty(folder, ec)) {
    // A folder a live run holds is in use, whatever the hint says (its
    // --resume would be refused as in use too).
    const int held = ::open(lock_path_.c_str(), O_RDONLY | O_CLOEXEC);
    const bool in_use = held >= 0 && ::flock(held, LOCK_SH | LOCK_NB) != 0;
    if (held >= 0) ::close(held);
    if (in_use)
      throw OutputError(
          fmt::format("{}: output folder is in use by another fibreflow run", folder.string()));
    throw OutputError(taken);
  }
  if (ec)
    throw OutputError(
        fmt::format("{}: cannot read output folder: {}", folder.string(), ec.message()));
  // Create-exclusive without allow_existing: of two runs that both found
  // the folder empty, only one creates the lock file.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int flags = O_RDWR | O_CREAT | O_CLOEXEC | (allow_existing ? 0 : O_EXCL);
    lock_fd_ = ::open(lock_path_.c_str(), flags, 0644);
    if (lock_fd_ < 0) {
      if (errno == EEXIST) throw OutputError(taken);
      throw OutputError(fmt::format("{}: cannot create the lock file: {}", lock_path_.string(),
                                    std::strerror(errno)));
    }
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(lock_fd_);
      lock_fd_ = -1;
      throw OutputError(
          fmt::format("{}: output folder is in use by another fibreflow run", folder.string()));
    }
    // The lock file may have been removed by a claim that just ended, after
    // we opened it: hold the lock only on the file that is in the folder.
    struct stat held {
    }, named{};
    if (::fstat(lock_fd_, &held) == 0 && ::stat(lock_path_.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      const std::string pid = fmt::format("{}\n", static_cast<long>(::getpid()));
      if (::ftruncate(lock_fd_, 0) != 0 || ::write(lock_fd_, pid.data(), pid.size()) < 0) {
        // The pid is for people; the lock does not need it.
      }
      return;
    }
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (!allow_existing) throw OutputError(taken);
  }
  throw OutputError(fmt::format("{}: cannot claim the output folder", folder.string()));
}

OutputFolder::~OutputFolder() {
  if (lock_fd_ < 0) return;
  ::unlink(lock_path_.c_str());  // while still holding the lock
  ::close(lock_fd_);
}

void OutputFolder::remove_earlier_outputs() const {
  auto remove = [](const fs::path& path) {
    std::error_code ec;
    fs::remove(path, ec);
    if (ec)
      throw OutputError(fmt::format("{}: cannot remove an earlier run's output: {}", path.string(),
                                    ec.message()));
  };
  // The summary first: a folder whose run then fails early is not left
  // with an earlier run's summary saying completed.
  for (const char* name : {"summary.json", "time_series.csv", "shapes.csv", "shapes.pvd",
                           "fibres.csv", "passage.csv", "sweep.csv", "hfcrit.json"})
    remove(folder_ / name);
  const fs::path shapes = folder_ / "shapes";
  std::error_code ec;
  if (!fs::is_directory(shapes, ec)) return;
  for (const fs::directory_entry& entry : fs::directory_iterator(shapes, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("shape_", 0) == 0 && entry.path().extension() == ".vtp") remove(entry.path());
  }
  if (fs::is_empty(shapes, ec)) fs::remove(shapes, ec);
}

void OutputFolder::abandon() {
  if (lock_fd_ < 0) return;
  ::unlink(lock_path_.c_str());
  ::close(lock_fd_);
  lock_fd_ = -1;
  std::error_code ec;
  if (created_ && fs::is_empty(folder_, ec)) fs::remove(folder_, ec);
}

TimeSeriesWriter::TimeSeriesWriter(const fs::path& path, const FibreModel& model,
                                   const std::vector<std::string>& extra_columns)
    : model_(model), file_(path) {
  columns_ = {"time_s"};
  for (const std::string& name : model.state_names()) columns_.push_back(name);
  for (const char* name : {"midpoint_deflection_m", "centroid_x_m", "centroid_y_m",
                           "orientation_rad", "elastic_energy_J"})
    columns_.emplace_back(name);
  for (const std::string& name : extra_columns) columns_.push_back(name);
  columns_.emplace_back("step_size_s");
  std::string header;
  for (const std::string& name : columns_) header += (header.empty() ? "" : ",") + name;
  file_.write_line(header);
  file_.flush();
}

void TimeSeriesWriter::mirror_into(NumericTable* table) {
  mirror_ = table;
  if (mirror_) mirror_->columns = columns_;
}

void TimeSeriesWriter::write(double t, const Eigen::VectorXd& q, double step_size,
                             const std::vector<double>& extra) {
  fmt::memory_buffer row;
  fmt::format_to(std::back_inserter(row), "{}", t);
  for (Eigen::Index i = 0; i < q.size(); ++i) fmt::format_to(std::back_inserter(row), ",{}", q(i));
  const Vec2 centroid = model_.centroid(q);
  fmt::format_to(std::back_inserter(row), ",{},{},{},{},{}", model_.midpoint_deflection(q),
                 centroid.x(), centroid.y(), model_.chord_angle(q), model_.elastic_energy(q));
  for (const double value : extra) fmt::format_to(std::back_inserter(row), ",{}", value);
  fmt::format_to(std::back_inserter(row), ",{}", step_size);
  file_.write_line(fmt::to_string(row));
  file_.flush();
  ++rows_;
  if (mirror_) {
    std::vector<double>& v = mirror_->values;
    v.push_back(t);
    v.insert(v.end(), q.data(), q.data() + q.size());
    v.insert(v.end(), {model_.midpoint_deflection(q), centroid.x(), centroid.y(),
                       model_.chord_angle(q), model_.elastic_energy(q)});
    v.insert(v.end(), extra.begin(), extra.end());
    v.push_back(step_size);
  }
}

ShapeWriter::ShapeWriter(const fs::path& folder, const FibreModel& model, int points)
    : model_(model), folder_(folder), table_(folder / "shapes.csv") {
  arc_lengths_ = Eigen::VectorXd::LinSpaced(points, -0.5 * model.length(), 0.5 * model.length());
  std::error_code ec;
  fs::create_directories(folder_ / "shapes", ec);
  if (ec)
    throw OutputError(
        fmt::format("{}: cannot create folder: {}", (folder_ / "shapes").string(), ec.message()));
  table_.write_line("time_s,point,s_m,x_m,y_m,deflection_m");
  table_.flush();
  write_collection();
}

void ShapeWriter::write(double t, const Eigen::VectorXd& q) {
  const Eigen::Index points = arc_lengths_.size();
  std::vector<Vec2> positions(points);
  std::vector<double> deflections(points);
  for (Eigen::Index k = 0; k < points; ++k) {
    positions[k] = model_.point(q, arc_lengths_(k));
    deflections[k] = model_.deflection(q, arc_lengths_(k));
    table_.write_line(fmt::format("{},{},{},{},{},{}", t, k, arc_lengths_(k), positions[k].x(),
                                  positions[k].y(), deflections[k]));
  }
  table_.flush();
  if (mirror_)
    for (Eigen::Index k = 0; k < points; ++k)
      mirror_->values.insert(mirror_->values.end(),
                             {t, static_cast<double>(k), arc_lengths_(k), positions[k].x(),
                              positions[k].y(), deflections[k]});

  const std::string name = fmt::format("shapes/shape_{:05d}.vtp", entries_.size());
  {
    LineFile vtp(folder_ / name);
    vtp.write_line(R"(<?xml version="1.0"?>)");
    vtp.write_line(R"(<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">)");
    vtp.write_line("  <PolyData>");
    vtp.write_line(fmt::format(R"(    <Piece NumberOfPoints="{}" NumberOfLines="1">)", points));
    vtp.write_line("      <PointData Scalars=\"deflection_m\">");
    std::string s_values, u_values, xyz;
    for (Eigen::Index k = 0; k < points; ++k) {
      s_values += fmt::format(" {}", arc_lengths_(k));
      u_values += fmt::format(" {}", deflections[k]);
      xyz += fmt::format(" {} {} 0", positions[k].x(), positions[k].y());
    }
    vtp.write_line(R"(        <DataArray type="Float64" Name="arc_length_m" format="ascii">)" +
                   s_values + "</DataArray>");
    vtp.write_line(R"(        <DataArray type="Float64" Name="deflection_m" format="ascii">)" +
                   u_values + "</DataArray>");
    vtp.write_line("      </PointData>");
    vtp.write_line("      <Points>");
    vtp.write_line(R"(        <DataArray type="Float64" NumberOfComponents="3" format="ascii">)" +
                   xyz + "</DataArray>");
    vtp.write_line("      </Points>");
    vtp.write_line("      <Lines>");
    std::string connectivity;
    for (Eigen::Index k = 0; k < points; ++k) connectivity += fmt::format(" {}", k);
    vtp.write_line(R"(        <DataArray type="Int64" Name="connectivity" format="ascii">)" +
                   connectivity + "</DataArray>");
    vtp.write_line(fmt::format(
        R"(        <DataArray type="Int64" Name="offsets" format="ascii"> {}</DataArray>)",
        points));
    vtp.write_line("      </Lines>");
    vtp.write_line("    </Piece>");
    vtp.write_line("  </PolyData>");
    vtp.write_line("</VTKFile>");
    vtp.flush();
  }
  entries_.emplace_back(t, name);
  if (entries_.size() <= 64 ||
      std::chrono::steady_clock::now() - last_listed_ > std::chrono::milliseconds(500))
    write_collection();
}

void ShapeWriter::mirror_into(NumericTable* table) {
  mirror_ = table;
  if (mirror_) mirror_->columns = {"time_s", "point", "s_m", "x_m", "y_m", "deflection_m"};
}

void ShapeWriter::write_collection() {
  if (listed_ == entries_.size() && listed_ > 0) return;
  replace_file_atomically(folder_ / "shapes.pvd", [this](const fs::path& temporary) {
    LineFile pvd(temporary);
    pvd.write_line(R"(<?xml version="1.0"?>)");
    pvd.write_line(R"(<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">)");
    pvd.write_line("  <Collection>");
    for (const auto& [time, file] : entries_)
      pvd.write_line(fmt::format(R"(    <DataSet timestep="{}" part="0" file="{}"/>)", time, file));
    pvd.write_line("  </Collection>");
    pvd.write_line("</VTKFile>");
    pvd.flush();
  });
  listed_ = entries_.size();
  last_listed_ = std::chrono::steady_clock::now();
}

void write_json_atomically(const fs::path& path, const nlohmann::ordered_json& json) {
  replace_file_atomically(path, [&json](const fs::path& temporary) {
    LineFile file(temporary);
    file.write_line(json.dump(2));
    file.flush();
  });
}

bool overwrite_json_in_place(const fs::path& path, const nlohmann::ordered_json& json) noexcept {
  try {
    LineFile file(path);  // truncates: frees the old blocks first
    file.write_line(json.dump(2));
    file.flush();
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace fibreflow
