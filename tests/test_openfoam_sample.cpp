// The slot flow against an independent solver (docs/flow-solver.md#against-openfoam):
// OpenFOAM's solution of the default slot channel, resampled on a coarse
// grid around the slot by tools/openfoam_slot.py (tests/data/openfoam/),
// read as an imported CSV flow and checked for the slot's flux and against
// the built-in solver's field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"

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

// The flux down through the row y = y0 of the sample across the slot (m^2/s
// per unit depth): the trapezoid rule over the sample's nodes there, which
// is the exact integral of the bilinear field along that row.
double slot_flux(const GriddedFlowField& field, double y0) {
  const NodalField& f = field.field();
  double flux = 0.0;
  for (std::size_t i = 0; i + 1 < f.x.size(); ++i) {
    if (f.x[i] < -0.5 * W - 1e-12 || f.x[i + 1] > 0.5 * W + 1e-12) continue;
    const double v0 = field.velocity({f.x[i], y0}, 0.0).y();
    const double v1 = field.velocity({f.x[i + 1], y0}, 0.0).y();
    flux -= 0.5 * (v0 + v1) * (f.x[i + 1] - f.x[i]);
  }
  return flux;
}

struct Difference {
  double near_corners = 0.0;  // largest of |du| and |dv| within 0.15 mm of a slot corner, m/s
  double elsewhere = 0.0;     // the same at the other nodes
  int nodes = 0;
};

// The sample against the built-in field at every fluid node of the sample
// (walls and solid nodes, at rest in both, left out).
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
      const double difference =
          std::max(std::abs(ours.x() - f.u(i, j)), std::abs(ours.y() - f.v(i, j)));
      const double corner = std::min(std::hypot(x + 0.5 * W, y), std::hypot(x - 0.5 * W, y));
      double& largest = corner < 0.15e-3 ? d.near_corners : d.elsewhere;
      largest = std::max(largest, difference);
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

TEST(OpenFoamSample, FluxThroughTheSlotIsTheSlotOutflow) {
  // OpenFOAM's own flux through the entrance's faces is U_s W to 1e-13 (the
  // slot's bottom prescribes it; continuity is converged). The sample has
  // 17 nodes across the slot, at rest at the walls.
  // - Entrance y = 0: v rises from the corners like r^0.54 (Stokes flow
  //   round a 270-degree corner), which the trapezoid rule over nodes
  //   W/16 apart underestimates: measured 1.1 % low (Re = 0.01) and 1.6 %
  //   (Re = 100). Tolerance 2.5 %.
  // - Inside the slot, y = -0.5 mm: a nearly developed parabola, for which
  //   the trapezoid rule over 16 intervals is 1/16^2 = 0.39 % low: measured
  //   0.40 % and 0.39 %. Tolerance 0.6 %.
  // A wrong sign, unit, ratio or profile is off by far more than either.
  const double expected = ratio * Uc * W;  // 3.35e-4 m^2/s
  for (const char* name : {"slot_re0.01.csv", "slot_re100.csv"}) {
    SCOPED_TRACE(name);
    const GriddedFlowField field(read_csv_field(sample(name)), name);
    EXPECT_NEAR(slot_flux(field, 0.0) / expected, 1.0, 0.025);
    EXPECT_NEAR(slot_flux(field, -0.5e-3) / expected, 1.0, 0.006);
  }
}

// Both against the built-in solver on its default grid (0.0125 mm at the
// slot, 0.1 mm at most), at the sample's 183 fluid nodes. Nearly all the
// difference is that grid's own error: the built-in field on a grid four
// times finer (0.003125 mm, 1152 x 131 nodes; too slow for a unit test)
// agrees with the sample within 0.0013 U_c (Re = 0.01) and 0.0025 U_c
// (Re = 100) at every node, while the default grid differs from it by as
// much as from OpenFOAM. Within 0.15 mm of the slot's corners, where the
// flow turns round them, the default grid is off by up to 1.5-1.8 % of U_c;
// elsewhere by under 1 %.

TEST(OpenFoamSample, StokesFlowAgreesWithTheBuiltInSolver) {
  // OpenFOAM at Re = 0.01 against the built-in Stokes flow (Re = 0: the
  // built-in field at Re = 0.01 differs from it by 5.5e-5 U_c). Measured:
  // 0.0147 U_c near the corners (u at the upstream edge of the entrance),
  // 0.0069 U_c elsewhere. Tolerances 2 % and 1 % of U_c.
  const GriddedFlowField builtin(solve_slot_channel(SlotChannelSpec{}).field);
  const GriddedFlowField field(read_csv_field(sample("slot_re0.01.csv")));
  const Difference d = against_builtin(field, builtin);
  EXPECT_EQ(d.nodes, 183);
  EXPECT_LT(d.near_corners / Uc, 0.02);
  EXPECT_LT(d.elsewhere / Uc, 0.01);
}

TEST(OpenFoamSample, ReynoldsHundredAgreesWithTheBuiltInSolver) {
  // The same at Re = 100 (the built-in solve: 1.4 s in a release build).
  // Measured: 0.0180 U_c near the corners, 0.0094 U_c elsewhere (in the
  // boundary layer on the slotted wall 1.5 mm downstream). Tolerances 2.5 %
  // and 1.25 % of U_c.
  SlotChannelSpec spec;
  spec.reynolds = 100.0;
  const GriddedFlowField builtin(solve_slot_channel(spec).field);
  const GriddedFlowField field(read_csv_field(sample("slot_re100.csv")));
  const Difference d = against_builtin(field, builtin);
  EXPECT_EQ(d.nodes, 183);
  EXPECT_LT(d.near_corners / Uc, 0.025);
  EXPECT_LT(d.elsewhere / Uc, 0.0125);
}

}  // namespace
}  // namespace fibreflow
