#pragma once
// A spatially coherent order of points along a Morton (Z-order) curve, so that work done point
// after point (kd-tree queries, neighbourhoods) touches memory that is already in cache.

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// The point indices sorted by the Morton code of their coordinates, quantised to 21 bits per
/// axis over the bounding box (so coordinates far from the origin, e.g. survey data at 10^6 m,
/// are ordered as well as those near it). Ties (equal codes) keep the index order, so the
/// result is a permutation that does not depend on the thread count. Non-finite coordinates
/// are ordered first; callers reject them before. `threads` 0 = all cores.
std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions,
                                       int threads = 0);

}  // namespace pf::pointcloud
