// Failure kinds and the exit status each maps to (docs/cli.md).
//
// Three mechanisms, three kinds of failure:
//   - bad user input       -> InputError (names the key, file and line)
//   - numerical failure    -> NumericalFailure (carries time and state)
//   - broken internal contract -> FIBREFLOW_EXPECTS (contracts.hpp), checked
//     in the ci, asan and dev builds
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fibreflow {

enum class ExitStatus : int {
  success = 0,
  usage = 1,              // command line not understood (CLI11)
  input_error = 2,        // case file or other user input rejected
  numerical_failure = 3,  // run started but the integration failed
  output_error = 4,       // output folder or file could not be written
  internal_error = 70,
  interrupted_sigint = 130,   // 128 + SIGINT: stopped by the user (Ctrl-C)
  interrupted_sigterm = 143,  // 128 + SIGTERM: stopped by a job scheduler or kill
};

/// Base of every error the tool reports to its user.
class Error : public std::runtime_error {
 public:
  Error(const std::string& message, ExitStatus status)
      : std::runtime_error(message), status_(status) {}
  ExitStatus status() const noexcept { return status_; }

 private:
  ExitStatus status_;
};

/// A case file, flow file or command-line value that cannot be used.
class InputError : public Error {
 public:
  explicit InputError(const std::string& message) : Error(message, ExitStatus::input_error) {}
};

/// An output folder or file that cannot be created or written.
class OutputError : public Error {
 public:
  explicit OutputError(const std::string& message) : Error(message, ExitStatus::output_error) {}
};

/// The integration could not continue: step size underflow, non-finite
/// state, singular resistance matrix, step budget exhausted.
class NumericalFailure : public Error {
 public:
  NumericalFailure(const std::string& reason, double time, std::vector<double> state);
  double time() const noexcept { return time_; }
  const std::vector<double>& state() const noexcept { return state_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string reason_;
  double time_;
  std::vector<double> state_;
};

/// The solution of a flow problem failed (Newton did not converge, a
/// singular system): the input was accepted, the numerics gave up.
class SolverFailure : public Error {
 public:
  explicit SolverFailure(const std::string& message)
      : Error(message, ExitStatus::numerical_failure) {}
};

/// The run was stopped by SIGINT or SIGTERM (interrupt.hpp); it exits with
/// 128 + the signal's number, as a shell does.
class Interrupted : public Error {
 public:
  Interrupted(int signal_number, double time);
  /// With where the run stopped in its own words ("after 174 of 300 fibres").
  Interrupted(int signal_number, const std::string& where);
  int signal_number() const noexcept { return signal_; }
  double time() const noexcept { return time_; }

 private:
  int signal_;
  double time_;
};

/// Something the user should know that does not stop the run (a cache that
/// could not be written, a corrupt cache rebuilt). Goes to the warning
/// handler: by default one line on standard error, "fibreflow: warning: ...".
/// Thread-safe.
void warn(const std::string& message);
/// While one lives, warn() on this thread says nothing: a population's
/// fibre cases, read again for every fibre, would repeat the base case's
/// warnings thousands of times.
class QuietWarnings {
 public:
  QuietWarnings();
  ~QuietWarnings();
  QuietWarnings(const QuietWarnings&) = delete;
  QuietWarnings& operator=(const QuietWarnings&) = delete;
};
/// Replaces the warning handler (empty: the default); returns the old one.
std::function<void(const std::string&)> set_warning_handler(
    std::function<void(const std::string&)> handler);

}  // namespace fibreflow
