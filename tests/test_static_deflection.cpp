// Static deflection in the validation flow (docs/model.md 7.1, thesis 7.1.1).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "test_support.hpp"

namespace fibreflow {
namespace {

using testing::make_model;
using testing::simulate;
using testing::uniform_times;
using testing::validation_length;
using testing::validation_peak_load;
using testing::validation_stiffness;

constexpr double pi = std::numbers::pi;
const double exact_deflection =
    7.0 * validation_peak_load * std::pow(validation_length, 4) / (1920.0 * validation_stiffness);
const double one_mode_deflection = 2.0 * (8.0 - 2.0 * pi) * validation_peak_load *
                                   std::pow(validation_length, 4) /
                                   (std::pow(pi, 6) * validation_stiffness);

// A straight fibre along y, midpoint at the origin, in U = (U*(4|y|/L - 1), 0).
// Relaxed for 20 ms (100 relaxation times of the first mode): the end state
// is static to far below the tolerances used here.
Eigen::VectorXd static_state(int modes, double curvature = 0.0, double length = validation_length,
                             QuadratureSpec quadrature = {0, 2}) {
  auto model = make_model(length, curvature, modes, quadrature);
  const double peak_velocity = validation_peak_load / model->resistance().normal;
  auto flow = std::make_shared<ValidationFlow>(peak_velocity, 0.0, length);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model->dof());
  q0(2) = pi / 2;
  IntegratorSettings settings;
  settings.relative_tolerance = 1e-10;
  settings.absolute_tolerance = 1e-13;
  return simulate(model, flow, q0, uniform_times(0.0, 0.02, 1), settings).states.back();
}

double midpoint_deflection(int modes) {
  auto model = make_model(validation_length, 0.0, modes);
  return std::abs(model->midpoint_deflection(static_state(modes)));
}

TEST(StaticDeflection, ClosedFormNumbersAreTheSpecifiedOnes) {
  // docs/model.md quotes 0.2835 mm and 0.2777 mm: guards the constants above.
  EXPECT_NEAR(exact_deflection, 0.2835e-3, 0.00005e-3);
  EXPECT_NEAR(one_mode_deflection, 0.2777e-3, 0.00005e-3);
}

TEST(StaticDeflection, OneModeEqualsItsClosedForm) {
  // One mode is a Galerkin projection whose closed form is exact up to the
  // quadrature (exact for this piecewise-linear load to ~1e-12) and the
  // integrator's residual transient (tolerance 1e-10): 1e-6 relative.
  EXPECT_NEAR(midpoint_deflection(1) / one_mode_deflection, 1.0, 1e-6);
}

TEST(StaticDeflection, ThreeModesWithinHalfPercentOfBeamTheory) {
  // The sine series converges like i^-5 in the loaded odd modes; m = 3
  // misses the exact beam deflection by about 0.03 %: well inside 0.5 %.
  EXPECT_NEAR(midpoint_deflection(3) / exact_deflection, 1.0, 5e-3);
}

TEST(StaticDeflection, EvenModesAreNotLoaded) {
  // The load is symmetric about the midpoint, so even modes stay at zero and
  // m = 2k and m = 2k - 1 give the same curve (thesis 7.1.3).
  const Eigen::VectorXd q1 = static_state(1);
  const Eigen::VectorXd q2 = static_state(2);
  const Eigen::VectorXd q3 = static_state(3);
  const Eigen::VectorXd q4 = static_state(4);
  EXPECT_NEAR(q2(4), 0.0, 1e-12 * exact_deflection);
  EXPECT_NEAR(q4(4), 0.0, 1e-12 * exact_deflection);
  EXPECT_NEAR(q4(6), 0.0, 1e-12 * exact_deflection);
  EXPECT_NEAR(q1(3) / q2(3), 1.0, 1e-9);
  EXPECT_NEAR(q3(3) / q4(3), 1.0, 1e-9);
  EXPECT_NEAR(q3(5) / q4(5), 1.0, 1e-9);
}

TEST(StaticDeflection, ZeroNetForceAndTorqueLeaveTheCentroidInPlace) {
  // With zero net force the length-weighted centroid cannot move; the
  // undeflected-arc midpoint X shifts by minus the mean deflection instead.
  auto model = make_model(validation_length, 0.0, 3);
  const Eigen::VectorXd q = static_state(3);
  const Vec2 centroid = model->centroid(q);
  EXPECT_NEAR(centroid.x(), 0.0, 1e-9 * validation_length);
  EXPECT_NEAR(centroid.y(), 0.0, 1e-9 * validation_length);
  EXPECT_NEAR(q(2), pi / 2, 1e-9);
}

TEST(StaticDeflection, ConvergesInModesTowardBeamTheory) {
  // The odd-mode truncation error alternates in sign; its size falls with m.
  double previous_error = 1.0;
  for (int modes : {1, 3, 5, 7, 9}) {
    const double error = std::abs(midpoint_deflection(modes) / exact_deflection - 1.0);
    EXPECT_LT(error, previous_error) << "m = " << modes;
    previous_error = error;
  }
  EXPECT_LT(previous_error, 1e-4);
}

}  // namespace
}  // namespace fibreflow
