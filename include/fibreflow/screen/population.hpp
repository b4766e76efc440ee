// Fibre populations (docs/population.md): a pulp fed to the screen, one
// random fibre at a time, and the fraction of each kind that enters the slot.
//
// A population is a case file with a [population] table: the case gives the
// flow, walls, integrator and every fibre setting that is not sampled; the
// table gives the number of fibres, the seed, the contact rule, the
// distributions of length, rest shape, stiffness and diameter, and the feed
// (starting band, flux-weighted heights, orientations). Fibre i's draws
// depend only on (seed, i) (random.hpp), so results are the same for any
// thread count, rank count, and after a resume.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fibreflow/base/random.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/screening.hpp"

namespace fibreflow {

/// One sampled quantity's distribution.
struct Distribution {
  enum class Kind { fixed, uniform, normal, lognormal, table };
  Kind kind = Kind::fixed;
  double value = 0.0;  // fixed
  /// uniform: the interval; normal, lognormal: truncation (redrawn outside).
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  double mean = 0.0;  // normal, lognormal: of the quantity itself
  double sd = 0.0;
  /// table: classes [lower, upper) with weights (counts); drawn by class,
  /// then uniformly within it.
  std::vector<double> lower, upper, weight;
  std::filesystem::path file;  // table: where it was read from

  /// The draw of `random`'s `stream` (redraws, by attempt, outside
  /// [min, max]). Throws InputError if 1000 draws all fall outside.
  double sample(const CounterRandom& random, std::uint32_t stream) const;
  bool varies() const { return kind != Kind::fixed; }
};

/// Curl index (L / l_end_to_end - 1) of a circular arc of angle alpha (rad),
/// and its inverse (alpha in [0, pi]; curl index in [0, pi/2 - 1]).
/// A measured distribution, as a fibre analyser exports it: CSV with columns
/// lower_<unit>, upper_<unit> and count (or weight, or fraction), one class a
/// row; units m, mm or um for lengths (`is_length`), else the quantity's own.
/// Weights come back relative to the largest. Throws InputError naming the
/// file and line.
Distribution read_class_table(const std::filesystem::path& file, bool is_length);

double curl_index_of_arc(double arc_angle);
double arc_angle_of_curl_index(double curl_index);

struct PopulationSpec {
  long count = 0;
  std::uint64_t seed = 1;
  ContactRule rule = ContactRule::first_contact;
  Distribution length;             // m
  Distribution diameter;           // m
  Distribution bending_stiffness;  // N m^2 (before the tie to length)
  bool shape_by_curl_index = false;
  Distribution shape;  // arc angle (deg), or curl index
  /// [population] gives arc_angle_deg or curl_index: every fibre is a
  /// circular arc drawn so. Without them a fibre keeps the case's rest
  /// shape (a rod's arcs, kinks or traced shape too), scaled to its length.
  bool shape_given = false;
  /// EI = drawn EI (L / reference_length)^exponent when tied to length.
  bool stiffness_tied_to_length = false;
  double stiffness_exponent = 0.0;
  double stiffness_reference_length = 0.0;  // m
  // The feed: midpoint heights above the slotted wall in [band_low,
  // band_high], weighted by the flow's u there ("flux") or not ("uniform");
  // orientations uniform over a full turn, or fixed.
  double band_low = 0.0;   // m
  double band_high = 0.0;  // m
  bool flux_weighted = true;
  bool orientation_uniform = true;
  double orientation = 0.0;  // rad, when fixed
  double start_x = 0.0;      // m: the midpoint's x at the start
  int max_placement_draws = 1000;
  /// Class edges for passage.csv (empty: automatic).
  std::vector<double> length_classes, curl_classes, stiffness_classes;
  /// The [population] table as read (SI), for the summary.
  nlohmann::ordered_json echo;
};

/// Reads [population] of a case read by read_case_file. Throws InputError
/// naming file, line, table and key.
PopulationSpec read_population_spec(const CaseDescription& description);

/// One fibre's draw: parameters and start.
/// The columns of fibres.csv (Population::csv_header()) read back: by the
/// passage table and the resume's row check.
namespace fibre_column {
inline constexpr int length = 1, curl_index = 3, bending_stiffness = 4, outcome = 11,
                     decision_time = 12, wall = 13, rhs_evaluations = 14, deflection = 15;
inline constexpr int count = 19;
}  // namespace fibre_column

struct FibreDraw {
  long index = 0;
  double length = 0.0, diameter = 0.0, bending_stiffness = 0.0;
  double arc_angle = 0.0;  // rad
  double curl_index = 0.0;
  double start_x = 0.0, start_height = 0.0;  // m (height above the slotted wall)
  double orientation = 0.0;                  // rad
  int placement_draws = 0;                   // placements drawn until one cleared every wall
  double start_time = 0.0;  // s: the case's, or in a pulsating flow a phase drawn over the period
};

/// One fibre's fibres.csv row: its draw and what the screen decided.
struct FibreRow {
  FibreDraw draw;
  /// A ContactOutcome's name, or "invalid-draw" (no valid fibre or
  /// placement) or "failed" (the integration failed).
  std::string outcome;
  double time = 0.0;  // the decision's (or end, or failure) time (s)
  std::string wall;
  long rhs_evaluations = 0;
  double max_deflection_over_length = 0.0;
  /// The centroid's height above the entrance when it reached the slot,
  /// and the streamline it arrived on (Population::arrival_streamline);
  /// NaN when it never did.
  double arrival_height = std::numeric_limits<double>::quiet_NaN();
  double arrival_streamline = std::numeric_limits<double>::quiet_NaN();
  /// ";"-separated flags, or the reason of an invalid draw or a failure.
  std::string warnings;
};

/// The population's shared, read-only state: the case, its flow (solved or
/// read once), walls, screen, and the feed's flux table.
class Population {
 public:
  Population(CaseDescription description, PopulationSpec spec);
  const PopulationSpec& spec() const { return spec_; }
  const CaseDescription& base_case() const { return base_; }
  /// The scenario of fibre i: the base scenario with its drawn fibre,
  /// start time and placement (redrawn until it clears every wall).
  Scenario fibre_case(long index, FibreDraw& draw) const;
  /// Draws and runs fibre i. Thread-safe.
  FibreRow run(long index) const;
  /// A row as fibres.csv holds it (csv_header's columns).
  static std::string format_row(const FibreRow& row);
  /// format_row(run(index)).
  std::string run_fibre(long index) const;
  /// Fluid fluxes (m^2/s per unit depth): into the slot, and through the
  /// feed band at start_x.
  double slot_flux() const { return slot_flux_; }
  double band_flux() const { return band_flux_; }
  const FlowPtr& flow() const { return flow_; }

