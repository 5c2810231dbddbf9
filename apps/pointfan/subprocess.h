#pragma once
// Running one `pointfan` step in a child process with a time and memory limit, so that a
// method that crashes, fails or runs out is recorded as such and the caller carries on
// (`pointfan table1`, `pointfan demo`).

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::cli {

/// Limits of one child run.
struct ChildLimits {
  double seconds = 600;         ///< wall-clock limit; the child is killed past it
  std::size_t memoryBytes = 0;  ///< address-space limit (RLIMIT_AS); 0 = none
};

/// How a child run ended.
struct ChildResult {
  enum class Status { Ok, Failed, BadInput, Crashed, TimedOut, OutOfMemory, Interrupted };
  Status status = Status::Failed;
  int exitCode = -1;              ///< exit status when it exited
  int signal = 0;                 ///< the signal that ended it, when one did
  double wallSeconds = 0;         ///< measured by the parent
  std::size_t peakRssBytes = 0;   ///< maximum resident set size of the child
  nlohmann::json json;            ///< what the child wrote with --json (empty object when nothing)
  std::string stderrTail;         ///< the last lines the child printed on stderr
  std::vector<std::string> args;  ///< the command line, for the report

  bool ok() const { return status == Status::Ok; }
  /// "ok", "failed", "bad input", "crashed (signal 11)", "timed out", "out of memory", ...
  std::string describe() const;
};

/// Runs this program (`/proc/self/exe`) with `args` plus `--quiet --json TMP`, in its own
/// process group, under `limits`; returns how it ended and its JSON. While it runs, Ctrl-C in
/// the parent kills the child and throws Cancelled.
ChildResult runChild(const std::vector<std::string>& args, const ChildLimits& limits,
                     const std::filesystem::path& jsonPath);

}  // namespace pf::cli
