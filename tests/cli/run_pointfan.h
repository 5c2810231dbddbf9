#pragma once
// Runs the built `pointfan` program as a child process, for end-to-end tests.

#include <nlohmann/json.hpp>

#include <filesystem>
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

/// The JSON in the file at `path` (throws what nlohmann::json::parse throws when it is not JSON).
nlohmann::json readJson(const std::filesystem::path& path);

/// The whole file at `path`, byte for byte ("" when it cannot be read).
std::string readText(const std::filesystem::path& path);

/// The widest fixed width, in pixels, that a page's markup and style sheet name (width="N",
/// width:Npx, max-width:Npx, minmax(N...)): a page must fit a 1280 px window.
int widestFixedWidth(const std::string& html);

}  // namespace pf::test
