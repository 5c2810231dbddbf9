#pragma once
// Internal to pf::baselines: conversions between pointfan's types and CGAL's. Included only by
// the cgal_*.cpp translation units.

#include "pointcloud/point_cloud.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>

#include <utility>
#include <vector>

namespace pf::baselines::detail {

using CgalKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalPoint = CgalKernel::Point_3;
using CgalVector = CgalKernel::Vector_3;

/// Seeds CGAL's default random generator (a CGAL global, seeded from the clock otherwise), from
/// which its spatial sorts and surface mesher draw: with it, runs repeat.
inline void seedCgalRandom(std::uint64_t seed) {
  CGAL::get_default_random() = CGAL::Random(static_cast<unsigned int>(seed));
}

inline CgalPoint toCgal(const Eigen::Vector3d& p) {
  return CgalPoint(p.x(), p.y(), p.z());
}

inline Eigen::Vector3d fromCgal(const CgalPoint& p) {
  return {p.x(), p.y(), p.z()};
}

/// Points paired with their index in the cloud (CGAL triangulations keep it as vertex info).
inline std::vector<std::pair<CgalPoint, std::size_t>> toCgalIndexed(
    const pointcloud::PointCloud& cloud) {
  std::vector<std::pair<CgalPoint, std::size_t>> points;
  points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) points.emplace_back(toCgal(cloud.positions[i]), i);
  return points;
}

/// Points with their normals, for Poisson.
inline std::vector<std::pair<CgalPoint, CgalVector>> toCgalWithNormals(
    const pointcloud::PointCloud& cloud) {
  std::vector<std::pair<CgalPoint, CgalVector>> points;
  points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& n = cloud.normals[i];
    points.emplace_back(toCgal(cloud.positions[i]), CgalVector(n.x(), n.y(), n.z()));
  }
  return points;
}

}  // namespace pf::baselines::detail
