// An imported time series of gridded fields ([flow] type = "gridded",
// files = [...], period): docs/pulsation.md#imported-time-series.
//
// The series is written here from an analytic time-periodic channel flow,
// u = U0 (1 + a sin(2 pi (t - t0) / T)) 4 y (H - y) / H^2, v = 0, whose
// profile a bicubic Hermite field holds exactly (it is quadratic in y and
// uniform in x), so what the checks see is the interpolation in time.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/contact/contact.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/periodic_flow.hpp"
#include "fibreflow/geometry/walls.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/io/probe.hpp"
#include "fibreflow/screen/population.hpp"
#include "test_support.hpp"

namespace fibreflow {
namespace {

namespace fs = std::filesystem;
constexpr double pi = std::numbers::pi;

struct PulsedChannel {
  double H = 1e-3, U0 = 0.5, a = 0.8, T = 0.02, t0 = 0.003;
  double profile(double y) const { return 4.0 * y * (H - y) / (H * H); }
  double u(double y, double t) const {
    return U0 * (1.0 + a * std::sin(2.0 * pi * (t - t0) / T)) * profile(y);
  }
  double dudt(double y, double t) const {
    return U0 * a * (2.0 * pi / T) * std::cos(2.0 * pi * (t - t0) / T) * profile(y);
  }
};

class ImportedSeries : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("fibreflow-series-" + std::to_string(::getpid()) + "-" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  // Snapshot k of n at t0 + k T / n, on 21 x 11 nodes over 2 mm x H (CSV).
  std::string write_snapshot(const PulsedChannel& flow, int k, int n, int ny = 11,
                             double v = 0.0) const {
    const std::string name = "snapshot_" + std::to_string(k) + ".csv";
    std::ofstream out(folder_ / name);
    out.precision(17);
    out << "x,y,u,v\n";
    const double t = flow.t0 + k * flow.T / n;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i <= 20; ++i) {
        const double y = flow.H * j / (ny - 1);
        out << 1e-4 * i << "," << y << "," << flow.u(y, t) << "," << v << "\n";
      }
    return name;
  }

  // A case file whose [flow] is gridded with the keys `flow_keys`.
  fs::path write_case_keys(const std::string& flow_keys) const {
    const fs::path path = folder_ / "series.toml";
    std::ofstream out(path);
    out << "[case]\nname = \"series\"\n"
           "[fibre]\nlength = 4e-5\ndiameter = 2e-6\nbending_stiffness = 1e-12\nmodes = 0\n"
           "[flow]\ntype = \"gridded\"\n"
        << flow_keys << "\n[initial]\nmidpoint = [1e-3, 3e-4]\n[integrator]\nend_time = 0.01\n";
    return path;
  }
  // The case file of the series `files` (TOML array text) and more keys.
  fs::path write_case(const std::string& files, const std::string& extra = "") const {
    return write_case_keys("files = " + files + "\n" + extra);
  }

  std::string series(const PulsedChannel& flow, int n) const {
    std::string files = "[";
    for (int k = 0; k < n; ++k) files += (k ? ", \"" : "\"") + write_snapshot(flow, k, n) + "\"";
    return files + "]";
  }

