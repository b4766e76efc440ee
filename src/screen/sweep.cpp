#include "fibreflow/screen/sweep.hpp"

#include <fmt/format.h>
#include <functional>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <optional>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/base/parallel.hpp"
#include "fibreflow/io/output.hpp"
#include "fibreflow/io/toml_reader.hpp"
#include "fibreflow/screen/screening.hpp"
#include "screen/table_run.hpp"

namespace fibreflow {
namespace fs = std::filesystem;
namespace {

using detail::TableReader;

struct Parameter {
  std::string table, key;  // [table] key, or a top-level key when table is empty
  std::vector<toml::node_view<const toml::node>> values;
  std::vector<std::string> printed;  // the values as written in sweep.csv
};

/// [sweep], every point's case, and the flows they need (one per distinct
/// [flow] table, made once and shared).
class Sweep {
 public:
  explicit Sweep(const CaseDescription& c) : base_(c), source_(c.source.string()) {
    root_ = detail::parse_case_text(c.text, source_);
    nlohmann::ordered_json top_echo;
    // TableReader keeps a reference to the file name: a member, not a temporary.
    TableReader top(root_, "top level", source_, top_echo);
    auto in = top.table("sweep", true, echo_);
    mode_ = in->choice("mode", {"trajectory", "hfcrit"}, "trajectory");
    rule_ = in->choice("rule", contact_rule_names, c.contact.rule);
    if (mode_ == "hfcrit") {
      // Absent: per point, the lowest height at which the fibre fits, and
      // 1 mm or half the channel, whichever is lower.
      low_ = in->maybe_number("low");
      high_ = in->maybe_number("high");
      if (!low_) in->echo("low", "lowest fitting height");
      if (!high_) in->echo("high", "min(1 mm, channel_height / 2)");
      tolerance_ = in->positive_or("tolerance", 1e-6);
      const long scan = in->integer_or("scan", default_scan_points(c));
      if (scan < 2 || scan > 100000)
        in->fail("scan", fmt::format("must lie in [2, 100000], got {}", scan));
      scan_ = static_cast<int>(scan);
      // Checked here as far as the case's own fibre and channel say (the
      // defaults per point): a setting no point can use is refused, not
      // written as an empty row at every point.
      // (Not the base case's channel when the sweep varies it.)
      const bool channel_swept =
          static_cast<bool>(root_.at_path("sweep.values.flow.channel_height"));
      const double channel = c.flow.type() == FlowKind::slot_channel && !channel_swept
                                 ? c.flow.slot().channel_height
                                 : std::numeric_limits<double>::infinity();
      if (high_ && !(*high_ < channel))
        in->fail("high", fmt::format("{:g} m is not below the channel's height, {:g} m: no fibre "
                                     "starts there",
                                     *high_, channel));
      try {
        check_critical_height_search(low_ ? *low_ : 0.0,
                                     high_ ? *high_ : std::min(1.0e-3, 0.5 * channel), tolerance_,
                                     scan_);
      } catch (const InputError& error) {
        // The key the message is of: the tolerance, else the bound given.
        const std::string what = error.what();
        in->fail(what.find("tolerance") != std::string::npos ? "tolerance"
                 : high_ && !low_                            ? "high"
                                                             : "low",
                 what);
      }
    }
    const toml::node& values_node = in->require("values", "a table of key = [values]");
    const toml::table* values = values_node.as_table();
    if (!values) in->fail("values", "expected a table: [sweep.values] with table.key = [...]");
    auto add = [&](const std::string& table, const std::string& key, const toml::node& node) {
      const std::string name = table.empty() ? key : table + "." + key;
      const std::string where = fmt::format("{}:{}: [sweep.values] {}", c.source.string(),
                                            node.source().begin.line, name);
      const toml::array* array = node.as_array();
      if (!array || array->empty())
        throw InputError(where + ": expected a non-empty array of values");
      const std::string first_table = table.substr(0, table.find('.'));
      if (first_table == "sweep" || first_table == "population" || key == "sweep")
        throw InputError(where + ": only case settings can be swept");
      Parameter p{table, key, {}, {}};
      for (const toml::node& v : *array) {
        if (!(v.is_number() || v.is_string() || v.is_boolean()))
          throw InputError(where + ": values must be numbers, strings or booleans");
        p.values.emplace_back(v);
        if (v.is_number()) {
          p.printed.push_back(format_number(detail::numeric_value(v)));
        } else if (v.is_boolean()) {
          p.printed.push_back(v.as_boolean()->get() ? "true" : "false");
        } else {
          p.printed.push_back(detail::csv_field(v.as_string()->get()));
        }
      }
      parameters_.push_back(std::move(p));
    };
    // Keys at any depth: fibre.length, flow.pulse.period (the table path
    // dotted, then the key).
    std::function<void(const std::string&, const toml::table&)> walk =
        [&](const std::string& path, const toml::table& table) {
          for (const auto& [key, node] : table) {
            const std::string name(key.str());
            if (const toml::table* inner = node.as_table()) {
              walk(path.empty() ? name : path + "." + name, *inner);
            } else {
              add(path, name, node);
            }
          }
        };
    walk("", *values);
    if (parameters_.empty()) in->fail("values", "name at least one key to sweep");
    points_ = 1;
    for (const Parameter& p : parameters_) {
      points_ *= static_cast<long>(p.values.size());
      if (points_ > 100000)
        in->fail("values", "more than 10^5 points: split the sweep, or use a population");
    }
    in->finish();
    // The case each point changes: without [sweep], whose value arrays
    // (root_ keeps them; the parameters view them) would be copied into
    // every point's case.
    point_root_ = root_;
    point_root_.erase("sweep");
    echo_["values"] = nlohmann::ordered_json::object();
    for (const Parameter& p : parameters_)
      echo_["values"][p.table.empty() ? p.key : p.table + "." + p.key] = p.printed;
  }

  long points() const { return points_; }
  int flows() const { return static_cast<int>(flow_specs_.size()); }
  const nlohmann::ordered_json& echo() const { return echo_; }
  const std::string& mode() const { return mode_; }

  /// Reads every point's case, so that a bad value stops the sweep before
  /// work, and notes which of the distinct flows each point has. The cases
  /// are not kept (10^5 of them would take gigabytes): a point's is read
  /// again when it runs. A slot channel whose accept chamber is left to
  /// follow the fibre is one flow for every fibre length, its chamber deep
  /// enough for the longest (as a population's): not a field per length.
  /// Throws Interrupted on a signal.
  void check_points() {
    std::map<std::string, int> seen;
    point_flow_.assign(static_cast<std::size_t>(points_), 0);
    for (long i = 0; i < points_; ++i) {
      if (i % 64 == 0) check_interrupt("while reading the sweep's points");
      const CaseDescription c = point_case(i);
      nlohmann::ordered_json flow = c.echo["flow"];
      const bool shared_chamber = follows_fibre(c.flow);
      if (shared_chamber) flow.erase("chamber_depth");
      const auto [at, added] = seen.emplace(flow.dump(), static_cast<int>(flow_specs_.size()));
      if (added) {
        flow_specs_.push_back(c.flow);
      } else if (shared_chamber) {
        double& depth = flow_specs_[static_cast<std::size_t>(at->second)].slot().chamber_depth;
        depth = std::max(depth, c.flow.slot().chamber_depth);
      }
      point_flow_[static_cast<std::size_t>(i)] = at->second;
    }
  }

  std::size_t parameter_count() const { return parameters_.size(); }

  /// Makes each distinct flow once (slot solves, field imports).
  void make_flows() {
    flows_.clear();
    for (const FlowSpec& spec : flow_specs_) {
      check_interrupt("while making the sweep's flows");
      flows_.push_back(make_flow(spec));
    }
  }

