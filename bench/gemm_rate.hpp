// The attainable-rate benchmark's body: a 96 x 96 Eigen matrix product,
// 2 n^3 flops. Included by translation units built for different
// instruction sets, so it has internal linkage (each keeps its own code).
#pragma once

#include <benchmark/benchmark.h>

#include <Eigen/Core>

namespace {

[[maybe_unused]] void time_gemm(benchmark::State& state) {
  const int n = 96;
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(n, n), b = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd c(n, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["flop_rate"] =
      benchmark::Counter(2.0 * n * n * n, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace
