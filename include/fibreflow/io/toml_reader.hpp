// The TOML reading shared by the case file and the tables that build on it
// ([population], [sweep]): a table reader that names file, line, table and
// key in every message, remembers which keys were read (so that any other is
// reported as unknown) and echoes what it returns. For the layers that read
// case tables (io, screen); not a stable interface.
#pragma once

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "fibreflow/io/ranges.hpp"

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/names.hpp"
#include "fibreflow/io/case_file.hpp"

namespace fibreflow::detail {

inline constexpr double pi = std::numbers::pi;
inline constexpr double degree = pi / 180.0;

inline std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "table";
    case toml::node_type::array:
      return "array";
    case toml::node_type::string:
      return "string";
    case toml::node_type::integer:
      return "integer";
    case toml::node_type::floating_point:
      return "float";
    case toml::node_type::boolean:
      return "boolean";
    case toml::node_type::date:
      return "date";
    case toml::node_type::time:
      return "time";
    case toml::node_type::date_time:
      return "date-time";
    default:
      return "nothing";
  }
}

/// A TOML number as a double: integers beyond 2^53 are rounded (toml++'s
/// value<double>() refuses them).
inline double numeric_value(const toml::node& node) {
  if (const auto* integer = node.as_integer()) return static_cast<double>(integer->get());
  return node.as_floating_point()->get();
}

/// Reads one TOML table, remembering which keys were used so that any key
/// left over is reported as unknown, and echoing each value it returns.
class TableReader {
 public:
  /// `file` is kept by reference: it must outlive the reader (not a
  /// temporary such as path.string()).
  TableReader(const toml::table& table, std::string name, const std::string& file,
              nlohmann::ordered_json& echo)
      : table_(table), name_(std::move(name)), file_(file), echo_(echo) {}

