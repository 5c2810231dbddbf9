#pragma once
// Section 3 of Linsen (2001): normals of the least-squares planes, oriented consistently by a
// minimal spanning tree over the Riemannian graph (Hoppe et al. 1992) or towards the scanner.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// How normals are oriented.
enum class Orientation {
  MinimalSpanningTree,  ///< Hoppe et al. 1992: propagate along the MST of weights 1 - |ni . nj|
  TowardsScanner,       ///< each normal faces its scan's scanner (PointCloud::scanners, scanIds)
  None,                 ///< leave the plane normals as fitted (sign arbitrary)
};

/// Options of computeOrientedNormals.
struct NormalOptions {
  NeighbourhoodOptions neighbourhood;  ///< k, candidates, angle limit, threads, progress
  Orientation orientation = Orientation::MinimalSpanningTree;
};

/// Neighbourhoods and oriented normals of a cloud.
struct NormalResult {
  /// The neighbourhoods; every ring is counter-clockwise seen from the side `normals` point to.
  Neighbourhoods neighbourhoods;
  std::vector<Eigen::Vector3f> normals;  ///< unit, oriented, one per point
  std::size_t components = 0;            ///< connected components oriented separately (MST)
  double secondsNeighbourhoods = 0;      ///< kNN + angle criterion
  double secondsNormals = 0;             ///< plane fits (when not done with the neighbourhoods)
  double secondsOrientation = 0;         ///< spanning tree and propagation
};

/// Computes neighbourhoods (computeNeighbourhoods), the plane normals and their orientation.
/// With MinimalSpanningTree each connected component is seeded at its point of largest z with
/// the normal pointing +z (outward on closed surfaces), so normals of closed objects point out.
/// Throws InputError for TowardsScanner when the cloud has no scanner positions.
NormalResult computeOrientedNormals(const PointCloud& cloud, const NormalOptions& options = {});

}  // namespace pf::pointcloud
