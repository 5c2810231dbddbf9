#pragma once
// Exact k nearest neighbours over a point set that loses and gains points: the kd-tree of the
// reduction (Section 5.1, pointcloud/reduction.h) and the refinement (5.3).

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace pf::pointcloud {

/// How a MutableKnn starts and rebuilds its kd-tree. None of it changes a query's answer.
struct MutableKnnOptions {
  const std::vector<bool>* present = nullptr;           ///< see MutableKnn's constructor
  const std::vector<std::uint32_t>* tieRank = nullptr;  ///< see MutableKnn's constructor
  /// The positions lie along a Morton curve already (ascending index), as the reduction's do:
  /// the tree's copies keep that order instead of sorting again.
  bool mortonOrdered = false;
  /// Rebuild the tree after removals on a thread of its own, searching the old one until the
  /// new one is done (the reduction's loop did not have to wait for its three rebuilds, 0.27 s
  /// at 10^6 points). Rebuilds after many additions stay in the caller's thread.
  bool backgroundRebuild = false;
};

/// Exact k-nearest-neighbour queries over a point set that changes: points can be removed and
/// appended. Distances are squared Euclidean, evaluated as dx*dx + dy*dy + dz*dz (left to right),
/// and ties are broken by the smaller index, so that the answer is one well-defined list that a
/// brute-force search reproduces bit for bit. Removed points stay in the kd-tree, skipped, until
/// they make up half of it; appended points are searched linearly until there are enough of
/// them to rebuild. Holds a pointer to `positions`, which may grow (append) but must outlive it.
class MutableKnn {
 public:
  /// Every index of `positions` is present at the start unless `present` (same size) says no.
  /// With `tieRank` (one distinct value per index, outliving this), points of equal distance
  /// are ordered by tieRank[i] instead of i.
  explicit MutableKnn(const std::vector<Eigen::Vector3d>& positions,
                      const std::vector<bool>* present = nullptr,
                      const std::vector<std::uint32_t>* tieRank = nullptr);
  /// As above, with the options of the tree's builds (MutableKnnOptions).
  MutableKnn(const std::vector<Eigen::Vector3d>& positions, const MutableKnnOptions& options);
  ~MutableKnn();
  MutableKnn(const MutableKnn&) = delete;
  MutableKnn& operator=(const MutableKnn&) = delete;

  /// Removes point `i` (present) from the searchable set.
  void remove(std::uint32_t i);
  /// Adds point `i`, which must be positions.size() - 1 (just appended) or a removed point.
  void add(std::uint32_t i);
  bool present(std::uint32_t i) const;  ///< whether point `i` is in the searchable set
  std::size_t presentCount() const;     ///< points in the searchable set

  /// The `k` nearest present points to `query` other than `exclude`, nearest first (ties by
  /// index); fewer when fewer are present. Not thread-safe against remove/add.
  void nearest(const Eigen::Vector3d& query, std::size_t k, std::uint32_t exclude,
               std::vector<std::uint32_t>& out) const;

  /// nearest() from another thread while this one removes points, for sets that only lose
  /// points (points added since the last build are not seen): searches the tree as it stands,
  /// skipping points with removed[id] != 0 (an array the remover writes with atomic stores)
  /// instead of reading this object's own flags. The answer is the nearest points of a set
  /// between those present when the search ended and those present when it began.
  void nearestConcurrently(const Eigen::Vector3d& query, std::size_t k, std::uint32_t exclude,
                           const char* removed, std::vector<std::uint32_t>& out) const;

  std::size_t rebuilds() const;  ///< kd-tree builds so far (the first included)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pf::pointcloud
