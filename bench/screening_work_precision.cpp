// Work against accuracy of a screening trial (docs/performance.md): the four
// thesis slot fibres (examples/slot/*.toml) under the screening rule (the
// deciding walls only, as populations and hfcrit run them), from three
// start heights, with rodas4, ros4 and cvode-bdf at a ladder of tolerances
// (rtol, atol = rtol / 10). A trial's error is the difference of its
// decision time from rodas4's at rtol 1e-11; a different outcome is
// flagged. Times are the best of 5 warm trials, set-up included. A
// second table gives, for each fibre and height, the cheapest run at
// least as accurate as rodas4 at the default tolerances.
//
//   screening_work_precision [EXAMPLES_SLOT_DIR]     prints two Markdown tables
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"

namespace {

using namespace fibreflow;

Scenario at_tolerance(const CaseDescription& base, const FlowPtr& flow, double height,
                      IntegrationMethod method, double rtol) {
  CaseDescription c = base;
  c.integrator.method = method;
  c.integrator.relative_tolerance = rtol;
  c.integrator.absolute_tolerance = 0.1 * rtol;
  return make_scenario(c, flow).with_start_height(height);
}

struct Run {
  std::string fibre;
  double height;
  IntegrationMethod method;
  double rtol;
  long steps, rhs;
  double ms;
  double error;  // infinite for another outcome than the reference's
};

// The best wall time of `repeats` trials (ms), and the last trial.
double best_ms(const Scenario& scenario, int repeats, TrialResult& result) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    result = run_screening_trial(scenario);
    best = std::min(
        best, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                  .count());
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) try {
  const std::filesystem::path folder = argc > 1 ? argv[1] : "examples/slot";
  fmt::print(
      "| fibre | H_f (mm) | method | rtol | steps | RHS | ms | decision time error (s) |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  std::vector<Run> runs;
  for (const char* name : {"kraft_straight", "nylon_straight", "kraft_arc30", "nylon_arc30"}) {
    const CaseDescription c = read_case_file(folder / (std::string(name) + ".toml"));
    const FlowPtr flow = make_scenario(c).flow();  // read from its cache once
    for (const double height : {0.3e-3, 0.6e-3, 1.0e-3}) {
      TrialResult reference;
      best_ms(at_tolerance(c, flow, height, IntegrationMethod::rodas4, 1e-11), 1, reference);
      for (const IntegrationMethod method :
           {IntegrationMethod::rodas4, IntegrationMethod::ros4, IntegrationMethod::cvode_bdf}) {
        for (const double rtol : {1e-5, 1e-6, 1e-7, 1e-8}) {
          TrialResult trial;
          const double ms = best_ms(at_tolerance(c, flow, height, method, rtol), 5, trial);
          const bool same = trial.outcome == reference.outcome;
          runs.push_back({name, height, method, rtol, trial.accepted_steps, trial.rhs_evaluations,
                          ms,
                          same ? std::abs(trial.time - reference.time)
                               : std::numeric_limits<double>::infinity()});
          const std::string error =
              same ? fmt::format("{:.1e}", std::abs(trial.time - reference.time))
                   : fmt::format("outcome {} (reference {})", to_string(trial.outcome),
                                 to_string(reference.outcome));
          fmt::print("| {} | {:.1f} | {} | {:.0e} | {} | {} | {:.3f} | {} |\n", name, 1e3 * height,
                     to_string(method), rtol, trial.accepted_steps, trial.rhs_evaluations, ms,
                     error);
        }
      }
    }
  }
  fmt::print(
      "\n| fibre | H_f (mm) | rodas4 at (1e-6, 1e-7): steps, ms, error (s) | "
      "cheapest run as accurate: method, rtol, steps, ms, error (s) | time ratio |\n"
      "| --- | --- | --- | --- | --- |\n");
  for (const Run& base : runs) {
    if (base.method != IntegrationMethod::rodas4 || base.rtol != default_relative_tolerance)
      continue;
    const Run* best = &base;
    for (const Run& run : runs)
      if (run.fibre == base.fibre && run.height == base.height && run.error <= base.error &&
          run.ms < best->ms)
        best = &run;
    fmt::print("| {} | {:.1f} | {}, {:.3f}, {:.1e} | {}, {:.0e}, {}, {:.3f}, {:.1e} | {:.2f} |\n",
               base.fibre, 1e3 * base.height, base.steps, base.ms, base.error,
               to_string(best->method), best->rtol, best->steps, best->ms, best->error,
               best->ms / base.ms);
  }
  return 0;
} catch (const std::exception& error) {
  fmt::print(stderr, "screening_work_precision: {}\n", error.what());
  return 1;
}
