// Populations: counter-based draws, distributions, curl index, the feed's
// flux weighting, Wilson intervals and the passage ratio's definition.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/random.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/sweep.hpp"

namespace fibreflow {
namespace {

constexpr double pi = std::numbers::pi;

TEST(CounterRandom, DrawsArePureFunctionsOfSeedIndexStreamAndAttempt) {
  const CounterRandom a(42, 7), b(42, 7), c(42, 8), d(43, 7);
  EXPECT_EQ(a.uniform(3, 1), b.uniform(3, 1));
  EXPECT_NE(a.uniform(3, 1), c.uniform(3, 1));
  EXPECT_NE(a.uniform(3, 1), d.uniform(3, 1));
  EXPECT_NE(a.uniform(3, 1), a.uniform(4, 1));
  EXPECT_NE(a.uniform(3, 1), a.uniform(3, 2));
}

TEST(CounterRandom, UniformAndNormalMomentsMatchWithinFiveStandardErrors) {
  // N = 200 000: the mean of U(0,1) has standard error sqrt(1/12/N) = 6.5e-4,
  // of N(0,1) 2.2e-3; the variance of N(0,1) about sqrt(2/N) = 3.2e-3.
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const CounterRandom r(1, static_cast<std::uint64_t>(i));
    const double u = r.uniform(0), z = r.normal(1);
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 5 * 6.5e-4);
  EXPECT_NEAR(sn / n, 0.0, 5 * 2.2e-3);
  EXPECT_NEAR(sn2 / n - (sn / n) * (sn / n), 1.0, 5 * 3.2e-3);
}

TEST(Distribution, LogNormalHasTheRequestedMeanAndSpread) {
  Distribution d;
  d.kind = Distribution::Kind::lognormal;
  d.mean = 2.0e-3;
  d.sd = 0.8e-3;
  d.min = 0.0;
  const int n = 100000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = d.sample(CounterRandom(9, static_cast<std::uint64_t>(i)), 0);
    s += x;
    s2 += x * x;
  }
  const double mean = s / n, sd = std::sqrt(s2 / n - mean * mean);
  // Standard error of the mean sd/sqrt(N) = 2.5e-6 m; of the sd about 2 %
  // of its 5 standard errors for this skewed law.
  EXPECT_NEAR(mean, 2.0e-3, 5 * 2.5e-6);
  EXPECT_NEAR(sd, 0.8e-3, 0.02 * 0.8e-3);
}

TEST(Distribution, TruncatedNormalStaysWithinItsBounds) {
  Distribution d;
  d.kind = Distribution::Kind::normal;
  d.mean = 1.0;
  d.sd = 1.0;
  d.min = 0.5;
  d.max = 1.2;
  for (int i = 0; i < 5000; ++i) {
    const double x = d.sample(CounterRandom(3, static_cast<std::uint64_t>(i)), 2);
    ASSERT_GT(x, 0.5);
    ASSERT_LT(x, 1.2);
  }
}

TEST(Distribution, MeasuredClassesAreDrawnInProportionToTheirCounts) {
  Distribution d;
  d.kind = Distribution::Kind::table;
  d.lower = {0.5e-3, 1.0e-3, 2.0e-3};
  d.upper = {1.0e-3, 2.0e-3, 4.0e-3};
  d.weight = {1.0, 3.0, 0.0};  // an empty class is never drawn
  const int n = 40000;
  int in_first = 0;
  for (int i = 0; i < n; ++i) {
    const double x = d.sample(CounterRandom(5, static_cast<std::uint64_t>(i)), 0);
    ASSERT_GE(x, 0.5e-3);
    ASSERT_LT(x, 2.0e-3);
    in_first += x < 1.0e-3;
  }
  // Binomial: p = 1/4, standard error sqrt(p (1 - p) / N) = 2.2e-3.
  EXPECT_NEAR(static_cast<double>(in_first) / n, 0.25, 5 * 2.2e-3);
}

