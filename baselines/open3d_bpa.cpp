// open3d-bpa: Open3D's ball pivoting (Bernardini, Mittleman, Rushmeier, Silva & Taubin 1999):
// balls of growing radius roll over the oriented points and keep the triangles they rest on.

#include "baselines/methods.h"
#include "baselines/open3d_adapter.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace pf::baselines::detail {

void runOpen3dBpa(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  std::vector<double> radii = options.bpaRadii;
  if (radii.empty()) {
    const double base =
        derivedLength(0, options.bpaRadiusSpacings, input.spacing, "bpaRadiusSpacings");
    // Growing radii close the holes the smallest ball falls through where sampling is sparse.
    radii = {base, 2.0 * base, 4.0 * base};
  }
  for (double r : radii) {
    if (!(r > 0 && std::isfinite(r)))
      throw InputError("bpaRadii: every radius must be positive, got " + std::to_string(r));
  }
  std::sort(radii.begin(), radii.end());

  reportProgress(options.progress, "ball pivoting", 0.0);
  auto convert = conversionStep(result);
  const open3d::geometry::PointCloud cloud = toOpen3d(input.cloud);
  convert.stop();
  const QuietOpen3d quiet;
  auto library = libraryStep(result, "ball_pivoting");
  auto mesh = open3d::geometry::TriangleMesh::CreateFromPointCloudBallPivoting(cloud, radii);
  library.stop();
  reportProgress(options.progress, "ball pivoting", 1.0);

  for (std::size_t i = 0; i < radii.size(); ++i) {
    result.parameters["bpa_radius_" + std::to_string(i)] = radii[i];
  }
  result.parameters["bpa_radius_spacings"] = radii.front() / input.spacing;
  const auto convertBack = conversionStep(result);
  if (mesh) result.mesh = fromOpen3d(*mesh);
  mesh.reset();
}

}  // namespace pf::baselines::detail
