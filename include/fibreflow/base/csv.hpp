// Splitting a line of a CSV file as the project's readers do: fields at
// commas (no quoting), each trimmed of blanks and a carriage return; a
// trailing comma adds no empty field.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace fibreflow {

inline std::vector<std::string> split_csv_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) {
    field.erase(0, field.find_first_not_of(" \t\r"));
    field.erase(field.find_last_not_of(" \t\r") + 1);
    fields.push_back(field);
  }
  return fields;
}

}  // namespace fibreflow
