#include "fibreflow/screen/population.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>

#include "fibreflow/base/csv.hpp"
#include "fibreflow/base/errors.hpp"
#include "fibreflow/contact/contact.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/io/output.hpp"
#include "fibreflow/io/ranges.hpp"
#include "fibreflow/io/toml_reader.hpp"
#include "screen/table_run.hpp"

namespace fibreflow {

namespace {

using detail::degree;
using detail::pi;
using detail::TableReader;

// One random stream per sampled quantity (random.hpp).
enum Stream : std::uint32_t {
  length_stream,
  shape_stream,
  stiffness_stream,
  diameter_stream,
  height_stream,
  orientation_stream,
  phase_stream
};

/// The suffix of a table column (lower_mm) as a factor to the quantity's unit.
double unit_factor(const std::string& suffix, bool is_length, const std::string& where) {
  if (suffix.empty()) return 1.0;
  if (is_length) {
    if (suffix == "m") return 1.0;
    if (suffix == "mm") return 1e-3;
    if (suffix == "um") return 1e-6;
  } else if (suffix == "deg" || suffix == "N_m2") {
    return 1.0;
  }
  throw InputError(fmt::format("{}: unknown unit '{}' in the column names ({})", where, suffix,
                               is_length ? "m, mm or um" : "the quantity's own unit"));
}

}  // namespace

Distribution read_class_table(const std::filesystem::path& path, bool is_length) {
  Distribution d;
  d.kind = Distribution::Kind::table;
  d.file = path;
  const std::string file = d.file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(d.file, ec))
    throw InputError(fmt::format("{}: not a regular file (the class table)", file));
  if (std::filesystem::file_size(d.file, ec) > 16u * 1024 * 1024)
    throw InputError(fmt::format("{}: larger than 16 MiB: not a class table", file));
  std::ifstream in(d.file, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open the class table", file));
  std::string line;
  int number = 0;
  int lower_column = -1, upper_column = -1, count_column = -1;
  std::size_t header_fields = 0;
  double lower_factor = 1.0, upper_factor = 1.0;
  while (std::getline(in, line)) {
    ++number;
    const std::string where = fmt::format("{}:{}", file, number);
    // A UTF-8 byte-order mark (spreadsheet exports) is not part of the text.
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string> fields = split_csv_fields(line);
    if (lower_column < 0) {  // the header
      auto once = [&](int& column, int k, const std::string& what) {
        if (column >= 0)
          throw InputError(fmt::format("{}: two columns give the {} ('{}' and '{}'): keep one",
                                       where, what, fields[column], fields[k]));
        column = k;
      };
      for (int k = 0; k < static_cast<int>(fields.size()); ++k) {
        const std::string& name = fields[k];
        auto suffix = [&](const std::string& stem) {
          return name.size() > stem.size() ? name.substr(stem.size() + 1) : std::string();
        };
        if (name.rfind("lower", 0) == 0) {
          once(lower_column, k, "class's lower edge");
          lower_factor = unit_factor(suffix("lower"), is_length, where);
        } else if (name.rfind("upper", 0) == 0) {
          once(upper_column, k, "class's upper edge");
          upper_factor = unit_factor(suffix("upper"), is_length, where);
        } else if (name == "count" || name == "weight" || name == "fraction") {
          once(count_column, k, "class's count");
        }
      }
      if (lower_column < 0 || upper_column < 0 || count_column < 0)
        throw InputError(fmt::format(
            "{}: the header must name columns lower_<unit>, upper_<unit> and count", where));
      header_fields = fields.size();
      continue;
    }
    if (fields.size() != header_fields)
      throw InputError(
          fmt::format("{}: {} fields, the header has {}", where, fields.size(), header_fields));
    auto number_at = [&](int column) {
      const std::string& text = fields[column];
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      // Decimal only: stod also reads hexadecimal (0x10 is 16).
      if (used != text.size() || text.empty() || !std::isfinite(value) ||
          text.find_first_of("xX") != std::string::npos)
        throw InputError(fmt::format("{}: '{}' is not a finite number", where, text));
      return value;
    };
    const double lower = number_at(lower_column) * lower_factor;
    const double upper = number_at(upper_column) * upper_factor;
    const double weight = number_at(count_column);
    if (!(upper > lower)) throw InputError(fmt::format("{}: need lower < upper", where));
    if (is_length && !(lower >= 0.0))
      throw InputError(fmt::format("{}: a class of negative lengths ({:g} m)", where, lower));
    if (!(weight >= 0.0)) throw InputError(fmt::format("{}: the count must be >= 0", where));
    if (!d.upper.empty() && lower < d.upper.back() - 1e-12 * std::abs(lower))
      throw InputError(fmt::format("{}: classes must be sorted and must not overlap", where));
    d.lower.push_back(lower);
    d.upper.push_back(upper);
    d.weight.push_back(weight);
  }
  // Counts relative to the largest, so that no sum of them can overflow
  // (three classes of 1e308 are a valid, if odd, table).
  double largest = 0.0;
  for (double w : d.weight) largest = std::max(largest, w);
  if (d.lower.empty() || !(largest > 0.0))
    throw InputError(fmt::format("{}: the class table holds no fibres", file));
  for (double& w : d.weight) w /= largest;
  d.min = d.lower.front();
  d.max = d.upper.back();
  return d;
}

namespace {

/// [population.<name>]: a distribution; absent, the fixed `fallback`.
Distribution read_distribution(TableReader& population, const std::string& name, double fallback,
                               bool is_length, const std::filesystem::path& base,
                               nlohmann::ordered_json& echo,
                               const std::function<void(TableReader&)>& extra = {}) {
  Distribution d;
  d.value = fallback;
  nlohmann::ordered_json table_echo;
  auto table = population.table(name, false, table_echo);
  if (!table) {
    echo[name] = {{"distribution", "fixed"}, {"value", fallback}};
    return d;
  }
  const std::string kind =
      table->choice("distribution", {"fixed", "uniform", "normal", "lognormal", "table"},
                    table->has("value") ? std::optional<std::string>("fixed") : std::nullopt);
  auto positive_unless = [&](const std::string& key, double v) {
    if (is_length && !(v > 0.0)) table->fail(key, fmt::format("must be positive, got {:g}", v));
  };
  if (kind == "fixed") {
    d.kind = Distribution::Kind::fixed;
    d.value = table->number("value", "the fixed value");
    positive_unless("value", d.value);
  } else if (kind == "uniform") {
    d.kind = Distribution::Kind::uniform;
    d.min = table->number("min", "the lower bound");
    d.max = table->number("max", "the upper bound");
    if (!(d.max > d.min)) table->fail("max", "must exceed min");
    positive_unless("min", d.min);
  } else if (kind == "normal" || kind == "lognormal") {
    d.kind = kind == "normal" ? Distribution::Kind::normal : Distribution::Kind::lognormal;
    d.mean = table->number("mean", "the mean");
    d.sd = table->number("sd", "the standard deviation");
    if (!(d.sd > 0.0)) table->fail("sd", fmt::format("must be positive, got {:g}", d.sd));
    if (kind == "lognormal" && !(d.mean > 0.0))
      table->fail("mean", "a log-normal quantity's mean must be positive");
    d.min = table->number_or("min", kind == "lognormal" || is_length ? 0.0 : -HUGE_VAL);
    d.max = table->number_or("max", HUGE_VAL);
    if (!(d.max > d.min)) table->fail("max", "must exceed min");
    if (is_length && !(d.min >= 0.0)) table->fail("min", "must be >= 0");
  } else {
    const toml::node& node = table->require("file", "the class table (CSV)");
    if (!node.is_string()) table->fail("file", "expected a string (a path)");
    const std::filesystem::path file = base / node.as_string()->get();
    table->echo("file", file.string());
    try {
      d = read_class_table(file, is_length);
    } catch (const InputError& error) {
      table->fail("file", error.what());
    }
    positive_unless("file", d.min);
  }
  if (extra) extra(*table);
  table->finish();
  echo[name] = table_echo;
  return d;
}

/// The values a distribution can draw, as far as bounded: [lo, hi], an
/// unbounded side infinite.
std::pair<double, double> reachable(const Distribution& d) {
  switch (d.kind) {
    case Distribution::Kind::fixed:
      return {d.value, d.value};
    case Distribution::Kind::table:
      return {d.lower.front(), d.upper.back()};
    case Distribution::Kind::lognormal:
      return {std::max(d.min, 0.0), d.max};
    default:
      return {d.min, d.max};
  }
}

/// A population is refused up front when its distributions can draw
/// fibres outside the physical ranges (ranges.hpp), bounded sides only: an
/// unbounded normal or log-normal tail is each fibre's own check.
void check_reachable_ranges(const PopulationSpec& spec, TableReader& in) {
  const auto [l_lo, l_hi] = reachable(spec.length);
  const auto [d_lo, d_hi] = reachable(spec.diameter);
  auto [e_lo, e_hi] = reachable(spec.bending_stiffness);
  if ((std::isfinite(l_lo) && l_lo > 0.0 && l_lo < ranges::min_length) ||
      (std::isfinite(l_hi) && l_hi > ranges::max_length))
    in.fail("length", fmt::format("draws lengths in [{:g}, {:g}] m, outside [{:g}, {:g}] m", l_lo,
                                  l_hi, ranges::min_length, ranges::max_length));
  if ((std::isfinite(d_lo) && d_lo > 0.0 && d_lo < ranges::min_diameter) ||
      (std::isfinite(d_hi) && d_hi > ranges::max_diameter))
    in.fail("diameter", fmt::format("draws diameters in [{:g}, {:g}] m, outside [{:g}, {:g}] m",
                                    d_lo, d_hi, ranges::min_diameter, ranges::max_diameter));
  if (spec.stiffness_tied_to_length) {
    // EI (L / L_ref)^n over the reachable lengths.
    const double a = std::pow(l_lo / spec.stiffness_reference_length, spec.stiffness_exponent);
    const double b = std::pow(l_hi / spec.stiffness_reference_length, spec.stiffness_exponent);
    // The tie beyond a double (it would draw EI = inf or 0 for every fibre)
    // at a bounded end of the lengths and of the stiffnesses.
    for (const auto& [length, factor] : {std::pair{l_lo, a}, std::pair{l_hi, b}})
      for (const double stiffness : {e_lo, e_hi})
        if (std::isfinite(length) && length > 0.0 && std::isfinite(stiffness) && stiffness > 0.0 &&
            !std::isnormal(stiffness * factor))
          in.fail("bending_stiffness",
                  fmt::format("tied to length, {:g} N m^2 (L / {:g} m)^{:g} at L = {:g} m is "
                              "{:g}, beyond a double: check exponent and reference_length",
                              stiffness, spec.stiffness_reference_length, spec.stiffness_exponent,
                              length, stiffness * factor));
    e_lo *= std::min(a, b);
    e_hi *= std::max(a, b);
  }
  // The stiffest fibre on the thinnest diameter, the softest on the
  // thickest: both moduli in range.
  const double stiffest = std::isfinite(e_hi) && std::isfinite(d_lo) && d_lo > 0.0
                              ? ranges::youngs_modulus(e_hi, d_lo)
                              : 0.0;
  const double softest = e_lo > 0.0 && std::isfinite(e_lo) && std::isfinite(d_hi)
                             ? ranges::youngs_modulus(e_lo, d_hi)
                             : ranges::min_modulus;
  if (stiffest > ranges::max_modulus || softest < ranges::min_modulus)
    in.fail("bending_stiffness",
            fmt::format("draws stiffnesses up to {:g} N m^2 (Young's modulus up to {:.3g} Pa) and "
                        "down to {:g} N m^2 ({:.3g} Pa) over the drawn diameters: outside [{:g}, "
                        "{:g}] Pa",
                        e_hi, stiffest, e_lo, softest, ranges::min_modulus, ranges::max_modulus));
}

}  // namespace

double Distribution::sample(const CounterRandom& random, std::uint32_t stream) const {
  for (std::uint32_t attempt = 0; attempt < 1000; ++attempt) {
    double x = value;
    switch (kind) {
      case Kind::fixed:
        return value;
      case Kind::uniform:
        return min + (max - min) * random.uniform(stream, attempt);
      case Kind::normal:
        x = mean + sd * random.normal(stream, attempt);
        break;
      case Kind::lognormal: {
        const double s2 = std::log1p((sd / mean) * (sd / mean));
        x = std::exp(std::log(mean) - 0.5 * s2 + std::sqrt(s2) * random.normal(stream, attempt));
        break;
      }
      case Kind::table: {
        double u1 = 0.0, u2 = 0.0;
        random.uniform_pair(stream, attempt, u1, u2);
        double total = 0.0;
        for (double w : weight) total += w;
        double target = u1 * total;
        std::size_t k = 0;
        while (k + 1 < weight.size() && target >= weight[k]) target -= weight[k++];
        while (weight[k] == 0.0 && k > 0) --k;  // rounding at the top: the last filled class
        return lower[k] + (upper[k] - lower[k]) * u2;
      }
    }
    if (x > min && x < max) return x;
  }
  throw InputError(
      fmt::format("[population] a {} distribution (mean {:g}, sd {:g}) drew 1000 values outside "
                  "({:g}, {:g}): widen min and max",
                  kind == Kind::normal ? "normal" : "log-normal", mean, sd, min, max));
}

double curl_index_of_arc(double arc_angle) {
  const double half = 0.5 * arc_angle;
  if (half < 1e-4) return half * half / 6.0 + 7.0 * half * half * half * half / 360.0;
  return half / std::sin(half) - 1.0;
}

double arc_angle_of_curl_index(double curl_index) {
  // Monotone on [0, pi]: bisection to the last bit.
  double low = 0.0, high = pi;
  for (int k = 0; k < 200 && high - low > 0.0; ++k) {
    const double mid = 0.5 * (low + high);
    if (mid <= low || mid >= high) break;
    (curl_index_of_arc(mid) < curl_index ? low : high) = mid;
  }
  return 0.5 * (low + high);
}

PopulationSpec read_population_spec(const CaseDescription& c) {
  const std::string source = c.source.string();
  const toml::table root = detail::parse_case_text(c.text, source);
  nlohmann::ordered_json top_echo;
  TableReader top(root, "top level", source, top_echo);
  PopulationSpec spec;
  nlohmann::ordered_json& echo = spec.echo;
  auto in = top.table("population", true, echo);
  const std::filesystem::path base = c.source.parent_path();
  const long count = in->integer_or("count", 100);
  if (count < 1 || count > 1000000000000L)
    in->fail("count", fmt::format("must lie in [1, 1e12], got {}", count));
  spec.count = count;
  const long seed = in->integer_or("seed", 1);
  if (seed < 0) in->fail("seed", fmt::format("must be >= 0, got {}", seed));
  spec.seed = static_cast<std::uint64_t>(seed);
  spec.rule = in->choice("rule", contact_rule_names, c.contact.rule);

  spec.length = read_distribution(*in, "length", c.fibre.length, true, base, echo);
  spec.diameter = read_distribution(*in, "diameter", c.fibre.diameter, true, base, echo);
  if (in->has("arc_angle_deg") && in->has("curl_index"))
    in->fail("curl_index", "give the rest shape as arc_angle_deg or curl_index, not both");
  spec.shape_by_curl_index = in->has("curl_index");
  spec.shape_given = in->has("curl_index") || in->has("arc_angle_deg");
  const double case_angle = c.fibre.curvature * c.fibre.length / degree;
  if (spec.shape_by_curl_index) {
    spec.shape = read_distribution(*in, "curl_index", curl_index_of_arc(case_angle * degree), false,
                                   base, echo);
    const double top_curl = curl_index_of_arc(pi);
    if (spec.shape.varies() ? (spec.shape.min < 0.0 || spec.shape.max > top_curl)
                            : (spec.shape.value < 0.0 || spec.shape.value > top_curl))
      in->fail("curl_index",
               fmt::format("a circular arc's curl index lies in [0, {:.6g}] (0 to 180 degrees): "
                           "set min and max within it",
                           top_curl));
  } else {
    spec.shape = read_distribution(*in, "arc_angle_deg", case_angle, false, base, echo);
    if (spec.shape.varies() ? (spec.shape.min < 0.0 || spec.shape.max > 180.0)
                            : (spec.shape.value < 0.0 || spec.shape.value > 180.0))
      in->fail("arc_angle_deg", "arc angles lie in [0, 180] degrees: set min and max within it");
  }
  if (spec.shape_given && !c.fibre.rod()) {
    // The modal model with modes refuses a near-semicircle (case file too).
    const double widest = spec.shape.varies() ? spec.shape.max : spec.shape.value;
    try {
      ModalArcModel::check_arc_angle(
          spec.shape_by_curl_index ? arc_angle_of_curl_index(widest) : widest * degree,
          c.fibre.modes());
    } catch (const InputError& error) {
      in->fail(spec.shape_by_curl_index ? "curl_index" : "arc_angle_deg", error.what());
    }
  }
  spec.bending_stiffness = read_distribution(
      *in, "bending_stiffness", c.fibre.bending_stiffness, false, base, echo,
      [&](TableReader& table) {
        spec.stiffness_tied_to_length = table.boolean_or("tied_to_length", false);
        if (spec.stiffness_tied_to_length) {
          spec.stiffness_exponent = table.number_or("exponent", 2.0);
          spec.stiffness_reference_length = table.positive_or("reference_length", c.fibre.length);
        }
      });
  // Draws lie strictly above min: min >= 0 keeps every stiffness positive.
  if (!(spec.bending_stiffness.varies() ? spec.bending_stiffness.min >= 0.0
                                        : spec.bending_stiffness.value > 0.0))
    in->fail("bending_stiffness", "stiffnesses must be positive: set min >= 0");
  check_reachable_ranges(spec, *in);

  // The feed.
  nlohmann::ordered_json feed_echo;
  auto feed = in->table("feed", false, feed_echo);
  static const toml::table empty;
  TableReader defaults(empty, "population.feed", source, feed_echo);
  TableReader& f = feed ? *feed : defaults;
  const bool slot = c.flow.type() == FlowKind::slot_channel;
  if (!slot && !f.has("band"))
    (feed ? f.fail_table("give band = [low, high]: midpoint heights above the slotted wall (m)")
          : in->fail_table("give [population.feed] band = [low, high] (m) for a flow without "
                           "a slot-channel geometry"));
  const Vec2 band = f.vector2_or("band", Vec2(0.0, slot ? c.flow.slot().channel_height : 0.0));
  if (!(band.y() > band.x())) f.fail("band", "need low < high");
  spec.band_low = band.x();
  spec.band_high = band.y();
  spec.flux_weighted = f.choice("heights", {"flux", "uniform"}, "flux") == "flux";
  spec.orientation_uniform = f.choice("orientation", {"uniform", "fixed"}, "uniform") == "uniform";
  if (spec.orientation_uniform && f.has("orientation_deg"))
    f.fail("orientation_deg",
           "is for orientation = \"fixed\"; the orientations are drawn uniformly over a turn");
  spec.orientation = f.number_or("orientation_deg", c.initial.placement(2) / degree) * degree;
  angle_in_range(f, "orientation_deg", spec.orientation / degree);
  spec.start_x = f.number_or("start_x", c.initial.placement(0));
  const long draws = f.integer_or("max_placement_draws", 1000);
  if (draws < 1 || draws > 1000000)
    f.fail("max_placement_draws", fmt::format("must lie in [1, 1e6], got {}", draws));
  spec.max_placement_draws = static_cast<int>(draws);
  f.finish();
  echo["feed"] = feed_echo;

  nlohmann::ordered_json classes_echo;
  if (auto classes = in->table("classes", false, classes_echo)) {
    // Classes of a quantity the population draws: an empty or one-edge list
    // is no class, and classes of a fixed quantity would be silently left
    // out of passage.csv.
    auto edges = [&](const char* key, bool drawn) {
      const std::optional<std::vector<double>> given = classes->maybe_numbers(key);
      if (!given) return std::vector<double>{};
      if (given->size() < 2) classes->fail(key, "give at least 2 edges");
      for (std::size_t k = 1; k < given->size(); ++k)
        if (!((*given)[k] > (*given)[k - 1])) classes->fail(key, "edges must increase");
      if (!drawn)
        classes->fail(key, fmt::format("the population does not draw its {} (no [population] "
                                       "distribution of it varies): no classes to count",
                                       key));
      return *given;
    };
    spec.length_classes = edges("length", spec.length.varies());
    spec.curl_classes = edges("curl_index", spec.shape.varies());
    spec.stiffness_classes =
        edges("bending_stiffness", spec.bending_stiffness.varies() ||
                                       (spec.stiffness_tied_to_length && spec.length.varies()));
    classes->finish();
    echo["classes"] = classes_echo;
  }
  in->finish();
  return spec;
}

// ---- the population ---------------------------------------------------------

double longest_length(const Distribution& d) {
  switch (d.kind) {
    case Distribution::Kind::fixed:
      return d.value;
    case Distribution::Kind::table:
      return d.upper.back();
    case Distribution::Kind::uniform:
      return d.max;
    case Distribution::Kind::normal:
    case Distribution::Kind::lognormal:
      // Untruncated: six standard deviations above the mean; a longer draw
      // leaves through the slot's outlet and is still counted (accepted).
      return std::isfinite(d.max) ? d.max : d.mean + 6.0 * d.sd;
  }
  return d.value;
}

Population::Population(CaseDescription description, PopulationSpec spec)
    : base_(std::move(description)), spec_(std::move(spec)) {
  // The domain must hold the longest fibre wholly inside the slot, below
  // the entry depth (docs/passage.md#the-domain).
  const double longest = longest_length(spec_.length);
  if (base_.flow.type() == FlowKind::slot_channel) {
    SlotChannelSpec& slot = base_.flow.slot();
    const double needed = longest + base_.contact.entry_depth - slot.slot_depth;
    if (!slot.chamber_depth_given) {
      slot.chamber_depth = std::max(slot.chamber_depth, longest + slot.slot_width);
    } else if (!(slot.chamber_depth > needed)) {
      throw InputError(fmt::format(
          "{}: [flow] chamber_depth {:g} m cannot hold the population's longest fibre ({:g} m) "
          "wholly below the entry depth {:g} m in a slot {:g} m deep: give at least {:g} m, or "
          "leave it out (automatic)",
          base_.source.string(), slot.chamber_depth, longest, base_.contact.entry_depth,
          slot.slot_depth, needed));
    }
  }
  flow_ = make_flow(base_.flow);
  walls_ = make_walls(base_, *flow_);
  const std::optional<ScreenGeometry> screen = screen_geometry(walls_);
  if (!screen)
    throw InputError(fmt::format(
        "{}: a population needs a screen: a slot-channel flow, or [walls] with a slot-downstream "
        "wall",
        base_.source.string()));
  entrance_y_ = screen->entrance_y;
  if (base_.flow.type() != FlowKind::slot_channel &&
      !(longest < walls_.top_y - walls_.bottom_y && longest < walls_.outlet_x - spec_.start_x))
    throw InputError(fmt::format(
        "{}: the population's longest fibre ({:g} m) does not fit the flow's domain ({:g} m high, "
        "{:g} m from the feed to the outlet)",
        base_.source.string(), longest, walls_.top_y - walls_.bottom_y,
        walls_.outlet_x - spec_.start_x));
  // The feed band's flux at start_x, tabulated for flux-weighted heights.
  const int n = 2001;
  height_table_.resize(n);
  cumulative_flux_.assign(n, 0.0);
  std::vector<double> u(n);
  for (int k = 0; k < n; ++k) {
    height_table_[k] = spec_.band_low + (spec_.band_high - spec_.band_low) * k / (n - 1);
    u[k] = std::max(
        0.0, period_mean_velocity(*flow_, Vec2(spec_.start_x, entrance_y_ + height_table_[k]),
                                  base_.start_time)
                 .x());
    if (k > 0)
      cumulative_flux_[k] = cumulative_flux_[k - 1] +
                            0.5 * (u[k] + u[k - 1]) * (height_table_[k] - height_table_[k - 1]);
  }
  band_flux_ = cumulative_flux_.back();
  if (!(band_flux_ > 0.0))
    throw InputError(fmt::format(
        "{}: [population.feed] the flow carries no fluid downstream through the band [{:g}, "
        "{:g}] m at x = {:g} m",
        base_.source.string(), spec_.band_low, spec_.band_high, spec_.start_x));
  // The slot's flux: -v across the entrance, between its edges.
  // The slot's upstream edge: the downstream-most point of its upstream wall.
  double upstream_edge = -HUGE_VAL;
  for (const WallSegment& w : walls_.segments)
    if (w.role == WallRole::slot_upstream)
      upstream_edge = std::max({upstream_edge, w.start.x(), w.end.x()});
  if (!std::isfinite(upstream_edge) && base_.flow.type() != FlowKind::slot_channel)
    throw InputError(fmt::format(
        "{}: a population needs the slot's upstream wall ([walls] role slot-upstream) to "
        "measure the slot's flux",
        base_.source.string()));
  if (base_.flow.type() == FlowKind::slot_channel)
    upstream_edge = -0.5 * base_.flow.slot().slot_width;
  const int m = 801;
  for (int k = 0; k < m; ++k) {
    const double x = upstream_edge + (screen->downstream_edge_x - upstream_edge) * k / (m - 1);
    const double weight = (k == 0 || k == m - 1) ? 0.5 : 1.0;
    slot_flux_ -= weight * period_mean_velocity(*flow_, Vec2(x, entrance_y_), base_.start_time).y();
  }
  slot_flux_ *= (screen->downstream_edge_x - upstream_edge) / (m - 1);
  upstream_edge_ = upstream_edge;
  // A feed that cannot reach the slot measures nothing: the fibres must
  // start upstream of it, inside the domain.
  if (!(spec_.start_x + 0.5 * longest < upstream_edge))
    throw InputError(fmt::format(
        "{}: [population.feed] start_x = {:g} m: the fibres (up to {:g} m long) must start "
        "upstream of the slot, whose upstream edge is at x = {:g} m",
        base_.source.string(), spec_.start_x, longest, upstream_edge));
  if (!(spec_.start_x - 0.5 * longest > walls_.inlet_x))
    throw InputError(fmt::format(
        "{}: [population.feed] start_x = {:g} m: the fibres (up to {:g} m long) must start "
        "inside the domain, which begins at x = {:g} m",
        base_.source.string(), spec_.start_x, longest, walls_.inlet_x));
  if (!(slot_flux_ > 0.0))
    throw InputError(fmt::format("{}: no fluid flows into the slot (its flux is {:g} m^2/s)",
                                 base_.source.string(), slot_flux_));
  // The passage ratio divides by the slot's share of the band's flux: a
  // share within rounding of 0 (a pulse whose mean nearly cancels) would
  // make it any number at all.
  if (!(slot_flux_ > 1e-4 * band_flux_))
    throw InputError(fmt::format(
        "{}: the slot takes {:g} m^2/s over the period, {:.3g} of the band's {:g} m^2/s: too "
        "little for a passage ratio (the entering fraction over that share); check the slot "
        "velocity and its pulse",
        base_.source.string(), slot_flux_, slot_flux_ / band_flux_, band_flux_));
  // The fibres' scenarios need neither the case's text nor its echo.
  CaseDescription built = base_;
  built.text.clear();
  built.echo = nlohmann::ordered_json();
  scenario_ = std::make_shared<const Scenario>(std::move(built), flow_);
}

double Population::sample_height(const CounterRandom& random, std::uint32_t attempt) const {
  const double u = random.uniform(height_stream, attempt);
  if (!spec_.flux_weighted) return spec_.band_low + (spec_.band_high - spec_.band_low) * u;
  const double target = u * band_flux_;
  const auto it = std::upper_bound(cumulative_flux_.begin(), cumulative_flux_.end(), target);
  const std::size_t k =
      std::clamp<std::size_t>(it - cumulative_flux_.begin(), 1, cumulative_flux_.size() - 1);
  const double c0 = cumulative_flux_[k - 1], c1 = cumulative_flux_[k];
  const double w = c1 > c0 ? (target - c0) / (c1 - c0) : 0.5;
  return height_table_[k - 1] + w * (height_table_[k] - height_table_[k - 1]);
}

namespace {

/// L / (end-to-end distance) - 1 of a model's rest shape.
double rest_curl_index(const FibreModel& model) {
  const Eigen::VectorXd rest = model.rest_state(Eigen::Vector3d::Zero());
  const double L = model.length();
  return L / (model.point(rest, 0.5 * L) - model.point(rest, -0.5 * L)).norm() - 1.0;
}

}  // namespace

Scenario Population::fibre_case(long index, FibreDraw& draw) const {
  const CounterRandom random(spec_.seed, static_cast<std::uint64_t>(index));
  draw.index = index;
  draw.length = spec_.length.sample(random, length_stream);
  draw.diameter = spec_.diameter.sample(random, diameter_stream);
  draw.bending_stiffness = spec_.bending_stiffness.sample(random, stiffness_stream);
  if (spec_.stiffness_tied_to_length)
    draw.bending_stiffness *=
        std::pow(draw.length / spec_.stiffness_reference_length, spec_.stiffness_exponent);
  const double shape = spec_.shape.sample(random, shape_stream);
  // In a pulsating flow the fibre starts at a phase drawn uniformly over
  // the period, so that it arrives at the slot at every phase alike.
  const double period = pulse_period(*flow_);
  draw.start_time = base_.start_time + period * random.uniform(phase_stream, 0);

  // The fibre: drawn as a circular arc, or the case's own rest shape (arcs,
  // kinks, a traced shape) scaled to the drawn length.
  const FibreSpec& base_fibre = base_.fibre;
  const bool plain_arc = !base_fibre.shaped_rod();
  const bool arc = spec_.shape_given || plain_arc;
  FibreSpec fibre = scaled_fibre(base_fibre, draw.length);
  if (arc) {
    draw.arc_angle = spec_.shape_by_curl_index ? arc_angle_of_curl_index(shape) : shape * degree;
    draw.arc_angle = std::clamp(draw.arc_angle, 0.0, pi);
    // The angle as fibres.csv writes it (degrees), so that a row read back
    // makes the same fibre to the last bit.
    fibre.curvature = (draw.arc_angle / degree) * degree / draw.length;
    if (RodFibreSpec* rod = fibre.rod()) {
      rod->rest_shape = RestShapeSpec{};
      rod->rest_shape_file.clear();
    }
  }
  fibre.diameter = draw.diameter;
  fibre.bending_stiffness = draw.bending_stiffness;
  const auto described = [&] {
    return fmt::format("[population] fibre {} (length {:g} m, diameter {:g} m, EI {:g} N m^2{})",
                       index, draw.length, draw.diameter, draw.bending_stiffness,
                       arc ? fmt::format(", arc {:g} deg", draw.arc_angle / degree) : "");
  };
  std::optional<Scenario> drawn;
  try {
    drawn.emplace(scenario_->with_fibre(fibre));
  } catch (const InputError& error) {
    throw InputError(fmt::format("{}: {}", described(), error.what()));
  }
  const auto& model = drawn->model();
  if (arc) {
    draw.curl_index = curl_index_of_arc(draw.arc_angle);
  } else {
    // Another rest shape: its own curl index, and the arc of that index.
    draw.curl_index = rest_curl_index(*model);
    draw.arc_angle = arc_angle_of_curl_index(std::min(draw.curl_index, curl_index_of_arc(pi)));
  }
  if (draw.start_time != base_.start_time) drawn.emplace(drawn->with_start_time(draw.start_time));

  // The start: redrawn until the fibre clears every wall (a placement that
  // would cut a wall is what depletes the feed near it).
  const ContactMonitor all_walls(model, walls_);
  const auto* gridded = gridded_geometry(*flow_);
  Eigen::VectorXd q = drawn->initial_state();
  for (std::uint32_t attempt = 0;; ++attempt) {
    if (static_cast<int>(attempt) >= spec_.max_placement_draws)
      throw InputError(fmt::format(
          "[population] fibre {} (length {:g} m): none of {} placements in the feed band cleared "
          "the walls: widen [population.feed] band",
          index, draw.length, spec_.max_placement_draws));
    draw.start_height = sample_height(random, attempt);
    draw.orientation = spec_.orientation_uniform
                           ? 2.0 * pi * random.uniform(orientation_stream, attempt)
                           : spec_.orientation;
    draw.start_x = spec_.start_x;
    q = model->placed(q, {draw.start_x, 0.0, draw.orientation});
    // The drawn height is the reference point's (ContactSpec::height_reference).
    const Eigen::Vector3d at = model->placement(q);
    q = model->placed(q, {at(0),
                          entrance_y_ + draw.start_height -
                              reference_height(*model, q, 0.0, drawn->height_reference()),
                          at(2)});
    draw.placement_draws = static_cast<int>(attempt) + 1;
    if (!(all_walls.clearance(q).value > 0.0)) continue;
    if (gridded) {
      bool inside = true;
      for (int k = 0; k <= 64 && inside; ++k)
        inside = gridded->in_fluid(model->point(q, model->length() * (k / 64.0 - 0.5)));
      if (!inside) continue;
    }
    break;
  }
  return drawn->with_placement(model->placement(q));
}

double Population::arrival_streamline(double length, double height) const {
  // psi = int_0^h u dy at the arrival plane (the slotted wall is at rest),
  // by the trapezoid rule on 200 intervals, over the slot's flux.
  const double x = upstream_edge_ - length;
  const int n = 200;
  double psi = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double y = entrance_y_ + height * k / n;
    psi += (k == 0 || k == n ? 0.5 : 1.0) *
           period_mean_velocity(*flow_, Vec2(x, y), base_.start_time).x();
  }
  return psi * height / n / slot_flux_;
}