  fs::path folder_;
};

// Catmull-Rom in time: third order in the snapshots' spacing for the
// velocity (the error falls about 8 times when the snapshots double),
// second order for dU/dt; exact at the snapshots' own times, and the
// period's mean is the snapshots' mean.
TEST_F(ImportedSeries, InterpolatesInTimeToCatmullRomsOrder) {
  const PulsedChannel channel;
  double error[2] = {0.0, 0.0}, rate_error[2] = {0.0, 0.0};
  const int counts[2] = {16, 32};
  for (int c = 0; c < 2; ++c) {
    const fs::path file =
        write_case(series(channel, counts[c]),
                   "period = " + std::to_string(channel.T) + "\nperiod_start = 0.003\n");
    const CaseDescription description = read_case_file(file);
    const FlowPtr flow = make_flow(description.flow);
    const auto* periodic = dynamic_cast<const PeriodicFlowField*>(flow.get());
    ASSERT_NE(periodic, nullptr);
    EXPECT_DOUBLE_EQ(periodic->period(), channel.T);
    EXPECT_DOUBLE_EQ(periodic->period_start(), channel.t0);
    for (int m = 0; m < 97; ++m) {
      const double t = channel.t0 + 1.7 * channel.T * m / 97.0;  // over more than a period
      const double y = channel.H * (0.05 + 0.9 * ((m * 37) % 97) / 96.0);
      const Eigen::Matrix2Xd point = Eigen::Vector2d(0.7e-3 + 1e-5 * m, y);
      Eigen::Matrix2Xd u, du;
      flow->accelerations(point, t, u, du);
      error[c] = std::max(error[c], std::abs(u(0, 0) - channel.u(y, t)) / channel.U0);
      EXPECT_NEAR(u(1, 0), 0.0, 1e-15);
      // DU/Dt = dU/dt here: the flow is uniform along x and v = 0.
      rate_error[c] = std::max(rate_error[c], std::abs(du(0, 0) - channel.dudt(y, t)) /
                                                  (channel.U0 * 2.0 * pi / channel.T));
    }
    // At a snapshot's own time the field is that snapshot (to rounding).
    const double y = 0.37e-3, t_k = channel.t0 + 5 * channel.T / counts[c];
    EXPECT_NEAR(flow->velocity({1e-3, y}, t_k).x(), channel.u(y, t_k), 1e-13);
    EXPECT_NEAR(flow->velocity({1e-3, y}, t_k + 3.0 * channel.T).x(), channel.u(y, t_k), 1e-13);
    // The period's mean: the steady profile (the sine's samples sum to 0).
    EXPECT_NEAR(periodic->mean_velocity({1e-3, y}).x(), channel.U0 * channel.profile(y), 1e-13);
  }
  // Measured 7.7e-4 and 9.3e-5 of U0 (8.3 times less); dU/dt 1.8e-2 and
  // 4.1e-3 of U0 2 pi / T (4.3 times less).
  EXPECT_LT(error[0], 2e-3);
  EXPECT_GT(error[0] / error[1], 6.0);  // third order: 8
  EXPECT_LT(error[0] / error[1], 10.0);
  EXPECT_GT(rate_error[0] / rate_error[1], 3.0);  // second order: 4
  EXPECT_LT(rate_error[1], 0.02);
}

// A tracer-like fibre carried one period: its displacement is the integral
// of the local velocity, T U0 4 y (H - y) / H^2 along x (the sine's part
// integrates to zero). The fibres start along the flow, all their points
// at one height, so they move as the tracer to the integrator's tolerance
// (measured 1.2e-9 and 6e-10 of the displacement).
TEST_F(ImportedSeries, ATracerLikeFibreMovesByTheIntegralOfTheLocalVelocity) {
  PulsedChannel channel;
  channel.U0 = 0.05;  // 0.84 mm in the period: within the 2 mm grid
  const fs::path file = write_case(
      series(channel, 32), "period = " + std::to_string(channel.T) + "\nperiod_start = 0.003\n");
  const FlowPtr flow = make_flow(read_case_file(file).flow);
  const Eigen::Vector2d start(0.4e-3, 0.3e-3);
  const testing::TracerCheck check = testing::tracer_like_fibres(flow, start, channel.T);
  const double expected = channel.T * channel.U0 * channel.profile(start.y());
  EXPECT_NEAR(check.tracer_move / expected, 1.0, 1e-9);
  EXPECT_LT(check.differences[0], 1e-7);
  EXPECT_LT(check.differences[1], 1e-7);
}

// What a time series must be, refused with the key and the file.
TEST_F(ImportedSeries, BadSeriesAreRefusedNamingWhatIsWrong) {
  const PulsedChannel channel;
  auto message_of = [&](const fs::path& file) {
    try {
      const CaseDescription description = read_case_file(file);
      make_flow(description.flow);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  auto message = [&](const std::string& files, const std::string& extra) {
    return message_of(write_case(files, extra));
  };
  const std::string good = series(channel, 8);
  EXPECT_THAT(message(good, ""), ::testing::HasSubstr("missing required key 'period'"));
  EXPECT_THAT(message(good, "period = -1"), ::testing::HasSubstr("period: must be positive"));
  EXPECT_THAT(message("[\"snapshot_0.csv\", \"snapshot_1.csv\"]", "period = 0.02"),
              ::testing::HasSubstr("4 to 4096 fields"));
  EXPECT_THAT(message("[\"snapshot_0.csv\", 3, \"a\", \"b\"]", "period = 0.02"),
              ::testing::HasSubstr("element 2 is a integer"));
  EXPECT_THAT(message(good, "period = 0.02\nfile = \"snapshot_0.csv\""),
              ::testing::HasSubstr("exactly one of 'file'"));
  EXPECT_THAT(message("\"snapshot_0.csv\"", "period = 0.02"),
              ::testing::HasSubstr("expected an array of paths"));
  EXPECT_THAT(message(good, "period = 0.02\nperiod_start = nan"),
              ::testing::HasSubstr("period_start: must be a finite number"));
  // A snapshot on another grid, named.
  std::string files = "[";
  for (int k = 0; k < 5; ++k) {
    std::string name = write_snapshot(channel, k, 5, k == 3 ? 13 : 11);
    if (k == 3) {
      fs::rename(folder_ / name, folder_ / "other_grid.csv");
      name = "other_grid.csv";
    }
    files += (k ? ", \"" : "\"") + name + "\"";
  }
  files += "]";
  EXPECT_THAT(message(files, "period = 0.02"),
              ::testing::HasSubstr("other_grid.csv: [flow] files: not on the grid of"));
  // A missing file, named.
  EXPECT_THAT(message("[\"snapshot_0.csv\", \"snapshot_1.csv\", \"gone.csv\", \"snapshot_2.csv\"]",
                      "period = 0.02"),
              ::testing::HasSubstr("gone.csv"));
  // A steady file with a period.
  EXPECT_THAT(message_of(write_case_keys("file = \"snapshot_0.csv\"\nperiod = 0.02")),
              ::testing::HasSubstr("a steady 'file' has no period"));
  // An empty or missing path, named with its key and line.
  EXPECT_THAT(message_of(write_case_keys("file = \"\"")),
              ::testing::HasSubstr("[flow] file: is empty"));
  EXPECT_THAT(message_of(write_case_keys("file = \"absent.vtk\"")),
              ::testing::HasSubstr("[flow] file: "));
  EXPECT_THAT(message_of(write_case_keys("file = \"absent.vtk\"")),
              ::testing::HasSubstr("absent.vtk: no such file"));
}

// A series of VTK files (written as fibreflow writes its fields): the same
// field as the CSV series, value for value.
TEST_F(ImportedSeries, AVtkSeriesIsTheCsvSeries) {
  const PulsedChannel channel;
  const int n = 8;
  std::string vtk_files = "[";
  for (int k = 0; k < n; ++k) {
    NodalField field;
    for (int i = 0; i <= 20; ++i) field.x.push_back(1e-4 * i);
    for (int j = 0; j <= 10; ++j) field.y.push_back(channel.H * j / 10);
    field.u.resize(21, 11);
    field.v = Eigen::ArrayXXd::Zero(21, 11);
    for (int j = 0; j <= 10; ++j)
      for (int i = 0; i <= 20; ++i)
        field.u(i, j) = channel.u(field.y[j], channel.t0 + k * channel.T / n);
    const std::string name = "snapshot_" + std::to_string(k) + ".vtk";
    write_vtk_rectilinear(folder_ / name, field, "pulsed channel");
    vtk_files += (k ? ", \"" : "\"") + name + "\"";
  }
  vtk_files += "]";
  const std::string timing = "period = 0.02\nperiod_start = 0.003\n";
  const FlowPtr vtk = make_flow(read_case_file(write_case(vtk_files, timing)).flow);
  const FlowPtr csv = make_flow(read_case_file(write_case(series(channel, n), timing)).flow);
  for (int m = 0; m < 20; ++m) {
    const Vec2 x(0.3e-3 + 0.07e-3 * m, channel.H * (0.03 + 0.047 * m));
    const double t = channel.t0 + 0.0173 * m;
    EXPECT_NEAR(vtk->velocity(x, t).x(), csv->velocity(x, t).x(), 1e-12 * channel.U0);
  }
}

// A population over an imported series whose fields do not change in time
// (four copies of the slot flow, with its walls) is the population over the
// same field imported steady: each fibre starts at a phase drawn over the
// period, and from there it has the steady fibre's draw, outcome and time
// to its decision. The times agree to the integrator's tolerance, not to
// rounding: a series is unsteady to the integrator, which steps it from
// another start time (measured: within 3e-6 of the time; allowed 1e-5, ten
// times the relative tolerance).
TEST_F(ImportedSeries, APopulationOverAnUnchangingSeriesIsTheSteadyPopulation) {
  const std::string fibre =
      "[fibre]\nlength = 2.0e-3\ndiameter = 3.0e-5\nbending_stiffness = 4.4e-12\nmodes = 3\n";
  const std::string rest = "[initial]\nmidpoint = [-6e-3, 1.0e-3]\n[integrator]\nend_time = 0.1\n";
  const std::string population =
      "[population]\ncount = 12\nseed = 11\nrule = \"{}\"\n"
      "[population.length]\ndistribution = \"uniform\"\nmin = 0.4e-3\nmax = 3.0e-3\n"
      "[population.feed]\nband = [0.0, 0.3e-3]\n";
  const CaseDescription built_in = read_case_text(
      fibre +
          "[flow]\ntype = \"slot-channel\"\nfine_spacing = 0.05e-3\ncoarse_spacing = 0.4e-3\n"
          "chamber_depth = 3.5e-3\ncache_file = \"\"\n" +
          rest,
      (folder_ / "built_in.toml").string());
  const FlowPtr flow = make_flow(built_in.flow);
  const auto* field = dynamic_cast<const GriddedFlowField*>(flow.get());
  ASSERT_NE(field, nullptr);
  std::string files = "[";
  for (int k = 0; k < 4; ++k) {
    const std::string name = "slot_" + std::to_string(k) + ".vtk";
    write_vtk_rectilinear(folder_ / name, field->field(), "the slot flow");
    files += (k ? ", \"" : "\"") + name + "\"";
  }
  files += "]";
  std::string walls = "[walls]\nsegments = [\n";
  for (const WallSegment& w : slot_channel_walls(built_in.flow.slot()).segments) {
    std::string role = to_string(w.role);
    role = role.substr(0, role.size() - 5);  // "... wall"
    walls +=
        fmt::format("  {{start = [{:.17g}, {:.17g}], end = [{:.17g}, {:.17g}], role = \"{}\"}},\n",
                    w.start.x(), w.start.y(), w.end.x(), w.end.y(), role);
  }
  walls += "]\n";
  for (const char* rule : {"first-contact", "continued"}) {
    auto run = [&](const std::string& name, const std::string& flow_keys) {
      const fs::path file = folder_ / (name + ".toml");
      std::ofstream(file) << fibre << "[flow]\ntype = \"gridded\"\n"
                          << flow_keys << walls << rest
                          << fmt::format(fmt::runtime(population), rule);
      const fs::path out = folder_ / (name + "_" + rule);
      PopulationOptions options;
      options.threads = 1;
      run_population(read_case_file(file), out, options, nullptr);
      return read_fibre_rows(out / "fibres.csv");
    };
    const auto steady = run("steady", "file = \"slot_0.vtk\"\n");
    const auto series = run("series", "files = " + files + "\nperiod = 0.013\n");
    ASSERT_EQ(steady.size(), 12u);
    ASSERT_EQ(series.size(), 12u);
    int entered = 0, phases = 0;
    for (std::size_t k = 0; k < steady.size(); ++k) {
      for (int c = 0; c < 10; ++c) EXPECT_EQ(series[k][c], steady[k][c]) << rule << " fibre " << k;
      EXPECT_EQ(series[k][fibre_column::outcome], steady[k][fibre_column::outcome])
          << rule << " fibre " << k;
      const double phase = std::stod(series[k][10]);
      EXPECT_TRUE(phase >= 0.0 && phase < 0.013) << phase;
      phases += phase > 0.0;
      const double time = std::stod(steady[k][fibre_column::decision_time]);
      EXPECT_NEAR(std::stod(series[k][fibre_column::decision_time]) - phase, time, 1e-5 * time)
          << rule << " fibre " << k;
      entered += steady[k][fibre_column::outcome] == "enters";
    }
    // Both outcomes occur, and the series' fibres did start at their phases.
    EXPECT_GT(entered, 0) << rule;
    EXPECT_LT(entered, 12) << rule;
    EXPECT_GT(phases, 6) << rule;
  }
}

// `fibreflow probe`: the series' velocity at points and times, to the digit.
TEST_F(ImportedSeries, AProbeWritesTheFlowAtEachPointAndTime) {
  const PulsedChannel channel;
  const fs::path file = write_case(series(channel, 16), "period = 0.02\nperiod_start = 0.003\n");
  const FlowPtr flow = make_flow(read_case_file(file).flow);
  {
    std::ofstream out(folder_ / "points.csv");
    out << "# probe points\nt,x,y\n0.004,1e-3,2e-4\n0.0171,1.5e-3,6e-4\n\n1.25,0.2e-3,9e-4\n";
  }
  const std::vector<ProbePoint> points = read_probe_points(folder_ / "points.csv");
  ASSERT_EQ(points.size(), 3u);
  EXPECT_EQ(points[1].t, 0.0171);
  write_probe(*flow, points, folder_ / "velocity.csv");
  std::ifstream in(folder_ / "velocity.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "x,y,t,u,v");
  for (const ProbePoint& p : points) {
    ASSERT_TRUE(std::getline(in, line));
    std::stringstream cells(line);
    double values[5];
    char comma;
    cells >> values[0] >> comma >> values[1] >> comma >> values[2] >> comma >> values[3] >> comma >>
        values[4];
    const Vec2 u = flow->velocity({p.x, p.y}, p.t);
    EXPECT_EQ(values[0], p.x);
    EXPECT_EQ(values[2], p.t);
    EXPECT_EQ(values[3], u.x());  // round-trip precision
    EXPECT_EQ(values[4], u.y());
    EXPECT_NEAR(u.x(), channel.u(p.y, p.t), 2e-3 * channel.U0);
  }
  EXPECT_FALSE(std::getline(in, line));
  // A point where an analytic flow's formula overflows is refused, and no
  // file is written.
  const FlowPtr shear = make_flow(
      read_case_text("[fibre]\nlength = 3e-3\ndiameter = 3e-5\nbending_stiffness = 1e-11\n"
                     "[flow]\ntype = \"simple-shear\"\nshear_rate = 100.0\n"
                     "[integrator]\nend_time = 0.01\n",
                     "shear.toml")
          .flow);
  EXPECT_THROW(write_probe(*shear, {{0.0, 0.0, 0.0}, {1e308, 1e308, 0.0}}, folder_ / "far.csv"),
               InputError);
  EXPECT_FALSE(fs::exists(folder_ / "far.csv"));
}

TEST_F(ImportedSeries, AbsurdPeriodsAndUnitsAreRefusedNamingTheKey) {
  const PulsedChannel channel;
  const std::string files = series(channel, 4);
  auto message = [&](const std::string& extra) {
    try {
      read_case_file(write_case(files, extra));
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("period = 1e-300\n").find("[flow] period: must lie in [1e-6, 100] s"),
            std::string::npos);
  EXPECT_NE(message("period = 0.02\nlength_unit = 1e300\n")
                .find("[flow] length_unit: must lie in [1e-9, 1e3]"),
            std::string::npos);
  EXPECT_NE(message("period = 0.02\nvelocity_unit = 1e-20\n")
                .find("[flow] velocity_unit: must lie in [1e-9, 1e3]"),
            std::string::npos);
  EXPECT_EQ(message("period = 0.02\nlength_unit = 1e-3\n"), "accepted");
}

TEST_F(ImportedSeries, BadProbePointsAreRefusedWithFileAndLine) {
  auto message = [&](const std::string& text) {
    {
      std::ofstream out(folder_ / "points.csv");
      out << text;
    }
    try {
      read_probe_points(folder_ / "points.csv");
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_THAT(message(""), ::testing::HasSubstr("points.csv:1: no header line"));
  EXPECT_THAT(message("x,t\n1,2\n"), ::testing::HasSubstr("points.csv:1: no column 'y'"));
  EXPECT_THAT(message("x,y\n1,2\n3,nan\n"),
              ::testing::HasSubstr("points.csv:3: column 'y' is not a finite number: 'nan'"));
  EXPECT_THAT(message("x,y\n1,2,3\n"), ::testing::HasSubstr("points.csv:2: 3 fields"));
  EXPECT_THAT(message("x,y\n1,\n"), ::testing::HasSubstr("points.csv:2: 1 fields"));
  EXPECT_THAT(message("x,y\n# none\n"), ::testing::HasSubstr("no points"));
  EXPECT_THAT(message("x,y,x\n1,2,3\n"), ::testing::HasSubstr("'x' is named twice"));
  EXPECT_EQ(message("x,y\n1e-3,2e-4\n"), "accepted");
}

}  // namespace
}  // namespace fibreflow
