// The attainable rate for the x86-64-v3 (AVX2 + FMA) clones of the node
// loops (src/fibre_model.cpp): the same 96 x 96 Eigen product as
// BM_AttainableRate, in a translation unit built for x86-64-v3, where
// Eigen's packets are AVX2 + FMA. Skipped on a CPU without them (the
// generic clones then run, and BM_AttainableRate is their reference).
#include "gemm_rate.hpp"

namespace {

void BM_AttainableRateV3(benchmark::State& state) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    state.SkipWithError("this CPU has no AVX2 + FMA");
    return;
  }
#endif
  time_gemm(state);
}
BENCHMARK(BM_AttainableRateV3)->Unit(benchmark::kMicrosecond);

}  // namespace