  std::string header() const {
    std::string h = "index";
    for (const Parameter& p : parameters_)
      h += "," + (p.table.empty() ? p.key : p.table + "." + p.key);
    if (mode_ == "hfcrit")
      return h + ",height_reference,critical_height_m,lowest_passing_height_m,trials,note";
    return h +
           ",start_height_m,outcome,decision_time_s,wall,rhs_evaluations,"
           "max_deflection_over_length,end_X_m,end_Y_m,end_phi_rad,note";
  }

  /// What is wrong with a kept sweep.csv row of point `index` (its swept
  /// values against the point's own, its outcome and numbers), or "".
  std::string check_row(long index, const std::vector<std::string>& row) const {
    const std::vector<std::size_t> digits = value_indices(index);
    for (std::size_t k = 0; k < parameters_.size(); ++k) {
      const Parameter& p = parameters_[k];
      if (row[k + 1] != p.printed[digits[k]])
        return fmt::format("{} is {}, but point {} has {}",
                           p.table.empty() ? p.key : p.table + "." + p.key, row[k + 1], index,
                           p.printed[digits[k]]);
    }
    const std::size_t first = parameters_.size() + 1;
    auto number_or_empty = [&](std::size_t k) {
      if (row[k].empty()) return true;
      char* end = nullptr;
      const double value = std::strtod(row[k].c_str(), &end);
      return *end == '\0' && std::isfinite(value);
    };
    if (mode_ == "hfcrit") {
      for (std::size_t k = first + 1; k < first + 4; ++k)
        if (!number_or_empty(k))
          return fmt::format("column {} holds '{}', not a number", k + 1, row[k]);
      return {};
    }
    static const std::vector<std::string> outcomes = {
        "enters",  "passes",  "corner",  "other-wall", "left-domain",   "out-of-time",
        "stalled", "stapled", "cleared", "re-entered", "invalid-start", "failed"};
    const std::string& outcome = row[first + 1];
    if (std::find(outcomes.begin(), outcomes.end(), outcome) == outcomes.end())
      return fmt::format("outcome '{}' is not one fibreflow writes", outcome);
    for (std::size_t k : {first, first + 2, first + 4, first + 5, first + 6, first + 7, first + 8})
      if (!number_or_empty(k))
        return fmt::format("column {} holds '{}', not a number", k + 1, row[k]);
    // Counts are whole and not negative, deflections not negative.
    for (std::size_t k : {first + 4, first + 5}) {
      const double value = row[k].empty() ? 0.0 : std::strtod(row[k].c_str(), nullptr);
      if (value < 0.0 || (k == first + 4 && value != std::floor(value)))
        return fmt::format("column {} holds '{}', not {}", k + 1, row[k],
                           k == first + 4 ? "a whole count >= 0" : "a number >= 0");
    }
    if (!is_trial_wall_name(row[first + 3]))
      return fmt::format("wall '{}' is not one fibreflow writes", row[first + 3]);
    return {};
  }

