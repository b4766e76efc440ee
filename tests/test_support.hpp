// Helpers shared by the physics tests: building models and running them.
#pragma once

#include <memory>
#include <vector>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow::testing {

/// The thesis's validation fibre (docs/model.md 7.1): L = 3 mm, EI = 1e-11 N m^2,
/// d = 30 um, Cox coefficients in water. A QuadratureSpec with points <= 0
/// selects the default rule.
inline constexpr double validation_length = 3.0e-3;
inline constexpr double validation_stiffness = 1.0e-11;
inline constexpr double validation_diameter = 3.0e-5;
inline constexpr double validation_peak_load = 9.6e-3;  // F_max = k_n U*, N/m

inline std::shared_ptr<ModalArcModel> make_model(double length, double curvature, int modes,
                                                 QuadratureSpec quadrature = {},
                                                 double stiffness = validation_stiffness) {
  FibreProperties properties{CircularArc(length, curvature), validation_diameter, stiffness, modes};
  const auto resistance = cox_coefficients(1.0e-3, length, validation_diameter);
  if (quadrature.points <= 0) quadrature = ModalArcModel::default_quadrature(modes);
  return std::make_shared<ModalArcModel>(properties, resistance, quadrature);
}

/// The rod model of the same fibre (Cox coefficients in water unless given).
inline std::shared_ptr<RodModel> make_rod(double length, double curvature, int segments,
                                          double stiffness = validation_stiffness,
                                          ResistanceCoefficients resistance = {},
                                          std::vector<RestShapeSpec::Kink> kinks = {}) {
  RodProperties properties;
  properties.rest_shape.length = length;
  properties.rest_shape.curvature = curvature;
  properties.rest_shape.kinks = std::move(kinks);
  properties.diameter = validation_diameter;
  properties.bending_stiffness = stiffness;
  properties.segments = segments;
  if (resistance.normal == 0.0) resistance = cox_coefficients(1.0e-3, length, validation_diameter);
  return std::make_shared<RodModel>(properties, resistance);
}

/// Records q at every output time.
class Recorder final : public IntegrationObserver {
 public:
  explicit Recorder(const FibreOdeSystem& system) : system_(system) {}
  void at_output(double t, const std::vector<double>& y, double) override {
    times.push_back(t);
    states.push_back(system_.to_physical(y));
  }
  std::vector<double> times;
  std::vector<Eigen::VectorXd> states;

 private:
  const FibreOdeSystem& system_;
};

struct Trajectory {
  std::vector<double> times;
  std::vector<Eigen::VectorXd> states;
  IntegrationStats stats;
};

inline std::vector<double> uniform_times(double t0, double t1, int intervals) {
  std::vector<double> times(intervals + 1);
  for (int k = 0; k <= intervals; ++k) times[k] = t0 + (t1 - t0) * k / intervals;
  times.back() = t1;
  return times;
}

inline Trajectory simulate(std::shared_ptr<const FibreModel> model, FlowPtr flow,
                           const Eigen::VectorXd& q0, const std::vector<double>& times,
                           IntegratorSettings settings = {}) {
  FibreDynamics dynamics(std::move(model), std::move(flow));
  FibreOdeSystem system(dynamics);
  std::vector<double> y = system.to_scaled(q0);
  Recorder recorder(system);
  Trajectory trajectory;
  trajectory.stats = integrate(system, y, 0.0, times, settings, recorder);
  trajectory.times = std::move(recorder.times);
  trajectory.states = std::move(recorder.states);
  return trajectory;
}

}  // namespace fibreflow::testing
