// Interface contracts (include/fibreflow/base/contracts.hpp): with the
// checks on (the ci, asan and dev presets), a workspace used out of order,
// with a state of the wrong size or with aliased arguments aborts naming
// the broken contract; with them off the tests are skipped (the calls
// would be undefined behaviour, which is what the checks catch).
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "fibreflow/base/contracts.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/flow/analytic_flows.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

std::vector<std::shared_ptr<FibreModel>> both_models() {
  const FibreProperties properties{CircularArc(3e-3, 100.0), 3e-5, 1e-11, 3};
  return {std::make_shared<ModalArcModel>(properties, cox_coefficients(1e-3, 3e-3, 3e-5),
                                          ModalArcModel::default_quadrature(3)),
          testing::make_rod(3e-3, 100.0, 8)};
}

class Contracts : public ::testing::Test {
 protected:
  void SetUp() override {
#ifndef FIBREFLOW_CHECK_CONTRACTS
    GTEST_SKIP() << "contracts are compiled out in this build (FIBREFLOW_CONTRACTS=OFF)";
#endif
    GTEST_FLAG_SET(death_test_style, "threadsafe");
  }
};

TEST_F(Contracts, SolveBeforeAssembleAborts) {
  for (const auto& model : both_models()) {
    const auto workspace = model->make_workspace();
    std::vector<double> b(static_cast<std::size_t>(model->dof()), 1.0), x(b.size());
    EXPECT_DEATH(workspace->solve(b.data(), x.data()), "solve needs assemble\\(\\) first")
        << model->kind();
  }
}

TEST_F(Contracts, AliasedSolveAborts) {
  const UniformFlow flow(Vec2(1e-3, 0.0));
  for (const auto& model : both_models()) {
    const auto workspace = model->make_workspace();
    workspace->assemble(model->rest_state(Eigen::Vector3d::Zero()), 0.0, flow);
    std::vector<double> b(static_cast<std::size_t>(model->dof()), 1.0), x(b.size());
    workspace->solve(b.data(), x.data());  // distinct: fine
    EXPECT_DEATH(workspace->solve(b.data(), b.data()), "b and x may not alias") << model->kind();
  }
}

TEST_F(Contracts, AStateOfTheWrongSizeAborts) {
  const UniformFlow flow(Vec2(1e-3, 0.0));
  for (const auto& model : both_models()) {
    const auto workspace = model->make_workspace();
    const Eigen::VectorXd wrong = Eigen::VectorXd::Zero(model->dof() + 1);
    EXPECT_DEATH(workspace->assemble(wrong, 0.0, flow), "q has the model's dof\\(\\) entries")
        << model->kind();
  }
}

}  // namespace
}  // namespace fibreflow
