#pragma once
// The geometry `pointfan demo` builds around the commands it runs: the merge moved into the
// frame of the reference, and the modelling examples of Section 6 placed by the object's shape.

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>

namespace pf::cli {

/// Moves the merged cloud `mergedPly` (positions, normals, per-point scanner positions and the
/// `pointfan_scanner` comments) and the poses of `registeredConf` by the rigid `pose`:
/// p -> pose p, P -> pose P. Both files are rewritten atomically. The demo's merge is in the
/// first scan's frame; with `pose` the first scan's true pose it lands in the reference's.
void moveMerge(const std::filesystem::path& mergedPly, const std::filesystem::path& registeredConf,
               const Eigen::Matrix4d& pose);

/// The point of `cloud` farthest from `from` (the first of equals; `from` itself when the cloud
/// is empty).
Eigen::Vector3d farthestPoint(const pointcloud::PointCloud& cloud, const Eigen::Vector3d& from);

/// n points on a Fibonacci spiral over the sphere (near-uniform spacing, so that the fans
/// close), with outward unit normals.
pointcloud::PointCloud fibonacciSphere(const Eigen::Vector3d& centre, double radius, std::size_t n);

/// The modelling examples of Section 6 for any object, placed by its shape.
struct ModellingPlan {
  /// An edit file for `pointfan edit`: the part around the point farthest from the centroid
  /// (radius 12 % of the bounding-box diagonal) pulled outward by 6 % of the diagonal, with a
  /// smooth falloff of 12 % of it.
  nlohmann::json pullEdit;
  /// For `pointfan csg --op difference`: 6,000 points on a sphere of radius 12 % of the
  /// diagonal, with outward normals, centred at the point farthest from the pulled one.
  pointcloud::PointCloud biteSphere;
};

/// The plan for `cloud`.
ModellingPlan modellingPlan(const pointcloud::PointCloud& cloud);

}  // namespace pf::cli
