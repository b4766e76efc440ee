// The screen-slot flow, gridded fields and flow-file import.
#include <gtest/gtest.h>

#include <sstream>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"

namespace fibreflow {
namespace {
namespace fs = std::filesystem;

SlotChannelSpec coarse_spec() {
  SlotChannelSpec spec;
  spec.fine_spacing = 0.05e-3;
  spec.coarse_spacing = 0.2e-3;
  return spec;
}

TEST(SlotFlow, SplitBetweenSlotAndChannelIsTheRequestedOne) {
  // The inflow and slot profiles are scaled so the discrete fluxes are
  // exact; the discrete continuity equations then close the balance. The
  // issue asks for 1e-6; rounding gives ~1e-15.
  for (const double reynolds : {0.0, 50.0}) {
    SlotChannelSpec spec = coarse_spec();
    spec.reynolds = reynolds;
    const SlotChannelFlow flow = solve_slot_channel(spec);
    const double Uc = flow.inflow_flux / spec.channel_height;
    const double Us = flow.slot_flux / spec.slot_width;
    EXPECT_NEAR(Uc / spec.mean_velocity, 1.0, 1e-12);
    EXPECT_NEAR(Us / Uc / 0.67, 1.0, 1e-6);
    EXPECT_NEAR((flow.inflow_flux - flow.outflow_flux - flow.slot_flux) / flow.inflow_flux, 0.0,
                1e-12);
  }
}

TEST(SlotFlow, ExitLayerHeightOfPlugAndDevelopedInflow) {
  // Plug inflow: H_EL = U_s W / U_c = 0.67 x 0.5 mm exactly. Developed
  // (parabolic) inflow: 3 h^2 - 2 h^3 = U_s W / (U_c H) for h = H_EL / H;
  // the cumulative flux is piecewise linear within cells, an O(dy^2)
  // error: on the default grid (0.1 mm cells there) within 2e-3.
  SlotChannelSpec spec = coarse_spec();
  spec.inflow = "plug";
  EXPECT_NEAR(solve_slot_channel(spec).exit_layer_height / 0.335e-3, 1.0, 1e-9);
  spec = SlotChannelSpec{};
  const double target = 0.67 * 0.5 / 2.0;
  double h = 0.2;
  for (int k = 0; k < 50; ++k) h -= (3 * h * h - 2 * h * h * h - target) / (6 * h - 6 * h * h);
  EXPECT_NEAR(solve_slot_channel(spec).exit_layer_height / (h * 2e-3), 1.0, 2e-3);
}

TEST(SlotFlow, APlugInflowsDividingStreamlineHasTheDevelopedHeightWhereTheFibresStart) {
  // At the inlet a plug's H_EL is U_s W / U_c = 0.335 mm, the developed
  // inflow's 0.519 mm. By x = -10.25 mm (4.75 mm on, a few channel heights)
  // the plug's profile has developed: the height under which the column
  // there carries the slot's flux is the developed inflow's, read the same
  // way on the same grid (they agree to 1e-6 here; 1e-4 asked). The
  // developed inflow reads 0.44 % higher there than at its inlet column,
  // whose nodes hold the exact profile rather than the solver's cells
  // averaged (an O(dy^2) difference on this coarse grid).
  SlotChannelSpec spec = coarse_spec();
  spec.inflow = "plug";
  const GriddedFlowField plug(solve_slot_channel(spec).field);
  spec.inflow = "developed";
  const GriddedFlowField developed(solve_slot_channel(spec).field);
  const double x = -10.25e-3;
  const double at_start = exit_layer_height(developed, spec, 0.0, x);
  EXPECT_NEAR(at_start / exit_layer_height(developed, spec, 0.0), 1.0, 5e-3);
  EXPECT_NEAR(exit_layer_height(plug, spec, 0.0, x) / at_start, 1.0, 1e-4);
  EXPECT_LT(exit_layer_height(plug, spec, 0.0) / at_start, 0.7);  // the inlet's: 0.335 / 0.519
}

TEST(SlotFlow, GridConvergesNearTheSlot) {
  // Re = 50 on three grids, each halving every spacing: the velocity into
  // the slot (centreline, 0.25 mm below the entrance) and the channel
  // velocity 5 mm upstream (1.5 U_c in the limit) change less and less:
  // by more than 1.5x less per halving, and by under 2 % at the finest step
  // (measured: 0.0127, 0.0053 and 0.057, 0.016 m/s).
  const Vec2 in_slot(0.0, -0.25e-3), upstream(-5e-3, 1e-3);
  std::vector<double> slot_values, upstream_values;
  for (const double fine : {0.05e-3, 0.025e-3, 0.0125e-3}) {
    SlotChannelSpec spec;
    spec.reynolds = 50.0;
    spec.fine_spacing = fine;
    spec.coarse_spacing = 8.0 * fine;
    const GriddedFlowField field(solve_slot_channel(spec).field);
    slot_values.push_back(field.velocity(in_slot, 0.0).y());
    upstream_values.push_back(field.velocity(upstream, 0.0).x());
  }
  for (const auto* values : {&slot_values, &upstream_values}) {
    const double first = std::abs((*values)[1] - (*values)[0]);
    const double second = std::abs((*values)[2] - (*values)[1]);
    EXPECT_GT(first, 1.5 * second);
    EXPECT_LT(second, 0.02 * std::abs((*values)[2]));
  }
  EXPECT_NEAR(upstream_values[2], 1.5, 0.01);  // developed channel flow
}

TEST(SlotFlow, BicubicFieldIsCloserToTheFinerGridAndAsNearlySolenoidal) {
  // The slot flow on a grid and on one twice as fine (Stokes, the default
  // geometry): at points spread over the fluid near the slot, the bicubic
  // field is closer to the finer grid's than the bilinear one (its error is
  // the grid's own, not the interpolant's), and its divergence, which no
  // interpolant of a discrete field makes zero, is small against its
  // gradient. docs/performance.md#the-smooth-gridded-field tables the
  // figures printed here.
  SlotChannelSpec coarse;
  coarse.fine_spacing = 0.05e-3;
  coarse.coarse_spacing = 0.2e-3;
  SlotChannelSpec fine = coarse;
  fine.fine_spacing = 0.025e-3;
  fine.coarse_spacing = 0.1e-3;
  const NodalField coarse_nodes = solve_slot_channel(coarse).field;
  const GriddedFlowField bilinear(coarse_nodes, "coarse", GridInterpolation::bilinear);
  const GriddedFlowField bicubic(coarse_nodes, "coarse", GridInterpolation::bicubic);
  const GriddedFlowField reference(solve_slot_channel(fine).field, "fine",
                                   GridInterpolation::bicubic);
  double error[2] = {0, 0}, divergence[2] = {0, 0}, gradient[2] = {0, 0};
  int count = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec2 x(-3e-3 + 6e-3 * ((k * 37) % 4000) / 4000.0,
                 -0.4e-3 + 2.3e-3 * ((k * 91) % 4000) / 4000.0);
    if (!bilinear.in_fluid(x) || !reference.in_fluid(x)) continue;
    ++count;
    const Vec2 u_ref = reference.velocity(x, 0.0);
    int m = 0;
    for (const GriddedFlowField* field : {&bilinear, &bicubic}) {
      const FlowSample s = field->sample(x, 0.0);
      error[m] += (s.velocity - u_ref).squaredNorm();
      divergence[m] += std::pow(s.gradient.trace(), 2);
      gradient[m] += s.gradient.squaredNorm();
      ++m;
    }
  }
  ASSERT_GT(count, 2000);
  const double U = coarse.mean_velocity;
  double rms_error[2], relative_divergence[2];
  for (int m = 0; m < 2; ++m) {
    rms_error[m] = std::sqrt(error[m] / count) / U;
    relative_divergence[m] = std::sqrt(divergence[m] / gradient[m]);
  }
  std::printf(
      "bilinear: RMS error %.3g U_c, RMS div / RMS |grad u| %.3g\n"
      "bicubic:  RMS error %.3g U_c, RMS div / RMS |grad u| %.3g\n",
      rms_error[0], relative_divergence[0], rms_error[1], relative_divergence[1]);
  EXPECT_LT(rms_error[1], rms_error[0]);
  EXPECT_LT(relative_divergence[1], 0.05);
}

TEST(SlotFlow, NoSlipOnTheWallsAndFlowIntoTheSlot) {
  const GriddedFlowField field(solve_slot_channel(coarse_spec()).field);
  EXPECT_EQ(field.velocity({-3e-3, 0.0}, 0.0), Vec2::Zero());        // lower wall
  EXPECT_EQ(field.velocity({2e-3, 2e-3}, 0.0), Vec2::Zero());        // upper wall
  EXPECT_EQ(field.velocity({0.25e-3, -0.5e-3}, 0.0), Vec2::Zero());  // slot's downstream wall
  EXPECT_LT(field.velocity({0.0, -0.5e-3}, 0.0).y(), 0.0);           // into the slot
  EXPECT_FALSE(field.in_fluid({1e-3, -0.5e-3}));                     // beside the slot: solid
  EXPECT_TRUE(field.in_fluid({1e-3, 0.5e-3}));
}

TEST(SlotFlow, BadGeometryIsRefused) {
  SlotChannelSpec spec;
  spec.slot_width = -1.0;
  EXPECT_THROW(solve_slot_channel(spec), InputError);
  spec = SlotChannelSpec{};
  spec.slot_velocity_ratio = 10.0;  // the slot would take more than the inflow
  EXPECT_THROW(solve_slot_channel(spec), InputError);
  spec = SlotChannelSpec{};
  spec.inflow = "swirl";
  EXPECT_THROW(solve_slot_channel(spec), InputError);
}

// ---- gridded fields --------------------------------------------------------

// U = velocity(x, y) at the nodes of an uneven 5 x 4 grid over [0, 1] x [-1, 2].
template <class Velocity>
NodalField field_on_uneven_grid(Velocity velocity) {
  NodalField f;
  f.x = {0.0, 0.1, 0.3, 0.7, 1.0};
  f.y = {-1.0, 0.0, 0.5, 2.0};
  f.u.resize(5, 4);
  f.v.resize(5, 4);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 5; ++i) {
      const Vec2 U = velocity(f.x[i], f.y[j]);
      f.u(i, j) = U.x();
      f.v(i, j) = U.y();
    }
  return f;
}