std::string Population::csv_header() {
  return "index,length_m,arc_angle_deg,curl_index,bending_stiffness_N_m2,diameter_m,start_x_m,"
         "start_height_m,orientation_deg,placement_draws,start_time_s,outcome,decision_time_s,wall,"
         "rhs_evaluations,max_deflection_over_length,arrival_height_m,arrival_streamline,warnings";
}

FibreRow Population::run(long index) const {
  FibreRow row;
  std::optional<Scenario> drawn;
  try {
    drawn.emplace(fibre_case(index, row.draw));
  } catch (const InputError& error) {
    // A draw that makes no valid fibre or placement (diameter above length,
    // no placement clear of the walls, a truncation never met): this
    // fibre's outcome, so that the population can still finish; counted as
    // fed and undecided.
    row.outcome = "invalid-draw";
    row.warnings = error.what();
  }
  if (drawn) try {
      const TrialResult trial = run_screening_trial(*drawn, spec_.rule);
      row.outcome = to_string(trial.outcome);
      row.time = trial.time;
      row.wall = trial.wall;
      row.rhs_evaluations = trial.rhs_evaluations;
      row.max_deflection_over_length = trial.max_deflection_over_length;
      row.arrival_height = trial.arrival_height;
      if (!std::isnan(row.arrival_height))
        row.arrival_streamline = arrival_streamline(row.draw.length, row.arrival_height);
      if (trial.outcome == ContactOutcome::out_of_time) row.warnings = "undecided-at-end-time";
      if (row.max_deflection_over_length > small_deflection_limit &&
          drawn->model_kind() == FibreModelKind::modal)
        row.warnings += std::string(row.warnings.empty() ? "" : ";") + "large-deflection";
    } catch (const NumericalFailure& failure) {
      // One fibre's failure is its outcome, not the population's end.
      row.outcome = "failed";
      row.time = failure.time();
      row.warnings = failure.reason();
    }
  return row;
}

