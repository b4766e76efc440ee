// Outputs of a run: files, columns with units, VTK series, summary, and
// what a failed run leaves behind.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/driver/simulation.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/io/output.hpp"

namespace fibreflow {
namespace {
namespace fs = std::filesystem;

const std::string small_case = R"([case]
name = "output-test"
[fibre]
length = 3.0e-3
diameter = 3.0e-5
bending_stiffness = 1.0e-11
arc_angle_deg = 30.0
modes = 2
[flow]
type = "planar-extension"
strain_rate = 100.0
[initial]
orientation_deg = 30.0
[integrator]
end_time = 0.002
[output]
interval = 0.0005
shape_times = [0.0, 0.001, 0.002]
shape_points = 5
)";

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> lines_of(const fs::path& path) {
  std::vector<std::string> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class OutputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("fibreflow-test-" +
               std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }
  fs::path folder_;
};

TEST_F(OutputTest, RunWritesSeriesShapesVtkAndSummary) {
  const CaseDescription c = read_case_text(small_case, "small.toml");
  const RunReport report = run_case(c, folder_, {});
  EXPECT_EQ(report.status, "completed");

  const auto series = lines_of(folder_ / "time_series.csv");
  ASSERT_EQ(series.size(), 1u + 5u);  // header + t = 0, 0.5, 1, 1.5, 2 ms
  EXPECT_EQ(series[0],
            "time_s,X_m,Y_m,phi_rad,eta_1_m,eta_2_m,midpoint_deflection_m,centroid_x_m,"
            "centroid_y_m,orientation_rad,elastic_energy_J,step_size_s");
  EXPECT_EQ(series[5].substr(0, 6), "0.002,");
  for (const auto& row : series) EXPECT_EQ(std::count(row.begin(), row.end(), ','), 11) << row;

  const auto shapes = lines_of(folder_ / "shapes.csv");
  EXPECT_EQ(shapes.size(), 1u + 3u * 5u);
  EXPECT_EQ(shapes[0], "time_s,point,s_m,x_m,y_m,deflection_m");

  const std::string pvd = read_text(folder_ / "shapes.pvd");
  EXPECT_NE(pvd.find(R"(<DataSet timestep="0.001" part="0" file="shapes/shape_00001.vtp"/>)"),
            std::string::npos);
  const std::string vtp = read_text(folder_ / "shapes" / "shape_00002.vtp");
  EXPECT_NE(vtp.find(R"(<Piece NumberOfPoints="5" NumberOfLines="1">)"), std::string::npos);
  EXPECT_NE(vtp.find("</VTKFile>"), std::string::npos);

  const auto summary = nlohmann::json::parse(read_text(folder_ / "summary.json"));
  EXPECT_EQ(summary["status"], "completed");
  EXPECT_EQ(summary["inputs"]["fibre"]["modes"], 2);
  EXPECT_EQ(summary["integrator"]["method"], "rodas4");
  EXPECT_GT(summary["statistics"]["rhs_evaluations"].get<long>(), 0);
  EXPECT_GT(summary["statistics"]["accepted_steps"].get<long>(), 0);
  EXPECT_TRUE(summary["statistics"].contains("wall_time_s"));
  // rodas4 on the fibre: every Jacobian is the model's own.
  EXPECT_GT(summary["statistics"]["jacobian_evaluations"].get<long>(), 0);
  EXPECT_EQ(summary["statistics"]["analytic_jacobians"],
            summary["statistics"]["jacobian_evaluations"]);
  EXPECT_GE(summary["statistics"]["output_wall_time_s"].get<double>(), 0.0);
  EXPECT_LE(summary["statistics"]["integration_wall_time_s"].get<double>(),
            summary["statistics"]["wall_time_s"].get<double>());
  EXPECT_DOUBLE_EQ(summary["last_output"]["time_s"].get<double>(), 0.002);
  for (const auto& entry : fs::directory_iterator(folder_))
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
  EXPECT_FALSE(fs::exists(folder_ / ".fibreflow.lock"));
}

TEST_F(OutputTest, ATrajectoryKeptInMemoryIsTheCsvValueForValue) {
  // RunOptions::trajectory: the time series and shapes as the run wrote
  // them, the same columns and every value the double its CSV decimal reads
  // back to (shortest round-trip formatting), bitwise.
  const CaseDescription c = read_case_text(small_case, "small.toml");
  Trajectory trajectory;
  RunOptions options;
  options.trajectory = &trajectory;
  ASSERT_EQ(run_case(c, folder_, options).status, "completed");
  auto check = [](const NumericTable& table, const fs::path& file) {
    const std::vector<std::string> lines = lines_of(file);
    ASSERT_EQ(table.rows() + 1, lines.size()) << file;
    std::string header;
    for (const std::string& name : table.columns) header += (header.empty() ? "" : ",") + name;
    EXPECT_EQ(header, lines[0]) << file;
    for (std::size_t r = 0; r < table.rows(); ++r) {
      std::stringstream row(lines[r + 1]);
      std::string cell;
      for (std::size_t k = 0; std::getline(row, cell, ','); ++k)
        EXPECT_EQ(std::strtod(cell.c_str(), nullptr), table.values[r * table.columns.size() + k])
            << file << " row " << r << " column " << table.columns[k];
    }
  };
  check(trajectory.time_series, folder_ / "time_series.csv");
  check(trajectory.shapes, folder_ / "shapes.csv");
  EXPECT_EQ(trajectory.time_series.rows(), 5u);
  EXPECT_EQ(trajectory.shapes.rows(), 15u);
}

TEST_F(OutputTest, ExistingOutputFolderIsRefusedUnlessOverwriting) {
  const CaseDescription c = read_case_text(small_case, "small.toml");
  run_case(c, folder_, {});
  try {
    run_case(c, folder_, {});
    FAIL() << "second run into the same folder was not refused";
  } catch (const OutputError& error) {
    EXPECT_NE(std::string(error.what()).find("exists and is not empty"), std::string::npos);
    EXPECT_EQ(error.status(), ExitStatus::output_error);
  }
  RunOptions overwrite;
  overwrite.overwrite = true;
  EXPECT_EQ(run_case(c, folder_, overwrite).status, "completed");
  // Overwriting removes what an earlier run wrote and nothing else: a run
  // with fewer shapes leaves no shape file of the earlier one, a
  // population's table is not left beside it, and a user's file stays.
  std::ofstream(folder_ / "fibres.csv") << "index\n";
  std::ofstream(folder_ / "notes.txt") << "mine\n";
  std::ofstream(folder_ / "shapes" / "mine.txt") << "mine\n";
  CaseDescription fewer = read_case_text(small_case, "small.toml");
  fewer.output.shape_times = {0.0};
  EXPECT_EQ(run_case(fewer, folder_, overwrite).status, "completed");
  EXPECT_TRUE(fs::exists(folder_ / "shapes" / "shape_00000.vtp"));
  EXPECT_FALSE(fs::exists(folder_ / "shapes" / "shape_00001.vtp"));
  EXPECT_FALSE(fs::exists(folder_ / "fibres.csv"));
  EXPECT_TRUE(fs::exists(folder_ / "notes.txt"));
  EXPECT_TRUE(fs::exists(folder_ / "shapes" / "mine.txt"));
  // A run that fails before it writes leaves no earlier summary behind.
  CaseDescription failing = c;
  failing.fibre.length = -1.0;
  EXPECT_ANY_THROW(run_case(failing, folder_, overwrite));
  EXPECT_FALSE(fs::exists(folder_ / "summary.json"));
}

TEST_F(OutputTest, AClaimedFolderIsRefusedToASecondClaim) {
  // flock belongs to the open file: a second claim is refused even from the
  // same process (two threads of one population), and the first claim's
  // end frees the folder for a claim that allows existing content.
  {
    const OutputFolder first(folder_, false);
    EXPECT_TRUE(fs::exists(folder_ / ".fibreflow.lock"));
    EXPECT_THROW(OutputFolder(folder_, false), OutputError);
    try {
      const OutputFolder second(folder_, true);
      FAIL() << "a held folder was claimed twice";
    } catch (const OutputError& error) {
      EXPECT_NE(std::string(error.what()).find("in use by another fibreflow run"),
                std::string::npos);
    }
  }
  EXPECT_FALSE(fs::exists(folder_ / ".fibreflow.lock"));
  EXPECT_NO_THROW(OutputFolder(folder_, true));
  // A claim that wrote nothing removes the folder it made.
  {
    OutputFolder made(folder_ / "new", false);
    made.abandon();
  }
  EXPECT_FALSE(fs::exists(folder_ / "new"));
}

TEST_F(OutputTest, AFailedWriteCutsTheFileBackToItsLastWholeLine) {
  // A file size limit makes write() stop part-way through a flush (as a full
  // disk does): the file must end at the last whole line, and the error say
  // so. Run in a child process, so the limit binds nothing else.
  fs::create_directories(folder_);
  const fs::path path = folder_ / "rows.csv";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{1000, 1000};
    setrlimit(RLIMIT_FSIZE, &limit);
    LineFile file(path);
    const std::string row(99, 'x');  // 100 bytes a line with '\n'
    for (int k = 0; k < 7; ++k) file.write_line(row);
    file.flush();  // 700 bytes
    for (int k = 0; k < 5; ++k) file.write_line(row);
    try {
      file.flush();  // 1200 bytes: stops at the limit
    } catch (const OutputError& error) {
      const bool says_so =
          std::string(error.what()).find("ends at its last whole row") != std::string::npos;
      _exit(says_so && file.size() == 700 ? 0 : 2);
    }
    _exit(1);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: no error; 2: wrong message or size";
  EXPECT_EQ(fs::file_size(path), 700u);
  const std::string text = read_text(path);
  EXPECT_EQ(text.back(), '\n');
}

TEST_F(OutputTest, AnInterruptEndsTheRunWithAnInterruptedSummary) {
  const CaseDescription c = read_case_text(small_case, "small.toml");
  request_interrupt(SIGTERM);
  try {
    run_case(c, folder_, {});
    reset_interrupt();
    FAIL() << "the run did not notice the interrupt";
  } catch (const Interrupted& interrupt) {
    reset_interrupt();
    EXPECT_EQ(static_cast<int>(interrupt.status()), 143);
  }
  const auto summary = nlohmann::json::parse(read_text(folder_ / "summary.json"));
  EXPECT_EQ(summary["status"], "interrupted");
  EXPECT_EQ(summary["interrupted"]["signal"], "SIGTERM");
  // Noticed at the first output (t = 0), before any step.
  EXPECT_GE(summary["interrupted"]["time_s"].get<double>(), 0.0);
  EXPECT_FALSE(fs::exists(folder_ / ".fibreflow.lock"));
}

TEST_F(OutputTest, NumericalFailureKeepsOutputAndSaysSoInTheSummary) {
  // A stiff case on the explicit method with a step budget it cannot meet.
  std::string text = small_case;
  text.replace(text.find("end_time = 0.002"), 16,
               "end_time = 0.002\nmethod = \"cash-karp54\"\nmax_steps = 40\n"
               "relative_tolerance = 1e-10\nabsolute_tolerance = 1e-12");
  text.replace(text.find("modes = 2"), 9, "modes = 8");
  text.replace(text.find("interval = 0.0005"), 17, "interval = 0.00001");
  const CaseDescription c = read_case_text(text, "failing.toml");
  try {
    run_case(c, folder_, {});
    FAIL() << "the step budget was not enforced";
  } catch (const NumericalFailure& failure) {
    EXPECT_GT(failure.time(), 0.0);
    EXPECT_LT(failure.time(), 0.002);
    EXPECT_EQ(failure.state().size(), 11u);
  }
  const auto summary = nlohmann::json::parse(read_text(folder_ / "summary.json"));
  EXPECT_EQ(summary["status"], "failed");
  EXPECT_NE(summary["failure"]["reason"].get<std::string>().find("max_steps"), std::string::npos);
  EXPECT_GT(summary["failure"]["time_s"].get<double>(), 0.0);
  // The statistics are those up to the failure: the 40 steps of the budget.
  EXPECT_GE(summary["statistics"]["accepted_steps"].get<long>(), 40);
  EXPECT_GT(summary["statistics"]["rhs_evaluations"].get<long>(), 40);
  const auto series = lines_of(folder_ / "time_series.csv");
  EXPECT_GT(series.size(), 1u);    // rows written before the failure are kept
  EXPECT_LT(series.size(), 201u);  // and the run did not pretend to finish
  EXPECT_EQ(summary["time_series_rows"].get<std::size_t>(), series.size() - 1);
  const std::string raw = read_text(folder_ / "time_series.csv");
  EXPECT_EQ(raw.back(), '\n');  // whole rows only
}

}  // namespace
}  // namespace fibreflow