TEST(CurlIndex, CircularArcFormulaAndInverse) {
  // L / chord - 1 = (alpha/2) / sin(alpha/2) - 1.
  EXPECT_NEAR(curl_index_of_arc(pi / 3), (pi / 6) / 0.5 - 1.0, 1e-15);
  EXPECT_NEAR(curl_index_of_arc(pi), pi / 2 - 1.0, 1e-15);
  EXPECT_NEAR(curl_index_of_arc(1e-6), 1e-12 / 24, 1e-20);  // small-angle series
  for (double alpha : {0.0, 1e-3, 0.3, 1.0, 2.5, pi})
    EXPECT_NEAR(arc_angle_of_curl_index(curl_index_of_arc(alpha)), alpha, 1e-9);
}

TEST(Wilson, IntervalsMatchTheClosedForm) {
  // Wilson 95 % intervals: 0 of 10 -> [0, 0.2775]; 5 of 10 -> [0.2366, 0.7634].
  auto [a0, b0] = wilson_interval(0, 10);
  EXPECT_NEAR(a0, 0.0, 1e-12);
  EXPECT_NEAR(b0, 0.27753, 1e-4);
  // None or all entering: the ends are 0 and 1 exactly (not a rounding off).
  for (long n : {1L, 7L, 10L, 333L, 4000L, 123457L}) {
    EXPECT_EQ(wilson_interval(0, n).first, 0.0) << n;
    EXPECT_EQ(wilson_interval(n, n).second, 1.0) << n;
  }
  auto [a5, b5] = wilson_interval(5, 10);
  EXPECT_NEAR(a5, 0.23659, 1e-4);
  EXPECT_NEAR(b5, 0.76341, 1e-4);
}

TEST(Passage, RatioIsTheEnteringFractionOverTheFluxFraction) {
  // 100 fed, 20 enter, the slot takes 20 % of the band's flux: P = 1.
  std::vector<std::vector<std::string>> rows;
  for (int i = 0; i < 100; ++i) {
    std::vector<std::string> row(fibre_column::count, "0");
    row[fibre_column::length] = "0.002";
    row[fibre_column::curl_index] = "0.01";
    row[fibre_column::bending_stiffness] = "1e-12";
    row[fibre_column::outcome] = i < 20 ? "enters" : (i < 90 ? "passes" : "out-of-time");
    rows.push_back(row);
  }
  PopulationSpec spec;
  const std::vector<PassageRow> table = passage_table(rows, spec, 0.2);
  ASSERT_EQ(table.size(), 1u);  // nothing varies: the "all" row only
  EXPECT_EQ(table[0].fed, 100);
  EXPECT_EQ(table[0].entered, 20);
  EXPECT_EQ(table[0].not_entered, 70);
  EXPECT_EQ(table[0].undecided, 10);
  EXPECT_DOUBLE_EQ(table[0].ratio, 1.0);
  const auto [low, high] = wilson_interval(20, 100);
  EXPECT_DOUBLE_EQ(table[0].ratio_low, low / 0.2);
  EXPECT_DOUBLE_EQ(table[0].ratio_high, high / 0.2);
}

TEST(Passage, AClassTableWithAGapKeepsEachClasssBounds) {
  // Classes 0.5-1 mm and 2-3 mm: passage.csv's length classes are those
  // two and the empty gap between them, not 0.5-2 and 2-3 mm.
  std::vector<std::vector<std::string>> rows;
  for (const char* length : {"0.0007", "0.0008", "0.0025"}) {
    std::vector<std::string> row(fibre_column::count, "0");
    row[fibre_column::length] = length;
    row[fibre_column::curl_index] = "0";
    row[fibre_column::bending_stiffness] = "1e-12";
    row[fibre_column::outcome] = "passes";
    rows.push_back(row);
  }
  PopulationSpec spec;
  spec.length.kind = Distribution::Kind::table;
  spec.length.lower = {0.5e-3, 2.0e-3};
  spec.length.upper = {1.0e-3, 3.0e-3};
  spec.length.weight = {1.0, 1.0};
  const std::vector<PassageRow> table = passage_table(rows, spec, 0.2);
  std::vector<PassageRow> lengths;
  for (const PassageRow& row : table)
    if (row.group == "length") lengths.push_back(row);
  ASSERT_EQ(lengths.size(), 3u);
  EXPECT_DOUBLE_EQ(lengths[0].lower, 0.5e-3);
  EXPECT_DOUBLE_EQ(lengths[0].upper, 1.0e-3);
  EXPECT_EQ(lengths[0].fed, 2);
  EXPECT_EQ(lengths[1].fed, 0);  // the gap
  EXPECT_DOUBLE_EQ(lengths[2].lower, 2.0e-3);
  EXPECT_EQ(lengths[2].fed, 1);
}

