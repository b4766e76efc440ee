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

/// Short rigid fibres (L = 40 and 20 um, 2 um thick) carried from `start`
/// (their centroid) for one `period` of a pulsating `flow`: each one's
/// centroid displacement against the tracer path dx/dt = U(x, t) from the
/// same point (RK4, 4000 steps), relative to the tracer's displacement,
/// and that displacement (m). A rigid rod's centroid moves at the mean of
/// U over its length, U + O(L^2 grad^2 U).
struct TracerCheck {
  std::vector<double> differences;  // at L = 40 um, 20 um
  double tracer_move = 0.0;
};
inline TracerCheck tracer_like_fibres(const FlowPtr& flow, const Eigen::Vector2d& start,
                                      double period) {
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-9;
  settings.absolute_tolerance = 1e-11;
  Eigen::Vector2d x = start;
  const int steps = 4000;
  const double h = period / steps;
  for (int k = 0; k < steps; ++k) {
    const double t = k * h;
    const Eigen::Vector2d k1 = flow->velocity(x, t);
    const Eigen::Vector2d k2 = flow->velocity(x + 0.5 * h * k1, t + 0.5 * h);
    const Eigen::Vector2d k3 = flow->velocity(x + 0.5 * h * k2, t + 0.5 * h);
    const Eigen::Vector2d k4 = flow->velocity(x + h * k3, t + h);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  TracerCheck check;
  const Eigen::Vector2d tracer_move = x - start;
  check.tracer_move = tracer_move.norm();
  for (const double L : {40e-6, 20e-6}) {
    const double d = 2e-6;
    const auto model = std::make_shared<ModalArcModel>(
        FibreProperties{CircularArc(L, 0.0), d, 1e-12, 0}, cox_coefficients(1e-3, L, d),
        ModalArcModel::default_quadrature(0));
    const Eigen::VectorXd q0 = model->rest_state({start.x(), start.y(), 0.0});
    const Trajectory fibre = simulate(model, flow, q0, {period}, settings);
    const Eigen::Vector2d fibre_move = model->centroid(fibre.states.back()) - start;
    check.differences.push_back((fibre_move - tracer_move).norm() / check.tracer_move);
  }
  return check;
}

}  // namespace fibreflow::testing
