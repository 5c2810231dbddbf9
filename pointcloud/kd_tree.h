#pragma once
// The core's kd-tree: the one place that adapts the kd-tree library (nanoflann, kept in
// kd_tree.cpp), for every module. KnnIndex (knn.h), MutableKnn (mutable_knn.h), eval's
// closest-point index and registration's nearest neighbours all search through it.

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace pf::pointcloud {

/// The squared distance the kd-tree computes, dx*dx + dy*dy + dz*dz summed left to right in
/// `Scalar` (the query minus the point): a linear scan that uses it agrees with the tree bit
/// for bit.
template <typename Scalar>
inline Scalar treeSquaredDistance(const Eigen::Matrix<Scalar, 3, 1>& query,
                                  const Eigen::Matrix<Scalar, 3, 1>& point) {
  Scalar r = 0;
  for (int i = 0; i < 3; ++i) {
    const Scalar d = query[i] - point[i];
    r += d * d;
  }
  return r;
}

/// The k nearest points by (squared distance, rank key), skipping absent ones: the result of
/// KdTree::nearestRanked and of a linear scan through offer(). A point `id` is present when
/// flags[id] != absent (read with relaxed atomic loads, so that another thread may write them
/// with atomic stores meanwhile) and id != exclude; points of equal distance are ordered by
/// rank[id] (the index itself when rank is null), then by id. The tree hands over tree slots,
/// mapped to ids through `slots` (null: slot = id). worstDist() is inflated slightly so that the
/// tree also hands over points tied with the current k-th: the answer is one well-defined list
/// that does not depend on the tree's layout.
class RankedNearest {
 public:
  /// `items` is working memory (cleared here), which holds the answer nearest first.
  RankedNearest(std::size_t capacity, const char* flags, char absent, const std::uint32_t* slots,
                const std::uint32_t* rank, std::uint32_t exclude,
                std::vector<std::pair<double, std::uint64_t>>& items)
      : capacity_(capacity),
        flags_(flags),
        absent_(absent),
        slots_(slots),
        rank_(rank),
        exclude_(exclude),
        items_(items) {
    items_.clear();
  }
  /// Offers point `id` at squared distance `dist`.
  void offer(double dist, std::uint32_t id) {
    if (__atomic_load_n(flags_ + id, __ATOMIC_RELAXED) == absent_ || id == exclude_) return;
    const std::uint64_t key = (std::uint64_t(rank_ ? rank_[id] : id) << 32) | id;
    const std::pair<double, std::uint64_t> item{dist, key};
    if (items_.size() == capacity_) {
      if (!(item < items_.back())) return;
      items_.pop_back();
    }
    // Inserted from the back, shifting the farther ones: where upper_bound and insert would put
    // it (the keys are distinct), without a call to memmove per offer.
    items_.push_back(item);
    std::size_t at = items_.size() - 1;
    for (; at > 0 && item < items_[at - 1]; --at) items_[at] = items_[at - 1];
    items_[at] = item;
  }
  /// The answer's ids, nearest first, into `out` (cleared).
  void ids(std::vector<std::uint32_t>& out) const {
    out.clear();
    for (const auto& it : items_) out.push_back(std::uint32_t(it.second & 0xffffffffu));
  }

  // The tree's result-set interface (kd_tree.cpp).
  bool addPoint(double dist, std::uint32_t slot) {
    offer(dist, slots_ ? slots_[slot] : slot);
    return true;
  }
  double worstDist() const {
    if (items_.size() < capacity_) return std::numeric_limits<double>::max();
    // Relative slack well above the rounding of the tree's incremental box distances.
    constexpr double kTieSlack = 1e-9;
    return items_.back().first * (1 + kTieSlack) + std::numeric_limits<double>::min();
  }
  bool full() const { return items_.size() == capacity_; }

 private:
  std::size_t capacity_;
  const char* flags_;
  char absent_;
  const std::uint32_t* slots_;
  const std::uint32_t* rank_;
  std::uint32_t exclude_;
  std::vector<std::pair<double, std::uint64_t>>& items_;
};

/// An exact kd-tree over a fixed array of 3-d points in `Scalar` (float or double), built once
/// in the constructor and then searched from any number of threads at once. The tree refers to
/// `points`, which must outlive it unchanged; indices are positions in that array ("slots").
/// Distances are squared, in Scalar, as treeSquaredDistance computes them; among equal
/// distances the order is the tree's (use nearestRanked for a defined tie order).
template <typename Scalar>
class KdTree {
 public:
  using Point = Eigen::Matrix<Scalar, 3, 1>;  ///< a point or query, model units

  /// Builds the tree; `leafSize` = points per leaf (the library's leaf_max_size).
  explicit KdTree(const std::vector<Point>& points, int leafSize = 10);
  ~KdTree();
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  std::size_t size() const;  ///< points in the tree

  /// The min(k, size()) nearest points to `query`, nearest first, into indices[0..) and
  /// squaredDistances[0..) (k entries each); returns how many were found.
  std::size_t nearest(const Point& query, std::size_t k, std::uint32_t* indices,
                      Scalar* squaredDistances) const;

  /// The nearest point strictly nearer than sqrt(squaredBound): false when there is none.
  /// Branches beyond the bound are never entered (cheap for queries far from every point).
  bool nearestWithin(const Point& query, Scalar squaredBound, std::uint32_t& index,
                     Scalar& squaredDistance) const;

  /// Offers the points near `query` to `result` (its k nearest, at least, by tree slot).
  void nearestRanked(const Point& query, RankedNearest& result) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

extern template class KdTree<float>;
extern template class KdTree<double>;

}  // namespace pf::pointcloud
