// pcl-hoppe: Hoppe, DeRose, Duchamp, McDonald & Stuetzle (1992) as PCL implements it: the
// signed distance of each grid node to the tangent plane of its nearest point, contoured by
// marching cubes.

#include "baselines/methods.h"
#include "baselines/pcl_adapter.h"

#include <pcl/search/kdtree.h>
#include <pcl/surface/marching_cubes_hoppe.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace pf::baselines::detail {

namespace {

// Grid nodes within this many voxels of the bounding box edge are never contoured by PCL's
// marching cubes (it skips the outermost layer): keep the points at least this far inside.
constexpr double kMarginVoxels = 2.0;
// More grid nodes than this would need over 8 GB for the grid and take hours of nearest-point
// queries; refuse rather than exhaust the machine.
constexpr double kMaxGridNodes = 2.0e9;

}  // namespace

void runPclHoppe(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  const double voxel =
      derivedLength(options.hoppeVoxel, options.hoppeVoxelSpacings, input.spacing, "hoppeVoxel");
  if (!(options.hoppeIgnoreVoxels >= 0)) {
    throw InputError("hoppeIgnoreVoxels: must be >= 0, got " +
                     std::to_string(options.hoppeIgnoreVoxels));
  }
  if (!(options.hoppeExtendGrid >= 0)) {
    throw InputError("hoppeExtendGrid: must be >= 0, got " +
                     std::to_string(options.hoppeExtendGrid));
  }

  const pointcloud::BoundingBox box = pointcloud::boundingBox(input.cloud.positions);
  const Eigen::Vector3d size = box.diagonal();
  if (options.hoppeGrid < 0 || options.hoppeGrid == 1 || options.hoppeGrid == 2)
    throw InputError("hoppeGrid: must be 0 (from the voxel) or at least 3 nodes, got " +
                     std::to_string(options.hoppeGrid));
  // PCL extends the box by the same fraction on every axis; with the margin kept, take enough
  // for it on the thinnest one.
  double extend = options.hoppeExtendGrid;
  Eigen::Vector3i resolution = Eigen::Vector3i::Constant(options.hoppeGrid);
  if (options.hoppeGrid == 0) {
    if (options.hoppeKeepMargin)
      extend = std::max(extend, 2.0 * kMarginVoxels * voxel / size.minCoeff());
    const Eigen::Vector3d extended = size * (1.0 + extend);
    for (int a = 0; a < 3; ++a)
      resolution[a] = std::max(3, static_cast<int>(std::ceil(extended[a] / voxel)));
  }
  const double nodes = double(resolution[0]) * resolution[1] * resolution[2];
  if (nodes > kMaxGridNodes) {
    throw InputError("hoppeVoxel: " + std::to_string(voxel) + " gives a grid of " +
                     std::to_string(nodes) + " nodes, more than " + std::to_string(kMaxGridNodes) +
                     "; choose a larger voxel");
  }

  reportProgress(options.progress, "hoppe", 0.0);
  auto convert = conversionStep(result);
  const auto cloud = toPclPointNormals(input.cloud);
  convert.stop();
  auto library = libraryStep(result, "hoppe");
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
  tree->setInputCloud(cloud);
  pcl::MarchingCubesHoppe<pcl::PointNormal> hoppe;
  hoppe.setIsoLevel(0.0f);
  hoppe.setGridResolution(resolution[0], resolution[1], resolution[2]);
  hoppe.setPercentageExtendGrid(static_cast<float>(extend));
  // PCL compares this with the squared distance to the nearest point; far nodes stay NaN and
  // their cells are not contoured, so no surface appears away from the data. PCL's default,
  // -1, evaluates every node.
  const double ignore = options.hoppeIgnoreVoxels * voxel;
  hoppe.setDistanceIgnore(ignore > 0 ? static_cast<float>(ignore * ignore) : -1.0f);
  hoppe.setInputCloud(cloud);
  hoppe.setSearchMethod(tree);
  pcl::PointCloud<pcl::PointNormal> vertices;
  std::vector<pcl::Vertices> polygons;
  hoppe.reconstruct(vertices, polygons);
  tree.reset();
  library.stop();
  reportProgress(options.progress, "hoppe", 1.0);

  if (options.hoppeGrid == 0) {
    result.parameters["hoppe_voxel"] = voxel;
    result.parameters["hoppe_voxel_spacings"] = voxel / input.spacing;
  }
  result.parameters["hoppe_grid_x"] = resolution[0];
  result.parameters["hoppe_grid_y"] = resolution[1];
  result.parameters["hoppe_grid_z"] = resolution[2];
  result.parameters["hoppe_extend_grid"] = extend;
  result.parameters["hoppe_ignore_distance"] = ignore;
  // Marching cubes gives every triangle its own three vertices; the copies of one vertex differ
  // by rounding only (the shared edge is interpolated from either end).
  const double cell = (size * (1.0 + extend)).cwiseQuotient(resolution.cast<double>()).minCoeff();
  result.parameters["weld_tolerance"] = 1e-3 * cell;

  const auto convertBack = conversionStep(result);
  auto& positions = result.mesh.vertices.positions;
  positions.reserve(vertices.size());
  for (const auto& p : vertices) positions.emplace_back(p.x, p.y, p.z);
  result.mesh.faces = fromPclPolygons(polygons);
}

}  // namespace pf::baselines::detail