  SweepRow run_point(long index) const {
    CaseDescription c = point_case(index);
    const std::size_t which =
        static_cast<std::size_t>(point_flow_.at(static_cast<std::size_t>(index)));
    const FlowPtr& flow = flows_.at(which);
    if (follows_fibre(c.flow)) {
      // The shared flow's chamber, as deep as the sweep's longest fibre needs.
      c.flow.slot().chamber_depth = flow_specs_.at(which).slot().chamber_depth;
      c.echo["flow"]["chamber_depth"] = c.flow.slot().chamber_depth;
    }
    SweepRow row;
    row.index = index;
    row.hfcrit = mode_ == "hfcrit";
    const std::vector<std::size_t> digits = value_indices(index);
    for (std::size_t k = 0; k < parameters_.size(); ++k)
      row.values.push_back(parameters_[k].printed[digits[k]]);
    // The point's scenario: its walls are made here, outside the trials'
    // error handling (a gridded field whose walls do not close it ends the
    // sweep, as in a run).
    const Scenario scenario(c, flow);
    if (row.hfcrit) {
      row.height_reference = to_string(c.contact.height_reference);
      try {
        const double low = low_ ? *low_ : default_search_low(scenario);
        const double high = high_ ? *high_
                                  : std::min(1.0e-3, c.flow.type() == FlowKind::slot_channel
                                                         ? 0.5 * c.flow.slot().channel_height
                                                         : 1.0e-3);
        const CriticalHeight h =
            find_critical_height(scenario, low, high, tolerance_, scan_, {}, rule_);
        row.critical_height = h.critical_height;
        row.lowest_passing = h.lowest_passing;
        row.trials = static_cast<long>(h.trials.size());
      } catch (const Error& error) {
        // No bracket at this point (enters from nowhere, or from everywhere),
        // or a trial whose integration failed: a result of the sweep, not
        // its end (interrupts still end it).
        if (dynamic_cast<const Interrupted*>(&error)) throw;
        row.note = error.what();
      }
      return row;
    }
    TrialResult t;
    try {
      t = run_screening_trial(scenario, rule_);
    } catch (const InputError& error) {
      // The fibre cannot start here (touching a wall, outside the fluid).
      row.outcome = "invalid-start";
      row.note = error.what();
      return row;
    } catch (const NumericalFailure& error) {
      row.outcome = "failed";
      row.note = error.what();
      return row;
    }
    row.outcome = to_string(t.outcome);
    row.start_height = t.height;
    row.time = t.time;
    row.wall = t.wall;
    row.rhs_evaluations = t.rhs_evaluations;
    row.max_deflection_over_length = t.max_deflection_over_length;
    row.end_x = t.end_placement(0);
    row.end_y = t.end_placement(1);
    row.end_phi = t.end_placement(2);
    return row;
  }

 private:
  /// A slot channel whose accept chamber's depth the case leaves to the fibre.
  static bool follows_fibre(const FlowSpec& flow) {
    return flow.type() == FlowKind::slot_channel && !flow.slot().chamber_depth_given;
  }

  /// Point `index`'s value of each parameter, the last varying fastest.
  std::vector<std::size_t> value_indices(long index) const {
    std::vector<std::size_t> digits(parameters_.size());
    for (std::size_t k = parameters_.size(); k-- > 0;) {
      const long n = static_cast<long>(parameters_[k].values.size());
      digits[k] = static_cast<std::size_t>(index % n);
      index /= n;
    }
    return digits;
  }

  CaseDescription point_case(long index) const {
    toml::table root = point_root_;
    std::string assignments;
    const std::vector<std::size_t> digits = value_indices(index);
    for (std::size_t k = 0; k < parameters_.size(); ++k) {
      const Parameter& p = parameters_[k];
      const toml::node& value = *p.values[digits[k]].node();
      // Down the table path (flow.pulse: [flow] then its [flow.pulse]),
      // making the tables the case leaves out.
      toml::table* table = &root;
      std::size_t from = 0;
      while (!p.table.empty() && from <= p.table.size()) {
        const std::size_t dot = p.table.find('.', from);
        const std::string part =
            p.table.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
        if (!table->contains(part)) table->insert(part, toml::table{});
        table = (*table)[part].as_table();
        if (!table)
          throw InputError(fmt::format("{}: [sweep.values] {}: [{}] is not a table",
                                       base_.source.string(), p.key, p.table));
        if (dot == std::string::npos) break;
        from = dot + 1;
      }
      value.visit([&](const auto& v) { table->insert_or_assign(p.key, v); });
      // Each value with the line of [sweep.values] it comes from.
      const auto line = value.source().begin.line;
      assignments += fmt::format("{}{}{} = {}{}", assignments.empty() ? "" : ", ",
                                 p.table.empty() ? "" : p.table + ".", p.key, p.printed[digits[k]],
                                 line > 0 ? fmt::format(" at {}:{}", source_, line) : "");
    }
    try {
      // Without its text: the points need only what was read.
      return detail::read_case_table(root, base_.source.string());
    } catch (const InputError& error) {
      throw InputError(fmt::format("[sweep] point {} ({}): {}", index, assignments, error.what()));
    }
  }

