#pragma once
// Internal to pf::baselines: one entry point per method, each in its own translation unit
// (CGAL, PCL and Open3D are expensive to compile and never meet in one file). Not installed,
// not included from outside baselines/.

#include "baselines/reconstruction.h"

#include <vector>

namespace pf::baselines::detail {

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
