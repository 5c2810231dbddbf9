#pragma once
// The reduction error of Linsen (2001), Figure 7: the distance from points to the triangle fans
// of a (reduced) cloud.
//
// Why in the core and not in eval/: it is the paper's measure of a reduction, and `pointfan
// reduce --measure` runs in the lean program, which links pf::pointcloud only; eval/ would bring
// Embree and OpenCV into it (and into the Python module's reduction). It needs nothing eval has:
// the kd-tree and the point-triangle distance are the core's (triangle_distance.h).

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <vector>

namespace pf::pointcloud {

/// Distance from points to the triangle fans of a cloud, the reduction error of Figure 7.
struct FanDistance {
  double mean = 0;  ///< mean unsigned distance, model units
  double p95 = 0;   ///< 95th percentile
  double max = 0;   ///< largest
};

/// Distance from each of `points` to the surface made of the triangle fans (p, q_i, q_{i+1}) of
/// `cloud` (every point with its LocalRing of `k` neighbours; open rings give no triangle across
/// their gap): for each query point, the triangles of the fans of its `searchPoints` nearest
/// points of `cloud` are tested exactly (point-to-triangle distance); with no triangle near, the
/// distance to the nearest point. In parallel (threads, 0 = all cores).
FanDistance distanceToFans(const std::vector<Eigen::Vector3d>& points, const PointCloud& cloud,
                           int k = 8, int searchPoints = 8, int threads = 0);

}  // namespace pf::pointcloud
