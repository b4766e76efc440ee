// fibreflow: command-line front end (docs/cli.md). Thin by design: parse the
// command line, call the library, map errors to exit statuses.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "fibreflow/case_file.hpp"
#include "fibreflow/errors.hpp"
#include "fibreflow/simulation.hpp"
#include "fibreflow/version.hpp"

namespace fs = std::filesystem;
using fibreflow::ExitStatus;

namespace {

int report_error(const fibreflow::Error& error) {
  fmt::print(stderr, "fibreflow: error: {}\n", error.what());
  return static_cast<int>(error.status());
}

int run_command(const std::string& case_path, std::string output, bool force, bool quiet) {
  const fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  if (output.empty()) output = fs::path(case_path).stem().string() + ".out";
  fibreflow::RunOptions options;
  options.overwrite = force;
  if (!quiet) {
    options.progress = [&description](double t, double fraction) {
      fmt::print(stderr, "fibreflow: t = {:.6g} s of {:.6g} s ({:.0f} %)\n", t,
                 description.end_time, 100.0 * fraction);
    };
  }
  const fibreflow::RunReport report = fibreflow::run_case(description, output, options);
  if (!quiet)
    fmt::print(
        "fibreflow: {} '{}' with {}: {} steps ({} rejected), {} right-hand sides, "
        "{:.3g} s; output in {}\n",
        report.status, description.name, fibreflow::to_string(description.integrator.method),
        report.stats.accepted_steps, report.stats.rejected_steps, report.stats.rhs_evaluations,
        report.wall_time, output);
  return 0;
}

int check_command(const std::string& case_path) {
  const fibreflow::CaseDescription description = fibreflow::read_case_file(case_path);
  fmt::print("{}\n", description.echo.dump(2));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fibreflow: a curled flexible fibre in 2-D viscous flow"};
  app.set_version_flag("--version", std::string("fibreflow ") + fibreflow::version);
  app.require_subcommand(1);

  std::string case_path;
  std::string output;
  bool force = false;
  bool quiet = false;
  CLI::App* run = app.add_subcommand("run", "Run a case file and write its outputs");
  run->add_option("case", case_path, "Case file (TOML), see docs/case-file.md")->required();
  run->add_option("-o,--output", output, "Output folder (default: <case name>.out)");
  run->add_flag("-f,--force", force, "Write into an existing, non-empty output folder");
  run->add_flag("-q,--quiet", quiet, "No progress or closing report");

  CLI::App* check = app.add_subcommand("check", "Validate a case file and print it resolved");
  check->add_option("case", case_path, "Case file (TOML)")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int status = app.exit(error);
    return status == 0 ? 0 : static_cast<int>(ExitStatus::usage);
  }

  try {
    if (*run) return run_command(case_path, output, force, quiet);
    if (*check) return check_command(case_path);
  } catch (const fibreflow::Error& error) {
    return report_error(error);
  } catch (const std::exception& error) {
    fmt::print(stderr, "fibreflow: internal error: {}\n", error.what());
    return static_cast<int>(ExitStatus::internal_error);
  }
  return static_cast<int>(ExitStatus::usage);
}