TEST(Passage, AnInvalidDrawIsFedInAllButInNoClass) {
  // Found by a probe: invalid draws, written with length 0, stretched the
  // automatic length classes down to 0 and made a class of their own.
  std::vector<std::vector<std::string>> rows;
  for (int i = 0; i < 10; ++i) {
    // Every column "0" (the curl index too), then the length, EI, outcome.
    const bool valid = i >= 2;
    const std::string length = valid ? fmt::format("{}", 2.3e-3 + 1e-5 * i) : std::string("0");
    const std::string outcome = valid ? (i % 2 ? "enters" : "passes") : "invalid-draw";
    std::vector<std::string> row(fibre_column::count, "0");
    row[fibre_column::length] = length;
    row[fibre_column::bending_stiffness] = "1e-12";
    row[fibre_column::outcome] = outcome;
    rows.push_back(row);
  }
  PopulationSpec spec;
  spec.length.kind = Distribution::Kind::normal;
  spec.length.mean = 2e-3;
  spec.length.sd = 1e-4;
  const std::vector<PassageRow> table = passage_table(rows, spec, 0.2);
  EXPECT_EQ(table.front().fed, 10);
  EXPECT_EQ(table.front().undecided, 2);
  long in_classes = 0;
  for (const PassageRow& row : table)
    if (row.group == "length") {
      EXPECT_GE(row.lower, 2.3e-3 - 1e-12) << "a class reaching down to the invalid draws";
      in_classes += row.fed;
    }
  EXPECT_EQ(in_classes, 8);
}

const char* feed_case = R"([fibre]
length = 0.01e-3
diameter = 1.0e-6
bending_stiffness = 1.0e-12
modes = 1
[flow]
type = "slot-channel"
fine_spacing = 0.05e-3
coarse_spacing = 0.2e-3
cache_file = ""
[initial]
midpoint = [-10.25e-3, 1.0e-3]
[integrator]
end_time = 0.01
[population]
count = 6000
[population.feed]
heights = "HEIGHTS"
)";

TEST(Population, FluxWeightedHeightsFollowTheDevelopedProfile) {
  // Upstream of the slot the inflow is developed: u ~ y (H - y), so
  // flux-weighted heights have mean H/2 and variance H^2/20 (uniform ones
  // H^2/12). Short fibres (L = H/200) are depleted near the walls by under
  // 1 % of the variance. N = 6000: standard error of the mean about
  // H/sqrt(20 N) = 0.0065 H; of the variance at most 1.2 % (uniform), so
  // 7 % is five standard errors and the depletion.
  const double H = 2.0e-3;
  for (const std::string heights : {"flux", "uniform"}) {
    std::string text = feed_case;
    text.replace(text.find("HEIGHTS"), 7, heights);
    const CaseDescription c = read_case_text(text, "feed.toml");
    const Population population(c, read_population_spec(c));
    double s = 0, s2 = 0;
    const int n = 6000;
    for (long i = 0; i < n; ++i) {
      FibreDraw draw;
      population.fibre_case(i, draw);
      s += draw.start_height;
      s2 += draw.start_height * draw.start_height;
    }
    const double mean = s / n, variance = s2 / n - mean * mean;
    const double expected_variance = heights == "flux" ? H * H / 20 : H * H / 12;
    EXPECT_NEAR(mean, H / 2, 5 * 0.0065 * H) << heights;
    EXPECT_NEAR(variance / expected_variance, 1.0, 0.07) << heights;
  }
}

