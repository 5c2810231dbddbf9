#pragma once
// Internal to pf::baselines: conversions between pointfan's types and Open3D's. Included only
// by the open3d_*.cpp translation units.

#include "pointcloud/point_cloud.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>

namespace pf::baselines::detail {

/// Silences Open3D's logging (it prints to stdout; a library of ours never prints) for the
/// lifetime of the object, restoring the previous level afterwards. Open3D errors still
/// arrive as exceptions.
class QuietOpen3d {
 public:
  QuietOpen3d() : manager_(open3d::utility::VerbosityLevel::Error) { manager_.Enter(); }
  ~QuietOpen3d() { manager_.Exit(); }
  QuietOpen3d(const QuietOpen3d&) = delete;
  QuietOpen3d& operator=(const QuietOpen3d&) = delete;

 private:
  open3d::utility::VerbosityContextManager manager_;
};

/// Positions, and normals where the cloud has them.
inline open3d::geometry::PointCloud toOpen3d(const pointcloud::PointCloud& cloud) {
  open3d::geometry::PointCloud out;
  out.points_ = cloud.positions;
  if (cloud.hasNormals()) {
    out.normals_.reserve(cloud.size());
    for (const auto& n : cloud.normals) out.normals_.push_back(n.cast<double>());
  }
  return out;
}

/// Vertices and triangles (Open3D's are counter-clockwise seen from outside too).
inline pointcloud::TriangleMesh fromOpen3d(const open3d::geometry::TriangleMesh& mesh) {
  pointcloud::TriangleMesh out;
  out.vertices.positions = mesh.vertices_;
  out.faces.reserve(mesh.triangles_.size());
  for (const auto& t : mesh.triangles_) {
    out.faces.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                         static_cast<std::uint32_t>(t[2])});
  }
  return out;
}

}  // namespace pf::baselines::detail
