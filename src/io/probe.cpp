#include "fibreflow/io/probe.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "fibreflow/base/csv.hpp"
#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/files.hpp"
#include "fibreflow/io/output.hpp"

namespace fibreflow {

namespace {

bool skipped(const std::string& line) {
  const std::size_t first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

}  // namespace

std::vector<ProbePoint> read_probe_points(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open the points file", file));
  std::string line;
  int number = 0;
  do {
    if (!std::getline(in, line))
      throw InputError(
          fmt::format("{}:{}: no header line (x, y and optionally t)", file, number + 1));
    ++number;
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  } while (skipped(line));
  const std::vector<std::string> header = split_csv_fields(line);
  const int header_line = number;
  auto column = [&](const std::string& name, bool required) {
    const auto at = std::find(header.begin(), header.end(), name);
    if (at == header.end()) {
      if (required)
        throw InputError(fmt::format("{}:{}: no column '{}' in the header (need x, y; t optional)",
                                     file, header_line, name));
      return -1;
    }
    if (std::find(at + 1, header.end(), name) != header.end())
      throw InputError(
          fmt::format("{}:{}: the column '{}' is named twice", file, header_line, name));
    return static_cast<int>(at - header.begin());
  };
  const int cx = column("x", true), cy = column("y", true), ct = column("t", false);
  std::vector<ProbePoint> points;
  while (std::getline(in, line)) {
    ++number;
    if (skipped(line)) continue;
    const std::vector<std::string> cells = split_csv_fields(line);
    if (cells.size() != header.size())
      throw InputError(fmt::format("{}:{}: {} fields, the header has {}", file, number,
                                   cells.size(), header.size()));
    auto value = [&](int c) {
      const std::string& text = cells[static_cast<std::size_t>(c)];
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      // Decimal only: strtod also reads hexadecimal (0x10 is 16).
      if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) ||
          text.find_first_of("xX") != std::string::npos)
        throw InputError(fmt::format("{}:{}: column '{}' is not a finite number: '{}'", file,
                                     number, header[static_cast<std::size_t>(c)], text));
      return v;
    };
    points.push_back({value(cx), value(cy), ct >= 0 ? value(ct) : 0.0});
  }
  if (points.empty()) throw InputError(fmt::format("{}: no points after the header", file));
  return points;
}

void write_probe(const FlowField& flow, const std::vector<ProbePoint>& points,
                 const std::filesystem::path& path) {
  replace_file_atomically(path, [&](const std::filesystem::path& temporary) {
    std::ofstream out(temporary, std::ios::binary);
    out << "x,y,t,u,v\n";
    for (std::size_t k = 0; k < points.size(); ++k) {
      const ProbePoint& p = points[k];
      const Vec2 u = flow.velocity({p.x, p.y}, p.t);
      if (!std::isfinite(u.x()) || !std::isfinite(u.y()))
        throw InputError(fmt::format(
            "point {} of the points file, ({:g}, {:g}) m at t = {:g} s: the flow's velocity there "
            "is not finite ({:g}, {:g}) m/s (a point too far out for the flow's formula?)",
            k + 1, p.x, p.y, p.t, u.x(), u.y()));
      out << format_number(p.x) << ',' << format_number(p.y) << ',' << format_number(p.t) << ','
          << format_number(u.x()) << ',' << format_number(u.y()) << '\n';
    }
    out.flush();
    if (!out) throw OutputError(fmt::format("{}: cannot write the probe", path.string()));
  });
}

}  // namespace fibreflow