TEST(Population, AFibreRowDoesNotDependOnTheOrderFibresAreRun) {
  std::string text = feed_case;
  text.replace(text.find("HEIGHTS"), 7, "flux");
  const CaseDescription c = read_case_text(text, "feed.toml");
  const Population population(c, read_population_spec(c));
  std::vector<std::string> forward, backward(4);
  for (long i = 0; i < 4; ++i) forward.push_back(population.run_fibre(i));
  for (long i = 3; i >= 0; --i) backward[static_cast<std::size_t>(i)] = population.run_fibre(i);
  EXPECT_EQ(forward, backward);
}

TEST(Population, TheNamedColumnsAreTheHeaders) {
  const std::string header = Population::csv_header();
  std::vector<std::string> names;
  std::size_t from = 0;
  for (std::size_t comma; (comma = header.find(',', from)) != std::string::npos; from = comma + 1)
    names.push_back(header.substr(from, comma - from));
  names.push_back(header.substr(from));
  ASSERT_EQ(static_cast<int>(names.size()), fibre_column::count);
  EXPECT_EQ(names[fibre_column::length], "length_m");
  EXPECT_EQ(names[fibre_column::curl_index], "curl_index");
  EXPECT_EQ(names[fibre_column::bending_stiffness], "bending_stiffness_N_m2");
  EXPECT_EQ(names[fibre_column::outcome], "outcome");
  EXPECT_EQ(names[fibre_column::decision_time], "decision_time_s");
  EXPECT_EQ(names[fibre_column::wall], "wall");
  EXPECT_EQ(names[fibre_column::rhs_evaluations], "rhs_evaluations");
  EXPECT_EQ(names[fibre_column::deflection], "max_deflection_over_length");
}

TEST(Population, InAPulsatingFlowTheStartPhaseIsUniformOverThePeriod) {
  // A foil pulse of period 20 ms: each fibre starts at a phase drawn from
  // its own stream, uniform over [0, T) (2000 draws: each quarter holds
  // 500 +- 4.4 standard deviations of 19.4), its run as long as the
  // case's; in steady flow every fibre starts at the case's start time.
  std::string text = feed_case;
  text.replace(text.find("HEIGHTS"), 7, "flux");
  const CaseDescription steady = read_case_text(text, "feed.toml");
  text.replace(text.find("[initial]"), 9,
               "[flow.pulse]\nkind = \"foil\"\nperiod = 0.02\npulse_width = 0.004\n"
               "peak_suction = 3\nbackflush_fraction = 0.5\n[initial]");
  const CaseDescription pulsed = read_case_text(text, "pulse.toml");
  const Population population(pulsed, read_population_spec(pulsed));
  int quarters[4] = {0, 0, 0, 0};
  for (long i = 0; i < 2000; ++i) {
    FibreDraw draw;
    const CaseDescription c = population.fibre_case(i, draw).description();
    ASSERT_GE(draw.start_time, 0.0);
    ASSERT_LT(draw.start_time, 0.02);
    EXPECT_EQ(c.start_time, draw.start_time);
    EXPECT_NEAR(c.end_time - c.start_time, pulsed.end_time - pulsed.start_time, 1e-15);
    ++quarters[static_cast<int>(draw.start_time / 0.005)];
  }
  for (const int q : quarters) EXPECT_NEAR(q, 500, 85);
  const Population still(steady, read_population_spec(steady));
  FibreDraw draw;
  still.fibre_case(7, draw);
  EXPECT_EQ(draw.start_time, steady.start_time);
}

