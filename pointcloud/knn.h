#pragma once
// k nearest neighbours of points, behind our own class (the kd-tree library stays in knn.cpp).

#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace pf::pointcloud {

/// Throws InputError "point I: coordinate not finite (x, y, z)" for the first point with a
/// coordinate that is NaN or infinite.
void requireFinitePositions(const std::vector<Eigen::Vector3d>& positions);

/// One neighbour of a query: its index in the caller's point order and its squared distance
/// (model units squared, computed in double from the original coordinates).
struct Neighbour {
  std::uint32_t index = 0;
  double squaredDistance = 0;
};

/// Reusable per-thread working memory of KnnIndex queries (so that a loop over 10^6 points does
/// not allocate per query). One per thread; never shared between threads at once.
struct KnnScratch {
  std::vector<std::uint32_t> treeIndices;
  std::vector<float> treeDistances;
};

/// Options of KnnIndex::allNearest.
struct KnnOptions {
  int threads = 0;  ///< worker threads, 0 = all cores
  ProgressCallback progress;
};

/// The k nearest neighbours of every point, flat: row i (`indices[i * k .. (i + 1) * k)`) holds
/// the neighbours of point i, nearest first (ties by index), never i itself.
struct KnnGraph {
  int k = 0;                             ///< neighbours per point (min(requested, n - 1))
  std::vector<std::uint32_t> indices;    ///< n * k entries, caller's order
  std::vector<double> squaredDistances;  ///< n * k entries, model units squared
  std::size_t size() const { return k > 0 ? indices.size() / std::size_t(k) : 0; }
};

/// A kd-tree over a fixed set of points, built once and queried many times from many threads.
///
/// Internally the points are stored in Morton order (see morton.h), centred on their bounding
/// box and in single precision, which makes the tree small and the queries cache friendly; the
/// candidates it finds are then re-ranked by their exact double-precision distances, so
/// results are nearest first with ties broken by the smaller index. Every index in a result
/// refers to the caller's order. The index keeps a pointer to `positions`: they must outlive
/// it unchanged. At most 2^32 - 1 points.
class KnnIndex {
 public:
  /// Builds the tree. Throws InputError naming the point when a coordinate is not finite, or
  /// when there are 2^32 points or more. `threads` 0 = all cores (for the Morton sort).
  explicit KnnIndex(const std::vector<Eigen::Vector3d>& positions, int threads = 0);
  ~KnnIndex();
  KnnIndex(KnnIndex&&) noexcept;
  KnnIndex& operator=(KnnIndex&&) noexcept;
  KnnIndex(const KnnIndex&) = delete;
  KnnIndex& operator=(const KnnIndex&) = delete;

  /// Number of points indexed.
  std::size_t size() const;

  /// The points in the tree's Morton order: iterating queries in this order is cache friendly.
  const std::vector<std::uint32_t>& order() const;

  /// The min(k, n - 1) nearest points of point `point` (an index into the positions), nearest
  /// first, ties by index, excluding `point` itself (but including other points at distance 0).
  /// Thread safe; `scratch` must be owned by the calling thread.
  void nearestOfPoint(std::uint32_t point, int k, std::vector<Neighbour>& out,
                      KnnScratch& scratch) const;

  /// The min(k, n) nearest points of an arbitrary position, nearest first, ties by index.
  std::vector<Neighbour> nearest(const Eigen::Vector3d& query, int k) const;

  /// The k nearest neighbours of every point (nearestOfPoint for all), computed in parallel in
  /// Morton order and returned in the caller's order. Throws InputError when k < 1.
  KnnGraph allNearest(int k, const KnnOptions& options = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pf::pointcloud
