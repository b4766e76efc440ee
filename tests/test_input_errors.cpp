// The constructors a case or a library user reaches with unusable values
// throw the project's InputError (exit status 2 in the command, InputError
// in Python), naming what is wrong; never a std::exception the command
// would report as an internal error (exit 70).
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/quadrature.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/fibre/rod_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "fibreflow/flow/stokes_ns_solver.hpp"
#include "fibreflow/geometry/rest_shape.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow {
namespace {

// Throws InputError whose message contains `word`.
void expect_input_error(const std::function<void()>& make, const std::string& word) {
  try {
    make();
    ADD_FAILURE() << "accepted; expected an InputError naming '" << word << "'";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(word), std::string::npos) << error.what();
    EXPECT_EQ(error.status(), ExitStatus::input_error);
  }
}

TEST(InputErrors, ModelConstructorsThrowInputErrorNamingTheValue) {
  const auto water = cox_coefficients(1e-3, 3e-3, 3e-5);
  expect_input_error([] { CircularArc(3e-3, 2000.0); }, "kappa L");
  expect_input_error([] { CircularArc(-1.0, 0.0); }, "length");
  expect_input_error([] { cox_coefficients(1e-3, 3e-3, 1e-2); }, "slender");
  expect_input_error(
      [&] {
        ModalArcModel({CircularArc(3e-3, 100.0), 3e-5, 1e-11, -1}, water,
                      ModalArcModel::default_quadrature(3));
      },
      "modes");
  expect_input_error(
      [&] {
        ModalArcModel({CircularArc(3e-3, 100.0), 3e-5, 1e-11, 6}, water, {5, 2});
      },
      "quadrature points");
  expect_input_error(
      [&] {
        ModalArcModel({CircularArc(3e-3, 100.0), 3e-5, -1e-11, 3}, water, {32, 2});
      },
      "bending stiffness");
  RodProperties rod;
  rod.rest_shape.length = 3e-3;
  rod.diameter = 3e-5;
  rod.bending_stiffness = 1e-11;
  rod.segments = 7;
  expect_input_error([&] { RodModel(rod, water); }, "even number of segments");
  RestShapeSpec spec;
  spec.length = 3e-3;
  spec.kinks = {{2e-3, 0.5}};
  expect_input_error([&] { segment_rest_angles(spec, 16); }, "kink");
}

TEST(InputErrors, FlowsSolversAndIntegratorSettingsThrowInputError) {
  expect_input_error([] { PoiseuilleChannelFlow(1.0, 0.0, 0.0); }, "half height");
  expect_input_error([] { graded_edges(1.0, 0.0, 0.1, 0.1, 1.2, true, true); }, "graded_edges");
  expect_input_error([] { gauss_legendre(0, 0.0, 1.0); }, "node");
  expect_input_error([] { integration_method_from_string("euler"); }, "euler");
}

}  // namespace
}  // namespace fibreflow
