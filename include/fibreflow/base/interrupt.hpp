// Graceful stops on SIGINT and SIGTERM (docs/cli.md#interrupts).
//
// The handlers only record the signal. A run notices it at its next check
// (after an integration step, between hfcrit trials, between fibres of a
// population), writes what it has, marks its summary "interrupted" and ends
// with 128 + the signal's number. A second signal of the same kind takes the
// default action at once (the handler is installed with SA_RESETHAND).
#pragma once

namespace fibreflow {

/// Installs the recording handlers for SIGINT and SIGTERM.
void install_interrupt_handlers();
/// The first signal received since start (or the last reset), or 0.
int interrupt_signal() noexcept;
/// Throws Interrupted(signal, time) once a signal has been received.
void check_interrupt(double time);
/// The same, naming where the work stopped ("while solving the flow").
void check_interrupt(const char* where);
/// Records a signal as the handler would (tests, and callers that stop a
/// run for their own reasons).
void request_interrupt(int signal_number) noexcept;
/// Forgets a recorded signal.
void reset_interrupt() noexcept;

}  // namespace fibreflow
