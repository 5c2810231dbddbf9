// pcl-gp3: PCL's greedy projection triangulation (Marton, Rusu & Beetz 2009): each point's
// neighbours are projected into its tangent plane and connected greedily.

#include "baselines/methods.h"
#include "baselines/pcl_adapter.h"

#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>

#include <cmath>
#include <string>

namespace pf::baselines::detail {

void runPclGp3(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  const double radius = derivedLength(options.gp3SearchRadius, options.gp3RadiusSpacings,
                                      input.spacing, "gp3SearchRadius");
  if (!(options.gp3Mu > 0))
    throw InputError("gp3Mu: must be positive, got " + std::to_string(options.gp3Mu));
  if (options.gp3MaxNeighbours < 3) {
    throw InputError("gp3MaxNeighbours: must be at least 3, got " +
                     std::to_string(options.gp3MaxNeighbours));
  }
  if (!(options.gp3MinAngleDeg > 0 && options.gp3MinAngleDeg < 60 && options.gp3MaxAngleDeg > 60 &&
        options.gp3MaxAngleDeg < 180 && options.gp3MaxSurfaceAngleDeg > 0 &&
        options.gp3MaxSurfaceAngleDeg < 180)) {
    throw InputError(
        "gp3 angles: need 0 < min < 60 < max < 180 and 0 < surface angle < 180 degrees, got min " +
        std::to_string(options.gp3MinAngleDeg) + ", max " + std::to_string(options.gp3MaxAngleDeg) +
        ", surface " + std::to_string(options.gp3MaxSurfaceAngleDeg));
  }
  const double degree = M_PI / 180.0;

  reportProgress(options.progress, "greedy projection", 0.0);
  auto convert = conversionStep(result);
  const auto cloud = toPclPointNormals(input.cloud);
  convert.stop();
  auto library = libraryStep(result, "greedy_projection");
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
  tree->setInputCloud(cloud);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(radius);
  gp3.setMu(options.gp3Mu);
  gp3.setMaximumNearestNeighbors(options.gp3MaxNeighbours);
  gp3.setMaximumSurfaceAngle(options.gp3MaxSurfaceAngleDeg * degree);
  gp3.setMinimumAngle(options.gp3MinAngleDeg * degree);
  gp3.setMaximumAngle(options.gp3MaxAngleDeg * degree);
  // Matched: the normals are oriented consistently already (input or computeOrientedNormals),
  // so PCL may trust them; PCL's default and its tutorial leave both off.
  gp3.setNormalConsistency(options.gp3NormalConsistency);
  gp3.setConsistentVertexOrdering(options.gp3NormalConsistency);
  gp3.setInputCloud(cloud);
  gp3.setSearchMethod(tree);
  std::vector<pcl::Vertices> polygons;
  gp3.reconstruct(polygons);
  tree.reset();
  library.stop();
  reportProgress(options.progress, "greedy projection", 1.0);

  result.parameters["gp3_search_radius"] = radius;
  result.parameters["gp3_search_radius_spacings"] = radius / input.spacing;
  result.parameters["gp3_mu"] = options.gp3Mu;
  result.parameters["gp3_max_neighbours"] = options.gp3MaxNeighbours;
  result.parameters["gp3_max_surface_angle_deg"] = options.gp3MaxSurfaceAngleDeg;
  result.parameters["gp3_min_angle_deg"] = options.gp3MinAngleDeg;
  result.parameters["gp3_max_angle_deg"] = options.gp3MaxAngleDeg;
  result.choices["gp3_normal_consistency"] = options.gp3NormalConsistency ? "on" : "off";

  const auto convertBack = conversionStep(result);
  result.mesh.vertices.positions = input.cloud.positions;
  result.mesh.faces = fromPclPolygons(polygons);
}

}  // namespace pf::baselines::detail