NodalField linear_field() {
  return field_on_uneven_grid(
      [](double x, double y) { return Vec2(1.0 + 2.0 * x - 3.0 * y, -0.5 + 4.0 * x - 2.0 * y); });
}

TEST(GriddedFlow, GradientIsTheDerivativeOfTheInterpolatedVelocity) {
  // A field that bilinear interpolation does not reproduce (quadratic and
  // sine), on an uneven grid. Inside a cell the gradient must be the
  // derivative of velocity() itself (what makes the fibre Jacobian exact):
  // central differences with h = 1e-7 stay in the cell and are exact for
  // the bilinear interpolant up to rounding, ~1e-9 here. The batched calls
  // must give the single-point answers bit for bit.
  const GriddedFlowField field(field_on_uneven_grid(
      [](double x, double y) { return Vec2(x * x - std::sin(y), x * y + y * y); }));
  const std::vector<Vec2> xs = {Vec2(0.05, -0.3), Vec2(0.5, 1.2), Vec2(0.95, 1.9), Vec2(0.2, 0.25),
                                Vec2(0.65, -0.9)};
  Eigen::Matrix2Xd points(2, xs.size()), velocity, batch_velocity;
  Eigen::Matrix4Xd gradient;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    points.col(k) = xs[k];
    const FlowSample s = field.sample(xs[k], 0.0);
    const double h = 1e-7;
    for (int d = 0; d < 2; ++d) {
      const Vec2 dx = Vec2::Unit(d) * h;
      const Vec2 numeric =
          (field.velocity(xs[k] + dx, 0.0) - field.velocity(xs[k] - dx, 0.0)) / (2 * h);
      EXPECT_NEAR(s.gradient(0, d), numeric.x(), 1e-7) << "point " << k;
      EXPECT_NEAR(s.gradient(1, d), numeric.y(), 1e-7) << "point " << k;
    }
  }
  field.samples(points, 0.0, velocity, gradient);
  field.velocities(points, 0.0, batch_velocity);
  for (std::size_t k = 0; k < xs.size(); ++k) {
    const FlowSample s = field.sample(xs[k], 0.0);
    EXPECT_EQ(velocity.col(k), s.velocity);
    EXPECT_EQ(batch_velocity.col(k), s.velocity);
    EXPECT_EQ(gradient.col(k), Eigen::Map<const Eigen::Vector4d>(s.gradient.data()));
  }
}

