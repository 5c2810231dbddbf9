#pragma once
// Nearest-neighbour queries for the registration module, on the core's kd-tree
// (pointcloud/kd_tree.h, which keeps the kd-tree library out of every header).

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

namespace pf::registration {

/// Exact nearest-neighbour queries on a fixed set of points. The points are centred on their
/// centroid before they go into the (double-precision) tree, so coordinates far from the
/// origin keep their precision; queries and distances are in the caller's units. Queries are
/// const and may run from many threads at once.
class NearestNeighbours {
 public:
  /// Builds the tree over `points` (kept by index; the vector itself is not referenced).
  explicit NearestNeighbours(const std::vector<Eigen::Vector3d>& points);
  ~NearestNeighbours();
  NearestNeighbours(NearestNeighbours&&) noexcept;
  NearestNeighbours& operator=(NearestNeighbours&&) noexcept;

  std::size_t size() const;

  /// The nearest point to `query` at most `maxDistance` away (model units): its index and
  /// squared distance. Returns false when there is none (or the set is empty).
  bool nearest(const Eigen::Vector3d& query, double maxDistance, std::uint32_t& index,
               double& squaredDistance) const;

  /// The `k` nearest points to `query` (fewer when the set is smaller), nearest first.
  void knn(const Eigen::Vector3d& query, int k, std::vector<int>& indices,
           std::vector<float>& squaredDistances) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Median distance from a point to its nearest other point, over up to `maxQueries` points
/// taken at a fixed stride (model units); 0 for fewer than two distinct points.
double medianSpacing(const std::vector<Eigen::Vector3d>& points, std::size_t maxQueries = 20000);

/// Indices 0..n-1 thinned to at most `maxCount` at a fixed stride (all when maxCount is 0 or
/// at least n): a deterministic subsample.
std::vector<std::uint32_t> strideSample(std::size_t n, std::size_t maxCount);

}  // namespace pf::registration
