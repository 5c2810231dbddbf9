#pragma once
// Runs the built `pointfan` program as a child process, for end-to-end tests.

#include <string>
#include <vector>

namespace pf::test {

/// What one run of the program did.
struct RunResult {
  int exitCode = -1;  ///< the exit status, or 128 + signal number when killed by a signal
  std::string out;    ///< standard output
  std::string err;    ///< standard error
};

/// Runs `pointfan ARGS...` (no shell, no standard input) and waits for it.
RunResult runPointfan(const std::vector<std::string>& args);

/// Runs `program ARGS...` as runPointfan does (`program` is a path; no --quiet is added).
RunResult runProgram(const std::string& program, const std::vector<std::string>& args);

}  // namespace pf::test
