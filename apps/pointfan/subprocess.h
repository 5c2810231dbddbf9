#pragma once
// Running one `pointfan` step in a child process with a time and an address-space limit, so
// that a method that crashes, fails or runs out is recorded as such and the caller carries on
// (`pointfan table1`, `pointfan demo`).

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::cli {

/// Limits of one child run.
struct ChildLimits {
  double seconds = 600;  ///< wall-clock limit; the child is killed past it
  /// Address-space limit (RLIMIT_AS), bytes; 0 = none. It bounds the virtual memory the child
  /// may map, not its resident memory: an allocation beyond it fails (std::bad_alloc).
  std::size_t addressSpaceBytes = 0;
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
  std::string reason;             ///< why a run that exited 0 failed (no or invalid JSON), ...
  std::vector<std::string> args;  ///< the command line, for the report

  bool ok() const { return status == Status::Ok; }
  /// "ok", "failed (exit 1)", "bad input", "crashed (signal 11)", "timed out", "out of memory",
  /// followed by ": REASON" when there is a reason.
  std::string describe() const;
};

/// Runs `program` (default: this program, see childProgram) with `args` plus
/// `--quiet --json TMP`, in its own process group, under `limits`; returns how it ended and its
/// JSON. A child that exits 0 without a readable JSON object at `jsonPath` is a failure with
/// the reason. The child is killed (SIGKILL) when the thread that started it ends, so it
/// never outlives a killed parent. While it runs, SIGINT, SIGTERM or SIGHUP in the parent kill
/// the child and throw Cancelled.
ChildResult runChild(const std::vector<std::string>& args, const ChildLimits& limits,
                     const std::filesystem::path& jsonPath,
                     const std::filesystem::path& program = {});

/// The running program's file: what the link `procSelfExe` (normally "/proc/self/exe") points
/// to when it can be read, else `argv0` resolved as the shell that started the program did:
/// absolute as it is, relative to `startFolder` (the folder the program started in) when it has
/// a slash, else the first executable file of that name in the folders of `pathEnv` (the PATH
/// variable; null = unset). Empty when none is found: never a bare name taken to be in the
/// current folder.
std::filesystem::path findProgramFile(const std::filesystem::path& procSelfExe,
                                      const std::string& argv0, const char* pathEnv,
                                      const std::filesystem::path& startFolder);

/// Records argv[0] and the folder the program starts in, for programFile(). Called first thing
/// by main(), before anything changes the current folder.
void rememberProgramName(const char* argv0);

/// The running program's file: findProgramFile("/proc/self/exe", argv[0] given to
/// rememberProgramName, $PATH); empty when it cannot be found.
std::filesystem::path programFile();

/// The program children run by default: `pointfan` beside the running program (it starts fast
/// and hands module commands to pointfan-modules itself), else the running program.
std::filesystem::path childProgram();

}  // namespace pf::cli
