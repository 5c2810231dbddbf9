#pragma once
// Internal to pf::baselines: one entry point per method, each in its own translation unit
// (CGAL, PCL and Open3D are expensive to compile and never meet in one file). Not installed,
// not included from outside baselines/.

#include "baselines/reconstruction.h"

#include <chrono>
#include <string>
#include <vector>

namespace pf::baselines::detail {

/// Times one step of a method into result.seconds[step], from construction to stop() (or the
/// end of the scope). A library step is added to seconds["library"] as well, a conversion step
/// (to or from the library's types: ours, not the peer's) to seconds["conversion"], so that a
/// comparison charges the peer only for its own calls.
class StepTimer {
 public:
  enum class Kind { Library, Conversion };
  StepTimer(ReconstructionResult& result, std::string step, Kind kind)
      : result_(result),
        step_(std::move(step)),
        kind_(kind),
        start_(std::chrono::steady_clock::now()) {}
  StepTimer(const StepTimer&) = delete;
  StepTimer& operator=(const StepTimer&) = delete;
  ~StepTimer() { stop(); }
  /// Ends the step (once; later calls do nothing).
  void stop() {
    if (stopped_) return;
    stopped_ = true;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const char* account = kind_ == Kind::Library ? "library" : "conversion";
    result_.seconds[step_] += s;
    if (step_ != account) result_.seconds[account] += s;
  }

 private:
  ReconstructionResult& result_;
  std::string step_;
  Kind kind_;
  std::chrono::steady_clock::time_point start_;
  bool stopped_ = false;
};

/// A library step (see StepTimer).
inline StepTimer libraryStep(ReconstructionResult& result, std::string step) {
  return {result, std::move(step), StepTimer::Kind::Library};
}

/// A conversion to or from the library's types (see StepTimer), into seconds["conversion"].
inline StepTimer conversionStep(ReconstructionResult& result) {
  return {result, "conversion", StepTimer::Kind::Conversion};
}

/// What a method gets: distinct finite points (with unit oriented normals when the method
/// needs them), their spacing, the options; it fills result.mesh (raw: reconstruct() cleans
/// and orients it afterwards), result.parameters, result.seconds and result.warnings.
struct MethodInput {
  const pointcloud::PointCloud& cloud;
  double spacing;
  const ReconstructionOptions& options;
};

void runCgalDelaunay(const MethodInput& input, ReconstructionResult& result);
void runCgalAlpha(const MethodInput& input, ReconstructionResult& result);
void runCgalPoisson(const MethodInput& input, ReconstructionResult& result);
void runPclGp3(const MethodInput& input, ReconstructionResult& result);
void runPclHoppe(const MethodInput& input, ReconstructionResult& result);
void runOpen3dBpa(const MethodInput& input, ReconstructionResult& result);

/// open3d-tsdf over scans that all have intrinsics; `spacing` > 0 is the scans' point spacing.
/// Sets result.parameters["weld_tolerance"] for the vertices marching cubes duplicates.
void runOpen3dTsdf(const std::vector<RangeScan>& scans, double spacing,
                   const ReconstructionOptions& options, ReconstructionResult& result);

/// The length an option gives, or `spacings * spacing` when it is 0; throws InputError
/// naming `option` when the result is not a positive finite number.
double derivedLength(double given, double spacings, double spacing, const char* option);

}  // namespace pf::baselines::detail