  const std::string& name() const { return name_; }
  bool has(const std::string& key) const { return table_.contains(key); }

  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    const toml::node* node = table_.get(key);
    const auto line = node ? node->source().begin.line : table_.source().begin.line;
    const std::string where = line > 0 ? fmt::format("{}:{}", file_, line) : file_;
    throw InputError(fmt::format("{}: [{}] {}: {}", where, name_, key, message));
  }
  /// "FILE:LINE: [table] key" of a key (or of the table), for warnings.
  std::string where(const std::string& key) const {
    const toml::node* node = table_.get(key);
    const auto line = node ? node->source().begin.line : table_.source().begin.line;
    return fmt::format("{}: [{}] {}", line > 0 ? fmt::format("{}:{}", file_, line) : file_, name_,
                       key);
  }
  [[noreturn]] void fail_table(const std::string& message) const {
    const auto line = table_.source().begin.line;
    const std::string where = line > 0 ? fmt::format("{}:{}", file_, line) : file_;
    throw InputError(fmt::format("{}: [{}] {}", where, name_, message));
  }

  const toml::node& require(const std::string& key, const std::string& what) {
    const toml::node* node = table_.get(key);
    if (!node) fail_table(fmt::format("missing required key '{}' ({})", key, what));
    used_.insert(key);
    return *node;
  }
  const toml::node* find(const std::string& key) {
    const toml::node* node = table_.get(key);
    if (node) used_.insert(key);
    return node;
  }

  double number(const std::string& key, const std::string& what) {
    return record(key, as_number(key, require(key, what)));
  }
  double number_or(const std::string& key, double fallback) {
    const toml::node* node = find(key);
    return record(key, node ? as_number(key, *node) : fallback);
  }
  std::optional<double> maybe_number(const std::string& key) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    return record(key, as_number(key, *node));
  }
  double positive(const std::string& key, const std::string& what) {
    return check_positive(key, number(key, what));
  }
  double positive_or(const std::string& key, double fallback) {
    return check_positive(key, number_or(key, fallback));
  }
  /// Positive and a normal double: a subnormal (below 2.2e-308) length or
  /// spacing is no physical size and breaks every division by it.
  double check_positive(const std::string& key, double value) {
    if (!(value > 0.0)) fail(key, fmt::format("must be positive, got {:g}", value));
    if (!std::isnormal(value))
      fail(key, fmt::format("must be a normal positive number, got {:g}", value));
    return value;
  }
  long integer_or(const std::string& key, long fallback) {
    const toml::node* node = find(key);
    if (!node) {
      echo_[key] = fallback;
      return fallback;
    }
    if (!node->is_integer())
      fail(key, fmt::format("expected an integer, got a {}", type_name(*node)));
    const long value = static_cast<long>(node->as_integer()->get());
    echo_[key] = value;
    return value;
  }
  bool boolean_or(const std::string& key, bool fallback) {
    const toml::node* node = find(key);
    bool value = fallback;
    if (node) {
      if (!node->is_boolean())
        fail(key, fmt::format("expected true or false, got a {}", type_name(*node)));
      value = node->as_boolean()->get();
    }
    echo_[key] = value;
    return value;
  }
  std::string choice(const std::string& key, const std::vector<std::string>& allowed,
                     std::optional<std::string> fallback) {
    const toml::node* node = fallback ? find(key) : &require(key, "one of " + join(allowed));
    std::string value;
    if (!node) {
      value = *fallback;
    } else {
      if (!node->is_string())
        fail(key, fmt::format("expected a string, got a {}", type_name(*node)));
      value = node->as_string()->get();
      if (std::find(allowed.begin(), allowed.end(), value) == allowed.end())
        fail(key, fmt::format("unknown value '{}' (expected one of {})", value, join(allowed)));
    }
    echo_[key] = value;
    return value;
  }
  /// The same for an enumeration, by its table of names (names.hpp).
  template <class E, std::size_t N>
  E choice(const std::string& key, const std::array<EnumName<E>, N>& names, E fallback) {
    return *value_named(names, choice(key, names_of(names), name_of(names, fallback)));
  }
  std::string string_or(const std::string& key, const std::string& fallback) {
    const toml::node* node = find(key);
    std::string value = fallback;
    if (node) {
      if (!node->is_string())
        fail(key, fmt::format("expected a string, got a {}", type_name(*node)));
      value = node->as_string()->get();
    }
    echo_[key] = value;
    return value;
  }
  std::vector<double> numbers(const std::string& key, const toml::node& node) {
    const toml::array* array = node.as_array();
    if (!array) fail(key, fmt::format("expected an array of numbers, got a {}", type_name(node)));
    std::vector<double> values;
    for (const toml::node& element : *array) {
      if (!element.is_number())
        fail(key, fmt::format("expected an array of numbers, found a {}", type_name(element)));
      const double value = numeric_value(element);
      if (!std::isfinite(value)) fail(key, "array holds a non-finite number");
      values.push_back(value);
    }
    echo_[key] = values;
    return values;
  }
  std::optional<std::vector<double>> maybe_numbers(const std::string& key) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    return numbers(key, *node);
  }
  Vec2 vector2(const std::string& key, const std::string& what) {
    return to_vec2(key, numbers(key, require(key, what)));
  }
  Vec2 vector2_or(const std::string& key, Vec2 fallback) {
    const toml::node* node = find(key);
    if (!node) {
      echo_[key] = {fallback.x(), fallback.y()};
      return fallback;
    }
    return to_vec2(key, numbers(key, *node));
  }

  /// A sub-table; `required` makes its absence an error.
  std::optional<TableReader> table(const std::string& key, bool required,
                                   nlohmann::ordered_json& echo) {
    const toml::node* node = required ? &require(key, "a table") : find(key);
    if (!node) return std::nullopt;
    const toml::table* sub = node->as_table();
    if (!sub) fail(key, fmt::format("expected a table [{}], got a {}", key, type_name(*node)));
    // Nested tables are named by their path: [population.length].
    return TableReader(*sub, name_ == "top level" ? key : name_ + "." + key, file_, echo);
  }

  /// Every key present but never read is an error: most often a typo.
  void finish() const {
    for (const auto& [key, node] : table_) {
      const std::string k(key.str());
      if (!used_.count(k)) fail(k, "unknown key (see docs/case-file.md)");
    }
  }

  /// Marks a key as understood without reading it here.
  void accept(const std::string& key) { used_.insert(key); }
  void echo(const std::string& key, const nlohmann::ordered_json& value) { echo_[key] = value; }

 private:
  double as_number(const std::string& key, const toml::node& node) const {
    if (!node.is_number()) fail(key, fmt::format("expected a number, got a {}", type_name(node)));
    const double value = numeric_value(node);
    if (!std::isfinite(value)) fail(key, "must be a finite number");
    return value;
  }
  double record(const std::string& key, double value) {
    echo_[key] = value;
    return value;
  }
  Vec2 to_vec2(const std::string& key, const std::vector<double>& values) const {
    if (values.size() != 2)
      fail(key, fmt::format("expected 2 numbers [x, y], got {}", values.size()));
    return {values[0], values[1]};
  }
  static std::string join(const std::vector<std::string>& items) {
    std::string out;
    for (std::size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
    return out;
  }

  const toml::table& table_;
  std::string name_;
  const std::string& file_;
  nlohmann::ordered_json& echo_;
  std::set<std::string> used_;
};

/// An angle in degrees read for `key`, in radians, refused beyond
/// ranges::max_angle_deg (a hundred turns: farther, an angle in radians
/// keeps too few digits below the turn for a fibre to turn).
inline double angle_in_range(const TableReader& in, const std::string& key, double degrees) {
  if (!(std::abs(degrees) <= ranges::max_angle_deg))
    in.fail(key, fmt::format("{:g} deg: angles must lie within {:g} deg (a hundred turns)", degrees,
                             ranges::max_angle_deg));
  return degrees * degree;
}

/// Parses case-file text; a syntax error is an InputError at file:line:column.
toml::table parse_case_text(const std::string& text, const std::string& source_name);

/// Reads and validates a parsed case. [population] and [sweep] are left to
/// their own readers (population.hpp, sweep.hpp).
CaseDescription read_case_table(const toml::table& root, const std::string& source_name);

}  // namespace fibreflow::detail
