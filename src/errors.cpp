#include "fibreflow/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace fibreflow {

NumericalFailure::NumericalFailure(const std::string& reason, double time,
                                   std::vector<double> state)
    : Error(fmt::format("numerical failure at t = {:.9g} s: {}; state q = [{:.9g}]", time, reason,
                        fmt::join(state, ", ")),
            ExitStatus::numerical_failure),
      reason_(reason),
      time_(time),
      state_(std::move(state)) {}

}  // namespace fibreflow
