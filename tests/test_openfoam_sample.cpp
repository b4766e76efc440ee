// The slot flow against an independent solver (docs/flow-solver.md#against-openfoam):
// OpenFOAM's solution of the default slot channel, resampled on a coarse
// grid around the slot by tools/openfoam_slot.py (tests/data/openfoam/),
// read as an imported CSV flow and checked for the slot's flux and against
// the built-in solver's field.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "fibreflow/gridded_flow.hpp"
#include "fibreflow/slot_flow.hpp"

namespace fibreflow {
namespace {

// The data folder: FIBREFLOW_TEST_DATA_DIR when the build defines it, else
// tests/data beside this file.
std::filesystem::path sample(const std::string& name) {
#ifdef FIBREFLOW_TEST_DATA_DIR
  const std::filesystem::path data = FIBREFLOW_TEST_DATA_DIR;
#else
  const std::filesystem::path data = std::filesystem::path(__FILE__).parent_path() / "data";
#endif
  return data / "openfoam" / name;
}

constexpr double H = 2.0e-3, W = 0.5e-3, Uc = 1.0, ratio = 0.67;

// The flux down through the slot entrance y = 0 (m^2/s per unit depth):
// the trapezoid rule over the sample's nodes there, which is the exact
// integral of the bilinear field along that row.
double entrance_flux(const GriddedFlowField& field) {
  const NodalField& f = field.field();
  double flux = 0.0;
  for (std::size_t i = 0; i + 1 < f.x.size(); ++i) {
    if (f.x[i] < -0.5 * W - 1e-12 || f.x[i + 1] > 0.5 * W + 1e-12) continue;
    const double v0 = field.velocity({f.x[i], 0.0}, 0.0).y();
    const double v1 = field.velocity({f.x[i + 1], 0.0}, 0.0).y();
    flux -= 0.5 * (v0 + v1) * (f.x[i + 1] - f.x[i]);
  }
  return flux;
}

struct Difference {
  double largest = 0.0;  // of |u| and |v| over the nodes, m/s
  int nodes = 0;
};

// The sample against the built-in field at every fluid node of the sample
// (walls and solid nodes, zero in both, left out).
Difference against_builtin(const GriddedFlowField& sample_field, const GriddedFlowField& builtin) {
  const NodalField& f = sample_field.field();
  Difference d;
  for (std::size_t j = 0; j < f.y.size(); ++j)
    for (std::size_t i = 0; i < f.x.size(); ++i) {
      const double x = f.x[i], y = f.y[j];
      const bool in_channel = y > 0.0 && y < H;
      const bool in_slot = std::abs(x) < 0.5 * W && y <= 0.0;
      if (f.solid(i, j) || !(in_channel || in_slot)) continue;
      const Vec2 ours = builtin.velocity({x, y}, 0.0);
      d.largest = std::max({d.largest, std::abs(ours.x() - f.u(i, j)),
                            std::abs(ours.y() - f.v(i, j))});
      ++d.nodes;
    }
  return d;
}

TEST(OpenFoamSample, ReadsAsAGriddedFlowWithTheSlotWalls) {
  for (const char* name : {"slot_re0.01.csv", "slot_re100.csv"}) {
    SCOPED_TRACE(name);
    const GriddedFlowField field(read_csv_field(sample(name)), name);
    const NodalField& f = field.field();
    EXPECT_EQ(f.x.size(), 23u);
    EXPECT_EQ(f.y.size(), 10u);
    // Inside the wall beside the slot: solid, at rest.
    EXPECT_FALSE(field.in_fluid({-0.6e-3, -0.3e-3}));
    EXPECT_EQ(field.velocity({-0.6e-3, -0.3e-3}, 0.0).norm(), 0.0);
    // Down into the slot on its centreline, along the channel above it.
    EXPECT_LT(field.velocity({0.0, -0.25e-3}, 0.0).y(), -0.9 * Uc);
    EXPECT_GT(field.velocity({0.0, 1.0e-3}, 0.0).x(), 1.2 * Uc);
  }
}

TEST(OpenFoamSample, FluxThroughTheSlotEntranceIsTheSlotOutflow) {
  // OpenFOAM's own flux through the entrance's faces is U_s W to 1e-13 (the
  // slot bottom prescribes it; continuity is converged). The sample holds 17
  // nodes across the slot, 0 at the corners: the trapezoid rule over them
  // misses 0.4 % (Re = 0.01) and 0.5 % (Re = 100) of it, mostly in the
  // corner intervals where v rises steeply from the wall. 1 %: that
  // quadrature error with room, while a wrong sign, unit or profile (a plug
  // or parabola of the wrong mean) is off by far more.
  const double expected = ratio * Uc * W;  // 3.35e-4 m^2/s
  for (const char* name : {"slot_re0.01.csv", "slot_re100.csv"}) {
    SCOPED_TRACE(name);
    const GriddedFlowField field(read_csv_field(sample(name)), name);
    EXPECT_NEAR(entrance_flux(field) / expected, 1.0, 0.01);
  }
}

TEST(OpenFoamSample, StokesFlowAgreesWithTheBuiltInSolver) {
  // OpenFOAM at Re = 0.01 against the built-in Stokes flow (Re = 0: the
  // inertia left in OpenFOAM's field moves it by under 1e-4 U_c) on the
  // default grid (0.4 s). Measured over the 150 fluid nodes: largest
  // difference 0.0044 U_c, at the channel's centre, where the built-in
  // field's nodes (0.1 mm apart there) average the face velocities of the
  // parabola (-0.0037 U_c); on the twice finer built-in grid 0.0016 U_c.
  // docs/flow-solver.md asks for 1 % of U_c.
  const GriddedFlowField builtin(solve_slot_channel(SlotChannelSpec{}).field);
  const GriddedFlowField field(read_csv_field(sample("slot_re0.01.csv")));
  const Difference d = against_builtin(field, builtin);
  EXPECT_GT(d.nodes, 100);
  EXPECT_LT(d.largest / Uc, 0.01);
}

TEST(OpenFoamSample, ReynoldsHundredAgreesWithTheBuiltInSolver) {
  // The same at Re = 100 (the built-in solve takes 1.4 s in a release
  // build): measured 0.0048 U_c largest, tolerance 1 % of U_c as above.
  SlotChannelSpec spec;
  spec.reynolds = 100.0;
  const GriddedFlowField builtin(solve_slot_channel(spec).field);
  const GriddedFlowField field(read_csv_field(sample("slot_re100.csv")));
  const Difference d = against_builtin(field, builtin);
  EXPECT_GT(d.nodes, 100);
  EXPECT_LT(d.largest / Uc, 0.01);
}

}  // namespace
}  // namespace fibreflow