TEST(GriddedFlow, InterpolatesLinearFieldsExactly) {
  // Bilinear interpolation reproduces a linear field, and its derivative is
  // the field's gradient.
  const GriddedFlowField field(linear_field());
  for (const Vec2& x : {Vec2(0.05, -0.3), Vec2(0.5, 1.2), Vec2(0.99, 1.99), Vec2(0.3, 0.5)}) {
    const FlowSample s = field.sample(x, 0.0);
    EXPECT_NEAR(s.velocity.x(), 1.0 + 2.0 * x.x() - 3.0 * x.y(), 1e-14);
    EXPECT_NEAR(s.velocity.y(), -0.5 + 4.0 * x.x() - 2.0 * x.y(), 1e-14);
    EXPECT_NEAR(s.gradient(0, 0), 2.0, 1e-13);
    EXPECT_NEAR(s.gradient(0, 1), -3.0, 1e-13);
    EXPECT_NEAR(s.gradient(1, 0), 4.0, 1e-13);
    EXPECT_NEAR(s.gradient(1, 1), -2.0, 1e-13);
  }
  EXPECT_FALSE(field.contains({1.5, 0.0}));
  EXPECT_EQ(field.velocity({1.5, 0.0}, 0.0), Vec2::Zero());
}

TEST(GriddedFlow, RejectsBadFields) {
  NodalField f = linear_field();
  f.u(2, 2) = std::nan("");
  EXPECT_THROW(GriddedFlowField{f}, InputError);
  f = linear_field();
  f.x[2] = f.x[1];
  EXPECT_THROW(GriddedFlowField{f}, InputError);
  f = linear_field();
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Ones(5, 4);
  EXPECT_THROW(GriddedFlowField{f}, InputError);
}

class FlowFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("fibreflow-files-" +
               std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(folder_ / name) << text;
    return folder_ / name;
  }
  std::string error_of(const std::function<void()>& action) {
    try {
      action();
    } catch (const InputError& error) {
      return error.what();
    }
    ADD_FAILURE() << "no InputError";
    return {};
  }
  fs::path folder_;
};

TEST_F(FlowFiles, VtkRectilinearRoundTripIsExact) {
  NodalField f = linear_field();
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(5, 4);
  f.solid(4, 3) = 1;
  write_vtk_rectilinear(folder_ / "field.vtk", f, "round trip");
  const NodalField g = read_vtk_legacy(folder_ / "field.vtk");
  EXPECT_EQ(g.x, f.x);
  EXPECT_EQ(g.y, f.y);
  EXPECT_TRUE((g.u == f.u).all());
  EXPECT_TRUE((g.v == f.v).all());
  EXPECT_TRUE((g.solid == f.solid).all());
}

TEST_F(FlowFiles, VtkStructuredPointsAndCsvAreRead) {
  const auto vtk =
      write("points.vtk",
            "# vtk DataFile Version 3.0\nfrom elsewhere\nASCII\nDATASET STRUCTURED_POINTS\n"
            "DIMENSIONS 2 2 1\nORIGIN 0 0 0\nSPACING 0.5 0.25 1\nPOINT_DATA 4\n"
            "VECTORS U float\n1 0 0\n2 0 0\n1 1 0\n2 1 0\n");
  const NodalField f = read_vtk_legacy(vtk);
  // A mask the case names must be there; the default one may be absent.
  EXPECT_NE(error_of([&] {
              read_vtk_legacy(vtk, "", "wall", true);
            }).find("no SCALARS named 'wall' found"),
            std::string::npos);
  EXPECT_EQ(read_vtk_legacy(vtk, "", "solid", false).solid.sum(), 0);
  EXPECT_EQ(f.x, (std::vector<double>{0.0, 0.5}));
  EXPECT_EQ(f.y, (std::vector<double>{0.0, 0.25}));
  EXPECT_EQ(f.u(1, 0), 2.0);
  EXPECT_EQ(f.v(0, 1), 1.0);
  const auto csv =
      write("field.csv", "x,y,u,v,solid\n0,0,1,0,0\n1,0,2,0,0\n0,1,1,1,0\n1,1,0,0,1\n");
  const NodalField g = read_csv_field(csv);
  EXPECT_EQ(g.u(1, 0), 2.0);
  EXPECT_EQ(g.solid(1, 1), 1);
  // The mask under a name the case gives; required then, as in VTK.
  const auto named =
      write("named.csv", "x,y,u,v,wall\n0,0,1,0,0\n1,0,2,0,0\n0,1,1,1,0\n1,1,0,0,1\n");
  EXPECT_EQ(read_csv_field(named, "wall", true).solid(1, 1), 1);
  EXPECT_NE(error_of([&] { read_csv_field(csv, "wall", true); }).find("no column 'wall'"),
            std::string::npos);
  // A mask the reader would not read (its solid nodes taken for fluid) is
  // refused; another column is read past, and said.
  const auto capital =
      write("capital.csv", "x,y,u,v,Solid\n0,0,1,0,0\n1,0,2,0,0\n0,1,1,1,0\n1,1,0,0,1\n");
  EXPECT_NE(
      error_of([&] { read_csv_field(capital); })
          .find("capital.csv:1: the column 'Solid' is not read: the solid nodes are read from "
                "the column 'solid'"),
      std::string::npos);
  const auto pressure =
      write("pressure.csv", "x,y,u,v,p\n0,0,1,0,5\n1,0,2,0,5\n0,1,1,1,5\n1,1,0,0,5\n");
  std::vector<std::string> said;
  const auto previous = set_warning_handler([&](const std::string& m) { said.push_back(m); });
  EXPECT_EQ(read_csv_field(pressure).solid.sum(), 0);
  set_warning_handler(previous);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("pressure.csv:1: column 'p' not read"), std::string::npos) << said[0];
}

