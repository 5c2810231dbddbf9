#pragma once
// What the tests of fanCover and selectFanTriangles share: the fans of a cloud and small views
// of triangle lists.

#include "pointcloud/fans.h"
#include "pointcloud/normals.h"

#include <Eigen/Core>

#include <cstdint>
#include <set>
#include <vector>

namespace pf::test {

/// n normals +z.
inline std::vector<Eigen::Vector3f> upNormals(std::size_t n) {
  return std::vector<Eigen::Vector3f>(n, Eigen::Vector3f::UnitZ());
}

/// The points that are corners of some triangle.
inline std::set<std::uint32_t> usedPoints(const std::vector<pointcloud::Triangle>& triangles) {
  std::set<std::uint32_t> used;
  for (const pointcloud::Triangle& t : triangles) used.insert(t.begin(), t.end());
  return used;
}

/// The oriented normals (with their neighbourhoods) and the distinct fan triangles of a cloud,
/// in the caller's order.
struct Fans {
  pointcloud::NormalResult normals;
  pointcloud::FanTriangles all;
};

inline Fans fansOf(const pointcloud::PointCloud& c) {
  Fans f{pointcloud::computeOrientedNormals(c), {}};
  f.all = pointcloud::fanTriangles(f.normals.neighbourhoods, c.positions);
  return f;
}

}  // namespace pf::test