TEST(Distribution, ClassTablesTakeAByteOrderMarkAndRefuseAmbiguousColumns) {
  // A spreadsheet's export: a UTF-8 byte-order mark before the header is
  // read; two count columns, a repeated edge and negative lengths are
  // refused with the file's line.
  auto read = [](const std::string& table) {
    const std::filesystem::path file = std::filesystem::temp_directory_path() / "classes.csv";
    {
      std::ofstream out(file, std::ios::binary);
      out << table;
    }
    std::string text = feed_case;
    text.replace(text.find("HEIGHTS"), 7, "flux");
    text += "[population.length]\ndistribution = \"table\"\nfile = \"" + file.string() + "\"\n";
    try {
      const CaseDescription c = read_case_text(text, "classes.toml");
      const PopulationSpec spec = read_population_spec(c);
      return fmt::format("{} classes", spec.length.lower.size());
    } catch (const InputError& error) {
      return std::string(error.what());
    }
  };
  EXPECT_EQ(read("\xEF\xBB\xBFlower_mm,upper_mm,count\n1,2,5\n2,3,5\n"), "2 classes");
  EXPECT_NE(read("lower_mm,upper_mm,count,weight\n1,2,5,1\n")
                .find("classes.csv:1: two columns "
                      "give the class's count"),
            std::string::npos);
  EXPECT_NE(
      read("lower_mm,upper_mm,lower_um,count\n1,2,1000,5\n").find("classes.csv:1: two columns"),
      std::string::npos);
  EXPECT_NE(
      read("lower_mm,upper_mm,count\n-1,2,5\n").find("classes.csv:2: a class of negative lengths"),
      std::string::npos);
  // A row wider than the header, and a hexadecimal number (found by a
  // probe: both were read).
  EXPECT_NE(
      read("lower_mm,upper_mm,count\n1,2,5,7\n").find("classes.csv:2: 4 fields, the header has 3"),
      std::string::npos);
  EXPECT_NE(
      read("lower_mm,upper_mm,count\n1,2,0x10\n").find("classes.csv:2: '0x10' is not a finite"),
      std::string::npos);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(Population, DistributionsThatCanDrawAbsurdFibresAreRefusedUpFront) {
  // A uniform length up to 1 km, and a stiffness tied to length that
  // reaches E = 1e20 Pa on the longest fibre: refused before any fibre runs,
  // naming the sub-table.
  auto error_of = [](const std::string& population) {
    std::string text = feed_case;
    text.replace(text.find("HEIGHTS"), 7, "flux");
    try {
      const CaseDescription c = read_case_text(text + population, "absurd.toml");
      read_population_spec(c);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(error_of("[population.length]\ndistribution = \"uniform\"\nmin = 1e-3\nmax = 1e3\n")
                .find("[population] length: draws lengths in [0.001, 1000] m"),
            std::string::npos);
  EXPECT_NE(error_of("[population.length]\ndistribution = \"uniform\"\nmin = 1e-5\nmax = 1e-1\n"
                     "[population.bending_stiffness]\nvalue = 1e-12\ntied_to_length = true\n"
                     "exponent = 8.0\nreference_length = 1e-5\n")
                .find("bending_stiffness: draws stiffnesses up to"),
            std::string::npos);
  // A tie beyond a double (found by a probe: EI = inf, or 0, for every
  // fibre, and the case passed the range check).
  for (const char* exponent : {"50.0", "-50.0"})
    EXPECT_NE(error_of(std::string("[population.bending_stiffness]\nvalue = 4e-12\n"
                                   "tied_to_length = true\nexponent = ") +
                       exponent + "\nreference_length = 1e-12\n")
                  .find("beyond a double: check exponent and reference_length"),
              std::string::npos)
        << exponent;
  // Arcs up to a semicircle for the modal model with a mode (its first mode
  // would have no restoring force), as the case reader refuses one.
  EXPECT_NE(error_of("[population.arc_angle_deg]\ndistribution = \"uniform\"\nmin = 0\n"
                     "max = 180\n")
                .find("arc_angle_deg: a 180 deg arc leaves the modal model's first bending mode"),
            std::string::npos)
      << error_of("[population.arc_angle_deg]\ndistribution = \"uniform\"\nmin = 0\nmax = 180\n");
  EXPECT_EQ(error_of("[population.arc_angle_deg]\ndistribution = \"uniform\"\nmin = 0\n"
                     "max = 179.5\n"),
            "accepted");
}

TEST(Population, ClassesAndOrientationsItCannotUseAreRefused) {
  // Found by a probe: an empty class list, classes of a stiffness that is
  // not drawn, and orientation_deg beside uniform orientations were each
  // accepted and silently left out.
  auto error_of = [](const std::string& population) {
    std::string text = feed_case;
    text.replace(text.find("HEIGHTS"), 7, "flux");
    try {
      read_population_spec(read_case_text(text + population, "classes.toml"));
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  const std::string lengths =
      "[population.length]\ndistribution = \"uniform\"\nmin = 5e-6\nmax = 2e-5\n";
  EXPECT_EQ(error_of(lengths + "[population.classes]\nlength = [5e-6, 1e-5, 2e-5]\n"), "accepted");
  EXPECT_NE(error_of(lengths + "[population.classes]\nlength = []\n")
                .find("[population.classes] length: give at least 2 edges"),
            std::string::npos);
  EXPECT_NE(error_of(lengths + "[population.classes]\nbending_stiffness = [1e-13, 1e-11]\n")
                .find("bending_stiffness: the population does not draw its bending_stiffness"),
            std::string::npos);
  EXPECT_NE(error_of("orientation_deg = 30.0\n")
                .find("[population.feed] orientation_deg: is for orientation = \"fixed\""),
            std::string::npos);
  EXPECT_EQ(error_of("orientation = \"fixed\"\norientation_deg = 30.0\n"), "accepted");
}

TEST(Distribution, ClassCountsThatWouldOverflowAreDrawnInProportion) {
  // Three classes of 1e308 each: their sum overflows a double, yet each must
  // be drawn a third of the time (within five standard errors).
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "huge_counts.csv";
  {
    std::ofstream out(file);
    out << "lower_mm,upper_mm,count\n1,2,1e308\n2,3,1e308\n3,4,1e308\n";
  }
  std::string text = feed_case;
  text.replace(text.find("HEIGHTS"), 7, "flux");
  text += "[population.length]\ndistribution = \"table\"\nfile = \"" + file.string() + "\"\n";
  const CaseDescription c = read_case_text(text, "huge.toml");
  const PopulationSpec spec = read_population_spec(c);
  int counts[3] = {0, 0, 0};
  const int n = 3000;
  for (long i = 0; i < n; ++i) {
    const double L = spec.length.sample(CounterRandom(5, static_cast<std::uint64_t>(i)), 0);
    ++counts[std::clamp(static_cast<int>((L - 1e-3) / 1e-3), 0, 2)];
  }
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(counts[k], n / 3.0, 5.0 * std::sqrt(n * 2.0 / 9.0)) << k;
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace fibreflow

namespace fibreflow {
namespace {

TEST(SweepRows, ARowIsFormattedAsSweepCsvHoldsIt) {
  // A point's result is a struct; sweep.csv's row is its formatting, with
  // the numbers of a point that has none (an invalid start, no bracket)
  // left empty and a note made one CSV field (its commas blanked).
  SweepRow trial;
  trial.index = 3;
  trial.values = {"0.001", "\"kraft\""};
  trial.outcome = "enters";
  trial.start_height = 2.5e-4;
  trial.time = 0.0125;
  trial.wall = "slot-upstream-wall";
  trial.rhs_evaluations = 812;
  trial.max_deflection_over_length = 0.01;
  trial.end_x = -1e-4;
  trial.end_y = -5e-4;
  trial.end_phi = 1.5;
  EXPECT_EQ(format_row(trial),
            "3,0.001,\"kraft\",0.00025,enters,0.0125,slot-upstream-wall,812,0.01,-0.0001,-0.0005,"
            "1.5,");
  SweepRow invalid;
  invalid.index = 4;
  invalid.values = {"0.002"};
  invalid.outcome = "invalid-start";
  invalid.note = "touches the wall, at x = 1";
  EXPECT_EQ(format_row(invalid), "4,0.002,,invalid-start,,,,,,,,touches the wall  at x = 1");
  SweepRow search;
  search.hfcrit = true;
  search.index = 0;
  search.values = {"30"};
  search.height_reference = "centroid";
  search.critical_height = 4e-4;
  search.lowest_passing = 4.5e-4;
  search.trials = 17;
  EXPECT_EQ(format_row(search), "0,30,centroid,0.0004,0.00045,17,");
  search.critical_height = search.lowest_passing = SweepRow::none;
  search.trials = -1;
  search.note = "no bracket";
  EXPECT_EQ(format_row(search), "0,30,centroid,,,,no bracket");
}

}  // namespace
}  // namespace fibreflow
