#pragma once
// The point of a triangle closest to a point, and their distance: the one implementation, for
// the core's fan distance (fan_distance.h) and eval's closest-point queries (eval/closest_point.h).

#include <Eigen/Core>

namespace pf::pointcloud {

/// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection,
/// 5.1.5, in double precision); a degenerate triangle (area negligible against its longest
/// edge) is treated as its three edges.
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// |p - closestPointOnTriangle(p, a, b, c)|, model units.
double pointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace pf::pointcloud
