// libFuzzer target: the case-file reader (fuzz/README.md).
//
// read_case_text must either return a validated CaseDescription or throw
// fibreflow::InputError. Anything else -- another exception (it escapes and
// aborts), a crash, a hang, a leak or a sanitizer report -- is a bug. The
// reader never reads or solves a flow (slot-channel and gridded cases only
// record paths), so no flow solve happens here; the only file read is a
// population's class table, which must be a regular file under 16 MiB.
#include <toml++/toml.h>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/sweep.hpp"
#include "fuzz_support.hpp"

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_case_file: invariant broken: %s\n", what);
  std::abort();
}

// The echo serialises: the command line prints it with dump(2) and the run
// summary holds it, and nlohmann throws type_error on invalid UTF-8. An
// echo holds only the case text's strings and the reader's own ASCII, so an
// ASCII input cannot break it; only other inputs pay for the dump.
bool serialises(const nlohmann::ordered_json& echo, const std::string& input) {
  const bool ascii = std::all_of(input.begin(), input.end(),
                                 [](char ch) { return static_cast<unsigned char>(ch) < 0x80; });
  return ascii || !echo.dump(2).empty();
}

// Promises of a validated case that the rest of the program relies on.
void check(const fibreflow::CaseDescription& c) {
  if (!(c.end_time > c.start_time)) broken("end_time > start_time");
  if (c.initial.modal_amplitudes.size() != static_cast<std::size_t>(c.fibre.modes()))
    broken("one modal amplitude per mode");
  for (const auto* times : {&c.output.times, &c.output.shape_times}) {
    if (times->empty()) broken("output times not empty");
    for (std::size_t k = 1; k < times->size(); ++k)
      if (!((*times)[k] > (*times)[k - 1])) broken("output times strictly increasing");
    if (times->front() < c.start_time || times->back() > c.end_time)
      broken("output times within [start_time, end_time]");
  }
  if (const fibreflow::ModalFibreSpec* modal = c.fibre.modal())
    if (modal->quadrature.points % modal->quadrature.panels != 0)
      broken("quadrature points a multiple of panels");
  if (!serialises(c.echo, c.text)) broken("echo serialises");
}

// The points of a sweep (the product of its value arrays' lengths; 0 when
// [sweep.values] is not a table of arrays). check_sweep reads every point's
// case, so a sweep of 10^4 points costs 10^4 case reads: the harness checks
// sweeps of up to 4 points (two values of two parameters), whose points go
// through the same code.
long sweep_points(const std::string& text) {
  toml::table parsed;
  try {
    parsed = toml::parse(text);  // the case was read: this parse succeeds
  } catch (const toml::parse_error&) {
    return 0;
  }
  const toml::table* values = parsed["sweep"]["values"].as_table();
  if (!values) return 0;
  long points = 1;
  auto count = [&](const toml::node& node) {
    const toml::array* array = node.as_array();
    points *= array ? std::max<long>(1, static_cast<long>(array->size())) : 1;
    points = std::min(points, 1000000L);
  };
  for (const auto& [key, node] : *values) {
    if (const toml::table* inner = node.as_table()) {
      for (const auto& [inner_key, value] : *inner) count(value);
    } else {
      count(node);
    }
  }
  return points;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzzing::install_warning_sink("fuzz_case_file");
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const fibreflow::CaseDescription c = fibreflow::read_case_text(text, "fuzz/case.toml");
    check(c);
    // The tables read by their own commands, on the same text.
    if (c.has_population) {
      const fibreflow::PopulationSpec spec = fibreflow::read_population_spec(c);
      if (spec.count < 1) broken("a population of at least one fibre");
      // (It may hold what the class table file says, so it is always dumped.)
      if (spec.echo.dump(2).empty()) broken("population echo serialises");
    }
    if (c.has_sweep && sweep_points(text) <= 4 && fibreflow::check_sweep(c) < 1)
      broken("a sweep of at least one point");
  } catch (const fibreflow::InputError&) {
    // Rejected with a message: the expected outcome for bad input.
  }
  return 0;
}