  static std::string csv_header();
  /// The draw's columns of fibres.csv (index to placement_draws).
  static std::string draw_fields(const FibreDraw& draw);
  /// What is wrong with a kept fibres.csv row of fibre `index` (its draw
  /// columns against the fibre's redraw, its outcome and numbers), or ""
  /// (used by --resume).
  std::string check_row(long index, const std::vector<std::string>& row) const;
  /// The streamline a fibre of `length` arrived on: the fluid flux between
  /// the slotted wall and its centroid's arrival height (m above the
  /// entrance) at x = (slot's upstream edge) - length, over the slot's
  /// flux. Below 1: a streamline that enters the slot.
  double arrival_streamline(double length, double height) const;

 private:
  double sample_height(const CounterRandom& random, std::uint32_t attempt) const;

  CaseDescription base_;
  /// The base case built once (flow and walls shared by every fibre).
  std::shared_ptr<const Scenario> scenario_;
  PopulationSpec spec_;
  FlowPtr flow_;
  Walls walls_;
  double entrance_y_ = 0.0;
  std::vector<double> height_table_, cumulative_flux_;  // the band's flux CDF
  double slot_flux_ = 0.0, band_flux_ = 0.0;
  double upstream_edge_ = 0.0;  // the slot's upstream edge (m)
};

/// One passage.csv row: a class of fibres and how many entered.
struct PassageRow {
  std::string group;  // all | length | curl | stiffness
  double lower = 0.0, upper = 0.0;
  std::string unit;
  long fed = 0, entered = 0;
  long not_entered = 0;   // decided against the slot: passed over it, corner, the channel's outlet
  long stapled = 0;       // held across the slot's downstream edge (not entered)
  long undecided = 0;     // out of time, stalled, failed: counted as fed, not as entered
  double fraction = 0.0;  // entered / fed
  double ratio = 0.0, ratio_low = 0.0, ratio_high = 0.0;  // P and its 95 % interval
};

/// The Wilson score interval of k successes in n trials at z (1.96: 95 %).
std::pair<double, double> wilson_interval(long k, long n, double z = 1.959963984540054);

/// passage.csv from the rows of fibres.csv (parsed back; numbers round-trip).
std::vector<PassageRow> passage_table(const std::vector<std::vector<std::string>>& rows,
                                      const PopulationSpec& spec, double flux_ratio);
/// The same from a source that visits every row, called twice (automatic
/// class edges first, then the counts), so that no row is held: memory does
/// not grow with the population. `outcome_counts`, if given, receives each
/// outcome's count.
using RowVisitor = std::function<void(const std::vector<std::string>&)>;
using RowSource = std::function<void(const RowVisitor&)>;
std::vector<PassageRow> passage_table(const RowSource& source, const PopulationSpec& spec,
                                      double flux_ratio,
                                      std::map<std::string, long>* outcome_counts = nullptr);

}  // namespace fibreflow

namespace fibreflow {

class Ranks;

struct PopulationOptions {
  int threads = 0;      // 0: default_threads (all cores over the job's ranks here)
  bool resume = false;  // continue the population already in the folder
  /// Called on rank 0 now and then with (fibres done, fibres in all).
  std::function<void(long, long)> progress;
};

struct PopulationReport {
  std::string status;  // completed | interrupted
  long fibres = 0, run_now = 0, resumed_from = 0;
  long entered = 0, undecided = 0;
  double passage_ratio = 0.0;
  double wall_time = 0.0;  // s
  int threads = 1, ranks = 1;
};

/// Runs the population of a case with [population] into `folder`
/// (docs/outputs.md#populations): fibres.csv row by row in index order,
/// then passage.csv and summary.json. With `resume`, the fibres already in
/// fibres.csv are kept and only the rest are run; the final files equal an
/// uninterrupted run's. On SIGINT or SIGTERM the fibres finished in order
/// are kept, the summary says "interrupted" and Interrupted is thrown. Under
/// MPI (`ranks` of more than one process) every rank computes and rank 0
/// writes; call it on every rank.
PopulationReport run_population(const CaseDescription& description,
                                const std::filesystem::path& folder,
                                const PopulationOptions& options, const Ranks* ranks);

/// fibres.csv's rows (without the header), for passage_table and tests.
std::vector<std::vector<std::string>> read_fibre_rows(const std::filesystem::path& path);
/// Visits fibres.csv's rows one at a time (without the header).
void for_each_fibre_row(const std::filesystem::path& path, const RowVisitor& visit);

}  // namespace fibreflow
