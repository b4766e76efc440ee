// Enumerations with the names the case file, the command line and the
// outputs spell them with: one table per enumeration, read both ways.
#pragma once

#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fibreflow {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

/// The name of `value` in `table` (every value has one).
template <class E, std::size_t N>
std::string name_of(const std::array<EnumName<E>, N>& table, E value) {
  for (const EnumName<E>& entry : table)
    if (entry.value == value) return std::string(entry.name);
  return "?";
}

/// The value named `name`, if `table` has it.
template <class E, std::size_t N>
std::optional<E> value_named(const std::array<EnumName<E>, N>& table, std::string_view name) {
  const auto it = std::find_if(table.begin(), table.end(),
                               [&](const EnumName<E>& entry) { return entry.name == name; });
  if (it == table.end()) return std::nullopt;
  return it->value;
}

/// All names, in the table's order (for messages and choices).
template <class E, std::size_t N>
std::vector<std::string> names_of(const std::array<EnumName<E>, N>& table) {
  std::vector<std::string> names;
  for (const EnumName<E>& entry : table) names.emplace_back(entry.name);
  return names;
}

}  // namespace fibreflow
