// integrate() (integrator.hpp): the method's name, and the choice of the
// driver for its family (driver_common.hpp).
#include "fibreflow/integrate/integrator.hpp"
#include "fibreflow/base/errors.hpp"

#include <fmt/format.h>

#include <memory>
#include <stdexcept>

#include "integrate/driver_common.hpp"

namespace fibreflow {

std::string to_string(IntegrationMethod method) {
  switch (method) {
    case IntegrationMethod::cash_karp54:
      return "cash-karp54";
    case IntegrationMethod::dopri5:
      return "dopri5";
    case IntegrationMethod::rosenbrock4:
      return "rosenbrock4";
    case IntegrationMethod::rodas4:
      return "rodas4";
    case IntegrationMethod::ros4:
      return "ros4";
    case IntegrationMethod::cvode_bdf:
      return "cvode-bdf";
  }
  return "unknown";
}

IntegrationMethod integration_method_from_string(const std::string& name) {
  if (name == "cash-karp54") return IntegrationMethod::cash_karp54;
  if (name == "dopri5") return IntegrationMethod::dopri5;
  if (name == "rosenbrock4") return IntegrationMethod::rosenbrock4;
  if (name == "rodas4") return IntegrationMethod::rodas4;
  if (name == "ros4") return IntegrationMethod::ros4;
  if (name == "cvode-bdf") return IntegrationMethod::cvode_bdf;
  throw InputError(
      fmt::format("unknown integration method '{}' (expected rodas4, ros4, cvode-bdf, "
                  "rosenbrock4, cash-karp54 or dopri5)",
                  name));
}

namespace {

std::unique_ptr<detail::Driver> make_driver(const detail::Problem& problem) {
  switch (problem.settings.method) {
    case IntegrationMethod::cash_karp54:
    case IntegrationMethod::dopri5:
    case IntegrationMethod::rosenbrock4:
      return detail::make_odeint_driver(problem);
    case IntegrationMethod::rodas4:
    case IntegrationMethod::ros4:
      return detail::make_rosenbrock_driver(problem);
    case IntegrationMethod::cvode_bdf:
      return detail::make_cvode_driver(problem);
  }
  throw std::invalid_argument("integrate: unknown integration method");
}

}  // namespace

IntegrationStats integrate(OdeSystem& system, std::vector<double>& y, double t0,
                           const std::vector<double>& output_times,
                           const IntegratorSettings& settings, IntegrationObserver& observer,
                           IntegrationStats* so_far) {
  const std::unique_ptr<detail::Driver> driver =
      make_driver({system, y, t0, output_times, settings, observer});
  try {
    return driver->run();
  } catch (...) {
    if (so_far) *so_far = driver->statistics();
    throw;
  }
}

}  // namespace fibreflow
