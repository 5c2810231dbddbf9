#pragma once
// Runs the built `pointfan` program as a child process, for end-to-end tests.

#include <nlohmann/json.hpp>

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

/// The JSON object the run printed on standard output; a test failure (and an empty object)
/// when it is not JSON.
nlohmann::json stdoutJson(const RunResult& r);

}  // namespace pf::test
