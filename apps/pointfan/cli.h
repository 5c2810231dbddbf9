#pragma once
// What every `pointfan` command shares: global options, the JSON figures, progress bars,
// timing, outputs that appear whole or not at all, and exit codes (see ../shared/CLI.md).

#include "apps/pointfan/exit_status.h"
#include "apps/pointfan/module_commands.h"
#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace pf::cli {

/// Wall-clock stopwatch in seconds.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Global options and services of one run of the program.
class Cli {
 public:
  // Global options (set by the parser).
  std::string jsonPath;      ///< --json PATH ("-" = stdout)
  int threads = 0;           ///< --threads N, 0 = all cores
  std::uint64_t seed = 1;    ///< --seed N
  bool quiet = false;        ///< --quiet
  bool dropInvalid = false;  ///< --drop-invalid

  /// The command's figures, written by finish() to --json.
  nlohmann::json json = nlohmann::json::object();

  /// Where human-readable text goes: stdout, or stderr when the JSON goes to stdout.
  std::ostream& out() const;

  /// A progress callback: draws a bar on stderr when it is a terminal and not --quiet, and
  /// asks the work to stop once SIGINT, SIGTERM or SIGHUP arrived.
  ProgressCallback progress() const;

  /// Read options carrying --drop-invalid and the progress callback.
  pointcloud::ReadOptions readOptions() const;

  /// Reads a file as readFile does, adding `dropped` to the JSON when --drop-invalid was used.
  /// Throws InputError when `path` is one of the command's output files (an input the command
  /// found inside another one, such as a scan listed in a .conf, is checked here).
  pointcloud::ReadResult read(const std::filesystem::path& path);

  /// Records the paths the parsed command line names, for the checks run() makes before the
  /// command's action: the outputs (`--json`, `--out`, `--hierarchy`, `--out-conf`, convert's
  /// OUT; see kOutputOptions in cli.cpp) and, as inputs, every other value of the command's
  /// options and positionals (and the FILE of NAME=FILE) that names an existing file.
  void recordPaths(const CLI::App& app);

  /// Registers an output path the command is about to write: after an interrupt, temporary
  /// files for it are removed before the program exits.
  void declareOutput(const std::filesystem::path& path);

  /// Records a step's time as json["seconds"][name].
  void time(const std::string& name, double seconds) { json["seconds"][name] = seconds; }

  /// Runs `work`, records its duration under `name`, and returns its result.
  template <typename F>
  auto timed(const std::string& name, F&& work) -> decltype(work()) {
    Stopwatch watch;
    if constexpr (std::is_void_v<decltype(work())>) {
      work();
      time(name, watch.seconds());
    } else {
      auto result = work();
      time(name, watch.seconds());
      return result;
    }
  }

  /// Sets the action the chosen subcommand runs after parsing.
  void setAction(std::function<int()> action) { action_ = std::move(action); }

  /// Checks the recorded paths (every output's folder exists, no output is an input or another
  /// output; InputError otherwise), runs the action, then writes the JSON atomically
  /// (seconds.total added); maps exceptions to exit codes (failureOf) and an interrupt to
  /// 128 + the signal.
  int run();

  /// Whether SIGINT, SIGTERM or SIGHUP was received.
  static bool interrupted();

  /// The first of SIGINT, SIGTERM, SIGHUP that was received; 0 when none was.
  static int interruptSignal();

  const std::vector<std::filesystem::path>& outputs() const { return outputs_; }

 private:
  std::function<int()> action_;
  /// A path the command line names as an output, and whether it is a folder the command makes.
  struct OutputPath {
    std::string option;  ///< --out, --json, ... (for the messages)
    std::filesystem::path path;
    bool folder = false;
  };
  void checkPaths() const;

  std::vector<std::filesystem::path> outputs_;
  std::vector<OutputPath> namedOutputs_;
  std::vector<std::filesystem::path> namedInputs_;
  Stopwatch total_;
};

/// Adds `--threads`, `--seed`, `--quiet`, `--json`, `--drop-invalid` to `app` (inherited by
/// subcommands, accepted before or after the command name).
void addGlobalOptions(CLI::App& app, Cli& cli);

/// Installs the handler of SIGINT, SIGTERM and SIGHUP (all three stop the command as Ctrl-C
/// does: no partial output, exit 128 + the signal) and the watchdog that ends the program so
/// within a second of the signal even when the running step does not report progress.
void installInterruptHandling(Cli& cli);

/// Peak resident memory of this process so far, bytes (for the commands' `peak_rss_bytes`).
std::size_t peakResidentBytes();

/// Throws InputError "PATH: no such file" unless `path` is an existing regular file.
void requireInputFile(const std::filesystem::path& path);

/// Fails before a long computation rather than after it: throws InputError naming `out` unless
/// it can be written as a file (its folder exists, it is not a folder, a device or a FIFO) and
/// it is not `input` (inputs are never touched). Cli::run makes these checks for the outputs
/// and inputs named on the command line; commands call this for inputs found otherwise.
void checkOutputPath(const std::filesystem::path& input, const std::filesystem::path& out);

/// requireInputFile(input), then checkOutputPath(input, out).
void requireInputAndOutput(const std::filesystem::path& input, const std::filesystem::path& out);

/// Converts an Eigen vector to a JSON array.
template <typename V>
nlohmann::json toJson(const V& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// One function per command, defined in cmd_NAME.cpp, each adding its subcommand to `app`.
#define PF_COMMAND(name) void add_##name##_command(CLI::App& app, Cli& cli);
#include "apps/pointfan/commands.inc"
#undef PF_COMMAND

}  // namespace pf::cli
