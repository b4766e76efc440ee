// Uses the installed library as a project would: a case from TOML text, its
// trajectory run into a folder given on the command line. Prints the end
// state's orientation and the number of steps; exits 1 if the run did not
// complete or a rigid fibre in shear did not turn as Jeffery's orbit of an
// infinitely thin fibre says (tan(phi) = 1 / (G t) from phi = pi / 2).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/driver/simulation.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/version.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer OUTPUT_FOLDER\n");
    return 2;
  }
  const std::string text = R"([fibre]
length = 3.0e-3
diameter = 1.0e-5
bending_stiffness = 1.0e-11
modes = 0
[flow]
type = "simple-shear"
shear_rate = 100.0
[initial]
orientation_deg = 90.0
[integrator]
end_time = 0.01
relative_tolerance = 1e-9
absolute_tolerance = 1e-12
)";
  try {
    const fibreflow::CaseDescription c = fibreflow::read_case_text(text, "consumer.toml");
    const fibreflow::RunReport report = fibreflow::run_case(c, argv[1], {});
    const auto model = fibreflow::make_fibre_model(c);
    std::ifstream summary(std::filesystem::path(argv[1]) / "summary.json");
    std::printf("fibreflow %s: %s in %ld steps\n", fibreflow::version, report.status.c_str(),
                static_cast<long>(report.stats.accepted_steps));
    if (report.status != "completed" || !summary) return 1;
    // The rigid fibre's orientation at the end, from the last row of
    // time_series.csv (column phi_rad after t, X, Y).
    std::ifstream series(std::filesystem::path(argv[1]) / "time_series.csv");
    std::string line, last;
    while (std::getline(series, line))
      if (!line.empty()) last = line;
    double t = 0, x = 0, y = 0, phi = 0;
    if (std::sscanf(last.c_str(), "%lf,%lf,%lf,%lf", &t, &x, &y, &phi) != 4) return 1;
    // Slender-body drag turns a straight rigid fibre exactly so.
    const double expected = std::atan2(1.0, 100.0 * t);
    std::printf("t = %g s: phi = %.6f rad, Jeffery %.6f rad, length %g m\n", t, phi, expected,
                model->length());
    return std::abs(phi - expected) < 1e-6 ? 0 : 1;  // rtol 1e-9 on the state
  } catch (const fibreflow::Error& error) {
    std::fprintf(stderr, "consumer: %s\n", error.what());
    return 1;
  }
}
