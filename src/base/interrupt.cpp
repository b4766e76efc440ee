#include "fibreflow/base/interrupt.hpp"

#include <atomic>
#include <csignal>
#include <string>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {
namespace {

std::atomic<int> received{0};
static_assert(std::atomic<int>::is_always_lock_free, "the handler needs a lock-free atomic");

extern "C" void record_signal(int signal_number) {
  int none = 0;
  received.compare_exchange_strong(none, signal_number);
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = record_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // a second signal: the default action
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int interrupt_signal() noexcept {
  return received.load(std::memory_order_relaxed);
}

void check_interrupt(double time) {
  if (const int signal_number = interrupt_signal(); signal_number != 0)
    throw Interrupted(signal_number, time);
}

void check_interrupt(const char* where) {
  if (const int signal_number = interrupt_signal(); signal_number != 0)
    throw Interrupted(signal_number, std::string(where));
}

void request_interrupt(int signal_number) noexcept {
  record_signal(signal_number);
}

void reset_interrupt() noexcept {
  received.store(0);
}

}  // namespace fibreflow