std::string Population::format_row(const FibreRow& row) {
  // The arrival height is empty for a fibre that never reached the slot.
  std::string arrival_text, streamline_text;
  if (!std::isnan(row.arrival_height)) {
    arrival_text = fmt::format("{}", row.arrival_height);
    streamline_text = fmt::format("{}", row.arrival_streamline);
  }
  return fmt::format("{},{},{},{},{},{},{},{},{}", draw_fields(row.draw), row.outcome, row.time,
                     detail::csv_field(row.wall), row.rhs_evaluations,
                     row.max_deflection_over_length, arrival_text, streamline_text,
                     row.outcome == "invalid-draw" || row.outcome == "failed"
                         ? detail::csv_field(row.warnings)
                         : row.warnings);
}

std::string Population::run_fibre(long index) const {
  return format_row(run(index));
}

std::string Population::draw_fields(const FibreDraw& draw) {
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{}", draw.index, draw.length,
                     draw.arc_angle / degree, draw.curl_index, draw.bending_stiffness,
                     draw.diameter, draw.start_x, draw.start_height, draw.orientation / degree,
                     draw.placement_draws, draw.start_time);
}

std::string Population::check_row(long index, const std::vector<std::string>& row) const {
  // The draw columns must be this fibre's own redraw from (seed, index),
  // to the last digit: a row edited by hand, or of another population, is
  // not kept.
  static const char* const names[] = {
      "index",       "length_m",  "arc_angle_deg",  "curl_index",      "bending_stiffness_N_m2",
      "diameter_m",  "start_x_m", "start_height_m", "orientation_deg", "placement_draws",
      "start_time_s"};
  FibreDraw draw;
  bool valid = true;
  try {
    fibre_case(index, draw);
  } catch (const InputError&) {
    valid = false;
  }
  const std::vector<std::string> expected = detail::split_csv(draw_fields(draw));
  for (std::size_t k = 0; k < expected.size(); ++k)
    if (row[k] != expected[k])
      return fmt::format("{} is {}, but fibre {}'s draw gives {}", names[k], row[k], index,
                         expected[k]);
  static const std::vector<std::string> outcomes = {
      "enters",  "passes",  "corner",  "other-wall", "left-domain",  "out-of-time",
      "stalled", "stapled", "cleared", "re-entered", "invalid-draw", "failed"};
  const std::string& outcome = row[fibre_column::outcome];
  if (std::find(outcomes.begin(), outcomes.end(), outcome) == outcomes.end())
    return fmt::format("outcome '{}' is not one fibreflow writes", outcome);
  if ((outcome == "invalid-draw") == valid)
    return fmt::format("outcome '{}' does not match fibre {}'s draw, which is {}", outcome, index,
                       valid ? "valid" : "invalid");
  for (const int k :
       {fibre_column::decision_time, fibre_column::rhs_evaluations, fibre_column::deflection}) {
    char* end = nullptr;
    const double value = std::strtod(row[k].c_str(), &end);
    if (row[k].empty() || *end != '\0' || !std::isfinite(value) || value < 0.0)
      return fmt::format("column {} holds '{}', not a number >= 0", k + 1, row[k]);
    if (k == fibre_column::rhs_evaluations && value != std::floor(value))
      return fmt::format("column {} holds '{}', not a whole count", k + 1, row[k]);
  }
  if (!is_trial_wall_name(row[fibre_column::wall]))
    return fmt::format("wall '{}' is not one fibreflow writes", row[fibre_column::wall]);
  return {};
}

