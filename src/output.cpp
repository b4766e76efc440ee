#include "fibreflow/output.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "fibreflow/errors.hpp"

namespace fibreflow {
namespace fs = std::filesystem;

std::string format_number(double value) {
  return fmt::format("{}", value);
}

LineFile::LineFile(const fs::path& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_)
    throw OutputError(
        fmt::format("{}: cannot open for writing: {}", path.string(), std::strerror(errno)));
}

LineFile::~LineFile() {
  if (file_) std::fclose(file_);
}

void LineFile::write_line(const std::string& line) {
  // One fwrite per whole line: a reader never sees half a row once flushed.
  std::string buffer = line;
  buffer.push_back('\n');
  if (std::fwrite(buffer.data(), 1, buffer.size(), file_) != buffer.size())
    throw OutputError(fmt::format("{}: write failed: {}", path_.string(), std::strerror(errno)));
}

void LineFile::flush() {
  if (std::fflush(file_) != 0)
    throw OutputError(fmt::format("{}: flush failed: {}", path_.string(), std::strerror(errno)));
}

TimeSeriesWriter::TimeSeriesWriter(const fs::path& path, const FibreModel& model)
    : model_(model), file_(path) {
  std::string header = "time_s,X_m,Y_m,phi_rad";
  for (int i = 1; i <= model.modes(); ++i) header += fmt::format(",eta_{}_m", i);
  header +=
      ",midpoint_deflection_m,centroid_x_m,centroid_y_m,orientation_rad,elastic_energy_J,"
      "step_size_s";
  file_.write_line(header);
  file_.flush();
}

void TimeSeriesWriter::write(double t, const Eigen::VectorXd& q, double step_size) {
  fmt::memory_buffer row;
  fmt::format_to(std::back_inserter(row), "{}", t);
  for (Eigen::Index i = 0; i < q.size(); ++i) fmt::format_to(std::back_inserter(row), ",{}", q(i));
  const Vec2 centroid = model_.centroid(q);
  fmt::format_to(std::back_inserter(row), ",{},{},{},{},{},{}", model_.midpoint_deflection(q),
                 centroid.x(), centroid.y(), model_.chord_angle(q), model_.elastic_energy(q),
                 step_size);
  file_.write_line(fmt::to_string(row));
  file_.flush();
  ++rows_;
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
  write_collection();
}

void ShapeWriter::write_collection() const {
  const fs::path final_path = folder_ / "shapes.pvd";
  const fs::path temporary = folder_ / "shapes.pvd.tmp";
  {
    LineFile pvd(temporary);
    pvd.write_line(R"(<?xml version="1.0"?>)");
    pvd.write_line(R"(<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">)");
    pvd.write_line("  <Collection>");
    for (const auto& [time, file] : entries_)
      pvd.write_line(fmt::format(R"(    <DataSet timestep="{}" part="0" file="{}"/>)", time, file));
    pvd.write_line("  </Collection>");
    pvd.write_line("</VTKFile>");
    pvd.flush();
  }
  std::error_code ec;
  fs::rename(temporary, final_path, ec);
  if (ec)
    throw OutputError(fmt::format("{}: cannot replace: {}", final_path.string(), ec.message()));
}

void write_json_atomically(const fs::path& path, const nlohmann::ordered_json& json) {
  const fs::path temporary = path.string() + ".tmp";
  {
    LineFile file(temporary);
    file.write_line(json.dump(2));
    file.flush();
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) throw OutputError(fmt::format("{}: cannot replace: {}", path.string(), ec.message()));
}

}  // namespace fibreflow
