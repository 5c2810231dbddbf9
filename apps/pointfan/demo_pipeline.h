#pragma once
// The steps of `pointfan demo`: named child processes of this program, run one after the
// other, each kept with its command line, how it ended, its JSON figures and its time.

#include "apps/pointfan/subprocess.h"

#include "pointcloud/progress.h"

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

namespace pf::cli {

/// One step that ran: its name and how its child process ended (the command line, the JSON
/// figures and the wall-clock seconds are in the result).
struct PipelineStep {
  std::string name;
  ChildResult result;

  /// The step's command line as a user would type it: "pointfan ARGS...".
  std::string commandLine() const;
};

/// A handle to a step of a Pipeline: its place in the run order. Steps are never removed, so a
/// handle stays valid for the pipeline's lifetime (references into the pipeline do not: hold
/// handles across later runs).
struct StepId {
  std::size_t index = 0;
};

/// How one step runs.
struct StepOptions {
  bool required = false;  ///< a step that does not succeed stops the pipeline (JobFailed)
  /// Append the pipeline's inherited arguments (the demo's --threads and --seed).
  bool inherit = true;
  double seconds = 0;  ///< the step's time limit, seconds; 0 = the pipeline's
};

/// Options of a Pipeline.
struct PipelineOptions {
  std::filesystem::path stepsDir;      ///< each step's JSON figures go to stepsDir/NAME.json
  ChildLimits limits;                  ///< limits of every step (StepOptions::seconds overrides)
  std::vector<std::string> inherited;  ///< arguments appended to every step's command
  std::size_t plannedSteps = 1;        ///< how many steps the progress bar counts to
  std::string label = "demo";          ///< prefix of the log lines and progress stages
  ProgressCallback progress;           ///< "LABEL: NAME" before each step
  std::ostream* log = nullptr;         ///< one line per step: "LABEL: NAME: STATUS (SECONDS s)"
};

/// Named steps run one after the other as child processes of this program (runChild), so that
/// a step that crashes, fails or runs out of time is recorded and the pipeline carries on.
class Pipeline {
 public:
  explicit Pipeline(PipelineOptions options);

  /// Runs `command` (a pointfan command line without the program name) as the step `name`
  /// and returns its handle. Names are file names (stepsDir/NAME.json) and should be unique:
  /// the report refers to steps by handle. Throws JobFailed, naming the step and its last
  /// lines on stderr, when a required step does not succeed; Cancelled on Ctrl-C.
  StepId run(const std::string& name, std::vector<std::string> command,
             const StepOptions& options = {});

  /// The step behind a handle of this pipeline.
  const PipelineStep& operator[](StepId id) const { return steps_.at(id.index); }
  /// Its result.
  const ChildResult& result(StepId id) const { return (*this)[id].result; }
  /// Whether it succeeded.
  bool ok(StepId id) const { return result(id).ok(); }

  /// Every step that ran, in order.
  const std::vector<PipelineStep>& steps() const { return steps_; }

 private:
  PipelineOptions options_;
  std::vector<PipelineStep> steps_;
};

}  // namespace pf::cli
