#include "apps/pointfan/demo_pipeline.h"

#include "apps/pointfan/cli.h"

#include <algorithm>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <utility>

namespace pf::cli {

std::string PipelineStep::commandLine() const {
  std::string s = "pointfan";
  for (const auto& a : result.args) s += " " + a;
  return s;
}

Pipeline::Pipeline(PipelineOptions options) : options_(std::move(options)) {}

StepId Pipeline::run(const std::string& name, std::vector<std::string> command,
                     const StepOptions& options) {
  const StepId id{steps_.size()};
  reportProgress(options_.progress, options_.label + ": " + name,
                 double(id.index) / double(std::max<std::size_t>(1, options_.plannedSteps)));
  if (options.inherit)
    command.insert(command.end(), options_.inherited.begin(), options_.inherited.end());
  ChildLimits limits = options_.limits;
  if (options.seconds > 0) limits.seconds = options.seconds;
  steps_.push_back({name, runChild(command, limits, options_.stepsDir / (name + ".json"))});
  const ChildResult& r = steps_.back().result;
  if (options_.log) {
    std::ostringstream line;
    line << options_.label << ": " << name << ": " << r.describe() << " (" << std::fixed
         << std::setprecision(1) << r.wallSeconds << " s)\n";
    *options_.log << line.str();
  }
  if (options.required && !r.ok())
    throw JobFailed(options_.label + " step '" + name + "' " + r.describe() + ": " + r.stderrTail);
  return id;
}

}  // namespace pf::cli
