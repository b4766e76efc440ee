// A case's flow sampled at given points and times (`fibreflow probe`,
// docs/cli.md#probe): to compare a built-in, computed or imported field
// with another code's, or to look at a pulse's phases.
#pragma once

#include <filesystem>
#include <vector>

#include "fibreflow/flow/flow.hpp"

namespace fibreflow {

struct ProbePoint {
  double x = 0.0, y = 0.0;  // m
  double t = 0.0;           // s
};

/// Reads a CSV file with a header naming columns x and y (m) and
/// optionally t (s; 0 without it), one point a row; comment (#) and blank
/// lines skipped. Throws InputError with the file and line for a missing
/// column, a field that is not a finite number, a row of the wrong width,
/// or no points.
std::vector<ProbePoint> read_probe_points(const std::filesystem::path& path);

/// The flow's velocity at each point: CSV columns x, y, t, u, v (m, s,
/// m/s), the values to round-trip precision, written atomically (a reader
/// never sees part of it). Throws OutputError when it cannot be written.
void write_probe(const FlowField& flow, const std::vector<ProbePoint>& points,
                 const std::filesystem::path& path);

}  // namespace fibreflow
