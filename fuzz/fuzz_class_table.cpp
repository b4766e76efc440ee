// libFuzzer target: a population's measured class table (fuzz/README.md).
//
// The input is the CSV a fibre analyser exports (lower_<unit>, upper_<unit>,
// count or weight), written to a memfd (fuzz_support.hpp) and read by
// read_class_table as a length table, as [population.length] with
// distribution = "table" reads it. Only fibreflow::InputError may come out. A table that is read
// must keep its promises: classes sorted, non-overlapping, of non-negative lengths, weights finite
// in [0, 1] with a largest of 1, and every draw inside the table's range.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/random.hpp"
#include "fibreflow/screen/population.hpp"
#include "fuzz_support.hpp"

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_class_table: invariant broken: %s\n", what);
  std::abort();
}

void check(const fibreflow::Distribution& d) {
  if (d.kind != fibreflow::Distribution::Kind::table) broken("a table distribution");
  if (d.lower.empty() || d.lower.size() != d.upper.size() || d.lower.size() != d.weight.size())
    broken("one lower, upper and weight per class");
  double largest = 0.0;
  for (std::size_t k = 0; k < d.lower.size(); ++k) {
    if (!(d.lower[k] >= 0.0) || !(d.upper[k] > d.lower[k]) || !std::isfinite(d.upper[k]))
      broken("0 <= lower < upper, finite");
    if (k > 0 && d.lower[k] < d.upper[k - 1] - 1e-12 * std::abs(d.lower[k]))
      broken("classes sorted and not overlapping");
    if (!(d.weight[k] >= 0.0 && d.weight[k] <= 1.0)) broken("weights in [0, 1]");
    largest = std::max(largest, d.weight[k]);
  }
  if (largest != 1.0) broken("the largest weight is 1");
  if (d.min != d.lower.front() || d.max != d.upper.back()) broken("the range is the table's");
  for (std::uint64_t index = 0; index < 8; ++index) {
    const double v = d.sample(fibreflow::CounterRandom(7, index), 0);
    if (!(v >= d.min && v <= d.max)) broken("a draw inside the table's range");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzzing::install_warning_sink("fuzz_class_table");
  static fuzzing::InputFile file("fibreflow-fuzz-classes");
  const std::string& path = file.write(data, size);
  try {
    check(fibreflow::read_class_table(path, true));
  } catch (const fibreflow::InputError&) {
    // Rejected with a message: the expected outcome for bad input.
  }
  return 0;
}