  const CaseDescription& base_;
  std::string source_;
  toml::table root_;
  toml::table point_root_;  // root_ without [sweep]
  nlohmann::ordered_json echo_;
  std::string mode_;
  ContactRule rule_ = ContactRule::first_contact;
  std::optional<double> low_, high_;
  double tolerance_ = 0.0;
  int scan_ = 12;
  std::vector<Parameter> parameters_;
  long points_ = 0;
  std::vector<FlowSpec> flow_specs_;  // the distinct flows
  std::vector<int> point_flow_;       // each point's, in flow_specs_
  std::vector<FlowPtr> flows_;        // made from flow_specs_
};

}  // namespace

std::string format_row(const SweepRow& row) {
  auto number = [](double value) {
    return std::isnan(value) ? std::string() : fmt::format("{}", value);
  };
  auto count = [](long value) { return value < 0 ? std::string() : std::to_string(value); };
  std::string line = std::to_string(row.index);
  for (const std::string& value : row.values) line += "," + value;
  if (row.hfcrit)
    return line + fmt::format(",{},{},{},{},{}", row.height_reference, number(row.critical_height),
                              number(row.lowest_passing), count(row.trials),
                              detail::csv_field(row.note));
  return line + fmt::format(",{},{},{},{},{},{},{},{},{},{}", number(row.start_height), row.outcome,
                            number(row.time), detail::csv_field(row.wall),
                            count(row.rhs_evaluations), number(row.max_deflection_over_length),
                            number(row.end_x), number(row.end_y), number(row.end_phi),
                            detail::csv_field(row.note));
}

long check_sweep(const CaseDescription& description) {
  Sweep sweep(description);
  sweep.check_points();
  return sweep.points();
}

SweepReport run_sweep(const CaseDescription& c, const fs::path& folder, const SweepOptions& options,
                      const Ranks* ranks) {
  Sweep sweep(c);
  nlohmann::ordered_json inputs = c.echo;
  inputs["sweep"] = sweep.echo();
  detail::TableRun run(folder, "sweep.csv", sweep.header(), sweep.points(), inputs, "sweep",
                       options.resume, ranks, options.threads);
  SweepReport report;
  report.points = sweep.points();
  report.threads = run.threads();
  report.ranks = run.ranks();
  report.resumed_from = run.first();
  try {
    sweep.check_points();
    sweep.make_flows();
  } catch (...) {
    run.abandon();
    throw;
  }
  run.check_kept_rows(
      [&](long index, const std::vector<std::string>& row) { return sweep.check_row(index, row); });
  run.summary()["files"] = {"sweep.csv"};
  run.summary()["mode"] = sweep.mode();
  run.summary()["flows"] = sweep.flows();
  report.flows = sweep.flows();
  run.start();
  report.run_now = run.run([&](long index) { return format_row(sweep.run_point(index)); }, "points",
                           options.progress);
  report.wall_time = run.summary().value("wall_time_s", 0.0);
  if (run.root()) {
    // A sweep of which no point gave a result (every H_fcrit search
    // without a bracket, every trial unable to start or failed) is no
    // result: said, not left as a table of notes with status 0.
    const std::size_t first = sweep.parameter_count() + 1;
    long results = 0, invalid = 0;
    for (const auto& row : detail::read_table_rows(run.table_path())) {
      if (sweep.mode() == "hfcrit") {
        results += row.size() > first + 1 && !row[first + 1].empty();
      } else if (row.size() > first + 1) {
        const std::string& outcome = row[first + 1];
        invalid += outcome == "invalid-start";
        results += outcome != "invalid-start" && outcome != "failed";
      }
    }
    if (results == 0 && report.points > 0) {
      const std::string reason = fmt::format(
          "none of the {} points gave a result (see the note column of sweep.csv)", report.points);
      run.summary()["failure"] = {{"reason", reason}};
      run.complete("undecided");
      throw Error(fmt::format("sweep: {}", reason), invalid == report.points
                                                        ? ExitStatus::input_error
                                                        : ExitStatus::numerical_failure);
    }
  }
  run.complete();
  report.status = "completed";
  return report;
}

}  // namespace fibreflow
