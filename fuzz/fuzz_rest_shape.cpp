// libFuzzer target: a traced rest shape (fuzz/README.md).
//
// The input is a rest_shape_file (x,y columns, any unit, scaled to the
// fibre's length), written to a memfd (fuzz_support.hpp). A fixed, valid rod
// case is read once; each input is read as its polyline, resampled to the
// rod's segments and checked (turn per joint, no self-crossing) as
// read_case_text does, and the rod model built from it. Only
// fibreflow::InputError (and the resampling's std::invalid_argument, which
// the case reader turns into one) may come out.
// A shape that is read must keep its promises: the rod's length, a finite
// initial state, and no elastic energy in its rest state.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/geometry/rest_shape.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fuzz_support.hpp"

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_rest_shape: invariant broken: %s\n", what);
  std::abort();
}

std::string case_text(const std::string& shape_path) {
  return R"([fibre]
model = "rod"
segments = 16
length = 3.0e-3
diameter = 3.0e-5
bending_stiffness = 1.0e-11
rest_shape_file = ")" +
         shape_path + R"("

[flow]
type = "simple-shear"
shear_rate = 100.0

[integrator]
end_time = 0.01
)";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzzing::install_warning_sink("fuzz_rest_shape");
  static fuzzing::InputFile file("fibreflow-fuzz-shape");
  // The case, read once from a valid seed shape; each input replaces its
  // polyline and goes through what read_case_text does with a traced file.
  static fibreflow::CaseDescription c = [] {
    const char seed[] = "x,y\n0,0\n1,0.2\n2,0\n";
    file.write(reinterpret_cast<const std::uint8_t*>(seed), sizeof seed - 1);
    return fibreflow::read_case_text(case_text(file.path()), "fuzz/case.toml");
  }();
  file.write(data, size);
  try {
    fibreflow::RodFibreSpec& rod = *c.fibre.rod();
    rod.rest_shape.polyline = fibreflow::read_rest_polyline(file.path());
    try {
      (void)fibreflow::segment_rest_angles(rod.rest_shape, rod.segments);
    } catch (const std::invalid_argument&) {
      return 0;  // read_case_text reports these as InputError on rest_shape_file
    }
    const auto model = fibreflow::make_fibre_model(c);
    const Eigen::VectorXd q = fibreflow::initial_state(c, *model);
    if (!q.allFinite()) broken("a finite initial state");
    if (std::abs(model->length() - c.fibre.length) > 1e-9 * c.fibre.length)
      broken("the rod has the fibre's length");
    // At rest the rod stores no elastic energy (scale EI / L).
    const double scale = c.fibre.bending_stiffness / c.fibre.length;
    if (!(std::abs(model->elastic_energy(model->rest_state(Eigen::Vector3d::Zero()))) <=
          1e-9 * scale))
      broken("no elastic energy at rest");
  } catch (const fibreflow::InputError&) {
    // Rejected with a message: the expected outcome for bad input.
  }
  return 0;
}
