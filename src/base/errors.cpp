#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/contracts.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace fibreflow {

NumericalFailure::NumericalFailure(const std::string& reason, double time,
                                   std::vector<double> state)
    : Error(fmt::format("numerical failure at t = {:.9g} s: {}; state q = [{:.9g}]", time, reason,
                        fmt::join(state, ", ")),
            ExitStatus::numerical_failure),
      reason_(reason),
      time_(time),
      state_(std::move(state)) {}

namespace {

std::string signal_name(int signal_number) {
  if (signal_number == SIGINT) return "SIGINT";
  if (signal_number == SIGTERM) return "SIGTERM";
  return fmt::format("signal {}", signal_number);
}

std::mutex warning_mutex;
std::function<void(const std::string&)> warning_handler;  // guarded by warning_mutex

}  // namespace

Interrupted::Interrupted(int signal_number, double time)
    : Error(fmt::format("interrupted by {} at t = {:.9g} s", signal_name(signal_number), time),
            static_cast<ExitStatus>(128 + signal_number)),
      signal_(signal_number),
      time_(time) {}

Interrupted::Interrupted(int signal_number, const std::string& where)
    : Error(fmt::format("interrupted by {} {}", signal_name(signal_number), where),
            static_cast<ExitStatus>(128 + signal_number)),
      signal_(signal_number),
      time_(0.0) {}

namespace {
thread_local int quiet_depth = 0;
}  // namespace

QuietWarnings::QuietWarnings() {
  ++quiet_depth;
}
QuietWarnings::~QuietWarnings() {
  --quiet_depth;
}

void warn(const std::string& message) {
  if (quiet_depth > 0) return;
  const std::lock_guard lock(warning_mutex);
  if (warning_handler) {
    warning_handler(message);
  } else {
    std::fprintf(stderr, "fibreflow: warning: %s\n", message.c_str());
  }
}

std::function<void(const std::string&)> set_warning_handler(
    std::function<void(const std::string&)> handler) {
  const std::lock_guard lock(warning_mutex);
  std::swap(handler, warning_handler);
  return handler;
}

void detail::contract_broken(const char* condition, const char* what, const char* file,
                             int line) noexcept {
  std::fprintf(stderr, "fibreflow: internal error: broken contract at %s:%d: %s (%s)\n", file, line,
               what, condition);
  std::fflush(stderr);
  std::abort();
}

}  // namespace fibreflow
