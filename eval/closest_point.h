#pragma once
// Closest-point queries against a triangle mesh or a point set: the distance measure of the
// geometric metrics (eval/geometric_metrics.h) and the spacing estimate of splat rendering.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/triangle_distance.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace pf::eval {

/// The closest point of a mesh or a point set to a query point.
struct ClosestHit {
  double distance = std::numeric_limits<double>::infinity();  ///< model units
  Eigen::Vector3d point = Eigen::Vector3d::Zero();            ///< the closest point
  /// Unit face normal (counter-clockwise winding) for a mesh, the point's normal for a point
  /// set with normals, else zero.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  std::int64_t primitive = -1;  ///< face or point index; -1 when the set is empty
};

/// The point of triangle (a, b, c) closest to p: the core's (pointcloud/triangle_distance.h),
/// the one implementation shared with the reduction's fan distance.
using pointcloud::closestPointOnTriangle;

/// A search structure over a mesh's faces (an Embree BVH queried with rtcPointQuery and an
/// exact double-precision point-to-triangle callback) or a point set (a kd-tree). Queries are
/// thread-safe.
class ClosestPointIndex {
 public:
  /// Over the faces of `mesh` (copied). Throws InputError when it has no faces, a face index
  /// is out of range or a coordinate is not finite.
  explicit ClosestPointIndex(const pointcloud::TriangleMesh& mesh);
  /// Over the points of `cloud` (copied; normals kept where present). Throws InputError for
  /// an empty cloud or a non-finite coordinate.
  explicit ClosestPointIndex(const pointcloud::PointCloud& cloud);
  ~ClosestPointIndex();
  ClosestPointIndex(const ClosestPointIndex&) = delete;
  ClosestPointIndex& operator=(const ClosestPointIndex&) = delete;

  /// Whether this index is over faces (true) or points (false).
  bool overFaces() const;

  /// The closest point to `p`.
  ClosestHit closest(const Eigen::Vector3d& p) const;

  /// For a point set: the distance from point `i` to the nearest other point (0 for a
  /// duplicate), infinity when the set holds one point. Throws std::logic_error over faces.
  double nearestOther(std::size_t i) const;

  /// closest() for every query, in parallel on `threads` threads (0 = all cores), reporting
  /// progress as stage `stage`.
  std::vector<ClosestHit> closestAll(const std::vector<Eigen::Vector3d>& queries, int threads = 0,
                                     const ProgressCallback& progress = {},
                                     const std::string& stage = "distances") const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pf::eval
