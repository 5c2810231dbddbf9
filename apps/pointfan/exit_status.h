#pragma once
// How a run of `pointfan` ends: its exit codes and the mapping of an exception escaping a
// command to one of them (see ../shared/CLI.md, "Exit code").

#include <exception>
#include <stdexcept>
#include <string>

namespace pf::cli {

/// Exit codes of the program.
enum ExitCode : int {
  kOk = 0,            ///< success
  kFailed = 1,        ///< the job ran but did not succeed, or an internal error
  kBadInput = 2,      ///< bad input or usage (pf::InputError, a command-line parse error)
  kCannotRun = 127,   ///< the program a command needs (pointfan-modules) cannot be started
  kInterrupted = 130  ///< SIGINT; SIGTERM and SIGHUP give 128 + their number (interruptedExitCode)
};

/// The exit code of a run stopped by `signal`, as a shell reports it: 128 + the signal number
/// (SIGINT 130, SIGTERM 143, SIGHUP 129).
constexpr int interruptedExitCode(int signal) {
  return 128 + signal;
}

/// The job ran but did not succeed (registration did not converge, a method failed): the
/// command exits with 1 and prints the reason.
class JobFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The message of a run that ran out of memory (std::bad_alloc): printed as
/// `pointfan: error: out of memory` with exit code 1, which is how runChild recognises a child
/// that ran out of memory under its address-space limit.
inline constexpr const char* kOutOfMemoryMessage = "out of memory";

/// An exit code and the message printed with it.
struct Failure {
  int code = kFailed;   ///< an ExitCode
  std::string message;  ///< printed as `pointfan: error: MESSAGE`
};

/// Maps an exception that escaped a command to its exit code: only the project's own
/// pf::InputError is bad input (2); JobFailed, std::bad_alloc ("out of memory") and every other
/// exception, including a library's std::invalid_argument, are a failure (1) with the
/// exception's message. pf::Cancelled is not handled here (it is an interrupt, see Cli::run).
Failure failureOf(const std::exception_ptr& error);

}  // namespace pf::cli
