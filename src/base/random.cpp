#include "fibreflow/base/random.hpp"

#include <Random123/philox.h>

#include <cmath>
#include <numbers>

namespace fibreflow {
namespace {

/// The top 53 bits, centred in their interval: never 0, never 1.
double open_unit(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

}  // namespace

void CounterRandom::uniform_pair(std::uint32_t stream, std::uint32_t attempt, double& u1,
                                 double& u2) const {
  using Philox = r123::Philox4x64;
  const Philox::key_type key = {{seed_, 0x66696272u /* "fibr" */}};
  const Philox::ctr_type counter = {{index_, stream, attempt, 0}};
  const Philox::ctr_type bits = Philox()(counter, key);
  u1 = open_unit(bits[0]);
  u2 = open_unit(bits[1]);
}

double CounterRandom::uniform(std::uint32_t stream, std::uint32_t attempt) const {
  double u1 = 0.0, u2 = 0.0;
  uniform_pair(stream, attempt, u1, u2);
  return u1;
}

double CounterRandom::normal(std::uint32_t stream, std::uint32_t attempt) const {
  double u1 = 0.0, u2 = 0.0;
  uniform_pair(stream, attempt, u1, u2);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace fibreflow