// ---- passage -------------------------------------------------------------------

std::pair<double, double> wilson_interval(long k, long n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n), p = static_cast<double>(k) / nn, z2 = z * z;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / (1 + z2 / nn);
  // None (all) entering: the lower (upper) end is 0 (1) exactly, which the
  // difference would miss by a rounding.
  return {k <= 0 ? 0.0 : std::max(0.0, centre - half), k >= n ? 1.0 : std::min(1.0, centre + half)};
}

std::vector<PassageRow> passage_table(const std::vector<std::vector<std::string>>& rows,
                                      const PopulationSpec& spec, double flux_ratio) {
  return passage_table(
      [&](const RowVisitor& visit) {
        for (const auto& row : rows) visit(row);
      },
      spec, flux_ratio);
}

std::vector<PassageRow> passage_table(const RowSource& source, const PopulationSpec& spec,
                                      double flux_ratio,
                                      std::map<std::string, long>* outcome_counts) {
  // Columns of csv_header().
  constexpr int length_col = fibre_column::length, curl_col = fibre_column::curl_index,
                stiffness_col = fibre_column::bending_stiffness,
                outcome_col = fibre_column::outcome, wall_col = fibre_column::wall;
  auto value = [](const std::vector<std::string>& row, int col) { return std::stod(row[col]); };
  // The groups and their class edges: given, a table's own, or automatic
  // (8 classes over the drawn range, found in a first pass over the rows).
  struct Group {
    std::string name, unit;
    int col;
    std::vector<double> edges;
    bool automatic = false;
    double lo = HUGE_VAL, hi = -HUGE_VAL;
  };
  std::vector<Group> groups;
  // A table's classes as edges; a gap between two classes is a class of its
  // own (empty), so that every class keeps its own bounds.
  auto table_edges = [](const std::vector<double>& lower, const std::vector<double>& upper,
                        const auto& convert) {
    std::vector<double> edges;
    for (std::size_t k = 0; k < lower.size(); ++k) {
      if (edges.empty() || convert(lower[k]) > edges.back()) edges.push_back(convert(lower[k]));
      edges.push_back(convert(upper[k]));
    }
    return edges;
  };
  const auto same = [](double v) { return v; };
  auto add_group = [&](const std::string& name, int col, const std::string& unit,
                       std::vector<double> edges, const Distribution& d, bool varies) {
    if (!varies) return;
    if (edges.empty() && d.kind == Distribution::Kind::table)
      edges = table_edges(d.lower, d.upper, same);
    groups.push_back({name, unit, col, edges, edges.empty()});
  };
  add_group("length", length_col, "m", spec.length_classes, spec.length, spec.length.varies());
  // A table's own classes serve only the quantity they are of: an arc-angle
  // table's edges become curl-index edges; a stiffness table's are of EI
  // before the tie to length, so tied stiffnesses get automatic classes.
  std::vector<double> curl_edges = spec.curl_classes;
  if (curl_edges.empty() && spec.shape.kind == Distribution::Kind::table &&
      !spec.shape_by_curl_index)
    curl_edges = table_edges(spec.shape.lower, spec.shape.upper,
                             [](double arc) { return curl_index_of_arc(arc * degree); });
  add_group("curl", curl_col, "1", curl_edges, spec.shape, spec.shape.varies());
  Distribution stiffness = spec.bending_stiffness;
  if (spec.stiffness_tied_to_length)
    stiffness.kind = Distribution::Kind::uniform;  // no table edges
  add_group(
      "stiffness", stiffness_col, "N m^2", spec.stiffness_classes, stiffness,
      spec.bending_stiffness.varies() || (spec.stiffness_tied_to_length && spec.length.varies()));

  // An invalid draw is no fibre (its drawn values may be zeros): counted in
  // "all" as fed and undecided, but in no class, nor in the classes' range.
  auto invalid = [&](const std::vector<std::string>& row) {
    return row[outcome_col] == "invalid-draw";
  };
  long rows = 0;
  source([&](const std::vector<std::string>& row) {
    ++rows;
    if (invalid(row)) return;
    for (Group& g : groups)
      if (g.automatic) {
        g.lo = std::min(g.lo, value(row, g.col));
        g.hi = std::max(g.hi, value(row, g.col));
      }
  });
  std::vector<PassageRow> table;
  if (rows == 0) return table;
  for (Group& g : groups) {
    if (!g.automatic) continue;
    if (!(g.hi > g.lo)) continue;  // nothing drawn varies: no classes
    // Stiffnesses span decades: their automatic classes are logarithmic.
    const bool logarithmic = g.name == "stiffness" && g.lo > 0.0 && g.hi / g.lo > 10.0;
    const int n = 8;
    for (int k = 0; k <= n; ++k)
      g.edges.push_back(logarithmic ? g.lo * std::pow(g.hi / g.lo, static_cast<double>(k) / n)
                                    : g.lo + (g.hi - g.lo) * k / n);
    g.edges.back() = g.hi;
  }
  // The table's rows: "all", then each group's classes; first[g] is the
  // index of group g's first class.
  auto empty_row = [](const std::string& group, double lower, double upper,
                      const std::string& unit) {
    PassageRow r;
    r.group = group;
    r.lower = lower;
    r.upper = upper;
    r.unit = unit;
    return r;
  };
  table.push_back(empty_row("all", 0.0, 0.0, ""));
  std::vector<std::size_t> first;
  for (const Group& g : groups) {
    first.push_back(table.size());
    for (std::size_t k = 0; k + 1 < g.edges.size(); ++k)
      table.push_back(empty_row(g.name, g.edges[k], g.edges[k + 1], g.unit));
  }
  auto count = [&](PassageRow& r, const std::vector<std::string>& row) {
    ++r.fed;
    const std::string& outcome = row[outcome_col];
    // A fibre that left through the slot's outlet was accepted.
    if (outcome == "enters" || outcome == "re-entered" ||
        (outcome == "left-domain" && row[wall_col] == "slot-outlet")) {
      ++r.entered;
    } else if (outcome == "stapled") {
      ++r.stapled;
    } else if (outcome == "out-of-time" || outcome == "stalled" || outcome == "failed" ||
               outcome == "invalid-draw") {
      ++r.undecided;
    } else {
      ++r.not_entered;
    }
  };
  source([&](const std::vector<std::string>& row) {
    count(table.front(), row);
    if (outcome_counts) ++(*outcome_counts)[row[outcome_col]];
    if (invalid(row)) return;
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      const std::vector<double>& edges = groups[gi].edges;
      if (edges.size() < 2) continue;
      // Classes [a, b), the last closed: the class whose lower edge is the
      // last one <= x.
      const double x = value(row, groups[gi].col);
      if (!(x >= edges.front() && x <= edges.back())) continue;
      std::size_t k =
          static_cast<std::size_t>(std::upper_bound(edges.begin(), edges.end(), x) - edges.begin());
      k = std::min(k, edges.size() - 1);  // x == the last edge: the last class
      count(table[first[gi] + k - 1], row);
    }
  });
  for (PassageRow& r : table) {
    r.fraction = r.fed ? static_cast<double>(r.entered) / static_cast<double>(r.fed) : 0.0;
    const auto [low, high] = wilson_interval(r.entered, r.fed);
    r.ratio = r.fraction / flux_ratio;
    r.ratio_low = low / flux_ratio;
    r.ratio_high = high / flux_ratio;
  }
  return table;
}

}  // namespace fibreflow
