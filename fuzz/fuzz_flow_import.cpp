// libFuzzer target: the flow-field importers (fuzz/README.md).
//
// One target for both readers: they share the harness (input -> file ->
// NodalField -> GriddedFlowField -> samples) and the downstream checks. The
// first input byte selects the reader and its options, the rest is the file:
//   bit 0: 0 = read_vtk_legacy, 1 = read_csv_field
//   bit 1: (VTK) vector_name "velocity" instead of "" (first VECTORS)
//   bit 2: (VTK) mask_name "mask" instead of "solid"
// so the seeds start with '0' (VTK defaults) or '1' (CSV).
//
// The readers take a path: the bytes go to a memfd (fuzz_support.hpp).
// Only fibreflow::InputError may come out; anything else is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fuzz_support.hpp"

namespace {

void exercise(fibreflow::NodalField field) {
  using fibreflow::Vec2;
  const double x0 = field.x.empty() ? 0.0 : field.x.front();
  const double x1 = field.x.empty() ? 1.0 : field.x.back();
  const double y0 = field.y.empty() ? 0.0 : field.y.front();
  const double y1 = field.y.empty() ? 1.0 : field.y.back();
  const fibreflow::GriddedFlowField flow(std::move(field), "fuzzed field");  // may throw InputError
  const Vec2 points[] = {
      {0.5 * x0 + 0.5 * x1, 0.5 * y0 + 0.5 * y1},  // centre
      {x0, y0},
      {x1, y1},
      {x0, y1},
      {x1, y0},                                    // corners (last cell edges)
      {0.3 * x0 + 0.7 * x1, 0.9 * y0 + 0.1 * y1},  // somewhere inside
      {x1 + 1.0, y0},
      {x0, y0 - 1.0},  // outside
  };
  for (const Vec2& p : points) {
    const Vec2 u = flow.velocity(p, 0.0);
    const fibreflow::FlowSample s = flow.sample(p, 0.0);
    const bool inside = flow.contains(p);
    (void)flow.in_fluid(p);
    if (!inside && (u != Vec2::Zero() || s.velocity != Vec2::Zero())) {
      std::fprintf(stderr, "fuzz_flow_import: nonzero velocity outside the grid\n");
      std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzzing::install_warning_sink("fuzz_flow_import");
  if (size < 1) return 0;
  static fuzzing::InputFile file("fibreflow-fuzz-flow");
  const std::uint8_t selector = data[0];
  const std::string& path = file.write(data + 1, size - 1);
  try {
    if (selector & 1) {
      exercise(fibreflow::read_csv_field(path));
    } else {
      const std::string vector_name = (selector & 2) ? "velocity" : "";
      const std::string mask_name = (selector & 4) ? "mask" : "solid";
      exercise(fibreflow::read_vtk_legacy(path, vector_name, mask_name));
    }
  } catch (const fibreflow::InputError&) {
    // Rejected with a message: the expected outcome for bad input.
  }
  return 0;
}