TEST_F(FlowFiles, MalformedTruncatedOrNonFiniteFilesNameTheProblem) {
  const std::string head =
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"
      "DIMENSIONS 2 2 1\nORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 4\nVECTORS U float\n";
  const auto truncated = write("truncated.vtk", head + "1 0 0\n2 0 0\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(truncated); }).find("file ends early"),
            std::string::npos);
  const auto nan = write("nan.vtk", head + "1 0 0\nnan 0 0\n1 1 0\n2 1 0\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(nan); }).find("nan.vtk:11:"), std::string::npos);
  const auto binary =
      write("binary.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(binary); }).find("binary VTK is not supported"),
            std::string::npos);
  const auto not_vtk = write("other.vtk", "hello\n1\n2\n3\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(not_vtk); }).find("not a VTK legacy file"),
            std::string::npos);
  const auto word = write("word.vtk", head + "1 0 0\n2 zero 0\n1 1 0\n2 1 0\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(word); }).find("word.vtk:11: expected"),
            std::string::npos);
  const auto short_csv = write("short.csv", "x,y,u,v\n0,0,1,0\n1,0,2,0\n0,1,1,1\n");
  EXPECT_NE(error_of([&] { read_csv_field(short_csv); }).find("do not fill a rectilinear grid"),
            std::string::npos);
  const auto bad_csv = write("bad.csv", "x,y,u,v\n0,0,1,0\n1,0,inf,0\n");
  EXPECT_NE(error_of([&] { read_csv_field(bad_csv); }).find("bad.csv:3: column 'u' is not finite"),
            std::string::npos);
  // Found by fuzz/fuzz_flow_import: a 132-byte header asking for 10^8
  // nodes used to allocate 2 GB before finding no data.
  const auto huge = write("huge.vtk",
                          "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"
                          "DIMENSIONS 50000000 2 1\nORIGIN 0 0 0\nSPACING 1 1 1\n"
                          "POINT_DATA 100000000\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(huge); }).find("the file is too short for a"),
            std::string::npos);
  // Decimal numbers only (a probe found 0x1.99p-4 read as 0.1).
  const auto hex_csv = write("hex.csv", "x,y,u,v\n0,0,1,0\n1,0,0x1.99p-4,0\n0,1,1,0\n1,1,1,0\n");
  EXPECT_NE(error_of([&] {
              read_csv_field(hex_csv);
            }).find("hex.csv:3: column 'u' is not a number: '0x1.99p-4'"),
            std::string::npos);
  const auto hex_vtk = write("hex.vtk", head + "1 0 0\n0x10 0 0\n1 1 0\n2 1 0\n");
  EXPECT_NE(error_of([&] { read_vtk_legacy(hex_vtk); }).find("hex.vtk:11: expected"),
            std::string::npos);
  const auto no_column = write("nocol.csv", "x,y,u\n0,0,1\n");
  EXPECT_NE(error_of([&] { read_csv_field(no_column); }).find("no column 'v'"), std::string::npos);
}

TEST_F(FlowFiles, SlotFlowIsCachedAndReused) {
  const SlotChannelSpec spec = coarse_spec();
  bool reused = true;
  const GriddedFlowField first = cached_slot_channel_field(spec, folder_ / "slot.vtk", &reused);
  EXPECT_FALSE(reused);
  ASSERT_TRUE(fs::exists(folder_ / "slot.vtk"));
  const GriddedFlowField second = cached_slot_channel_field(spec, folder_ / "slot.vtk", &reused);
  EXPECT_TRUE(reused);
  EXPECT_EQ(first.velocity({-1e-3, 0.3e-3}, 0.0), second.velocity({-1e-3, 0.3e-3}, 0.0));
  SlotChannelSpec other = spec;
  other.slot_velocity_ratio = 0.5;  // a different flow: not taken from the cache
  cached_slot_channel_field(other, folder_ / "slot.vtk", &reused);
  EXPECT_FALSE(reused);
}

TEST_F(FlowFiles, AnEditedSlotFlowCacheIsSolvedAgain) {
  // Found by a probe: a cache whose velocities were scaled by 1.5, its
  // title line left as it was, was read and used. Its title carries a
  // checksum of the values; a mismatch is said and the flow solved again.
  const SlotChannelSpec spec = coarse_spec();
  const fs::path cache = folder_ / "slot.vtk";
  bool reused = true;
  const GriddedFlowField solved = cached_slot_channel_field(spec, cache, &reused);
  std::ifstream in(cache);
  std::stringstream text;
  text << in.rdbuf();
  in.close();
  std::string edited = text.str();
  const auto vectors = edited.find("VECTORS");
  ASSERT_NE(vectors, std::string::npos);
  // One velocity digit changed (the first nonzero after the VECTORS line).
  const auto at = edited.find_first_of("123456789", edited.find('\n', vectors));
  edited[at] = edited[at] == '9' ? '8' : static_cast<char>(edited[at] + 1);
  std::ofstream(cache) << edited;
  std::vector<std::string> said;
  const auto previous = set_warning_handler([&](const std::string& m) { said.push_back(m); });
  const GriddedFlowField again = cached_slot_channel_field(spec, cache, &reused);
  set_warning_handler(previous);
  EXPECT_FALSE(reused);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("do not match the checksum of its title line"), std::string::npos)
      << said[0];
  EXPECT_EQ(solved.velocity({-1e-3, 0.3e-3}, 0.0), again.velocity({-1e-3, 0.3e-3}, 0.0));
  // Rewritten: the next read takes it.
  cached_slot_channel_field(spec, cache, &reused);
  EXPECT_TRUE(reused);
}

}  // namespace
}  // namespace fibreflow
