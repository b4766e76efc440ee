// Counter-based random numbers (Random123's Philox4x64-10): every number is a
// pure function of (seed, index, stream, attempt), so a fibre's draws do not
// depend on which thread or rank drew it, in what order, or whether the run
// was resumed. There is no shared stream to advance.
#pragma once

#include <cstdint>

namespace fibreflow {

/// The numbers of one item (a population's fibre) of one seeded run.
class CounterRandom {
 public:
  CounterRandom(std::uint64_t seed, std::uint64_t index) : seed_(seed), index_(index) {}

  /// Two independent uniform numbers in the open interval (0, 1), the
  /// `attempt`-th pair of `stream` (one stream per sampled quantity).
  void uniform_pair(std::uint32_t stream, std::uint32_t attempt, double& u1, double& u2) const;
  double uniform(std::uint32_t stream, std::uint32_t attempt = 0) const;
  /// A standard normal number (Box-Muller on the stream's uniform pair).
  double normal(std::uint32_t stream, std::uint32_t attempt = 0) const;

 private:
  std::uint64_t seed_;
  std::uint64_t index_;
};

}  // namespace fibreflow
