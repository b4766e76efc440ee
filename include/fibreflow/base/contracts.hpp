// Interface preconditions the code checks in its checking builds
// (docs/architecture.md#contracts): state sizes, call order
// (assemble before solve), no aliasing. A broken one is a bug in the
// calling code, never bad input: it prints what was broken and where, and
// aborts. FIBREFLOW_CHECK_CONTRACTS (CMake option FIBREFLOW_CONTRACTS, on
// in the ci, asan and dev presets) turns the checks on; otherwise they
// compile to nothing.
#pragma once

namespace fibreflow::detail {
[[noreturn]] void contract_broken(const char* condition, const char* what, const char* file,
                                  int line) noexcept;
}  // namespace fibreflow::detail

#ifdef FIBREFLOW_CHECK_CONTRACTS
#define FIBREFLOW_EXPECTS(condition, what) \
  ((condition) ? void(0)                   \
               : ::fibreflow::detail::contract_broken(#condition, what, __FILE__, __LINE__))
#else
#define FIBREFLOW_EXPECTS(condition, what) ((void)0)
#endif

namespace fibreflow::detail {
/// Whether [a, a + n) and [b, b + n) are disjoint.
inline bool disjoint(const double* a, const double* b, long n) {
  return a + n <= b || b + n <= a;
}
}  // namespace fibreflow::detail
