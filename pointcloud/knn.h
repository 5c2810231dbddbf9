#pragma once
// k nearest neighbours of points, behind our own class (its kd-tree is the core's, kd_tree.h).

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
/// (model units squared, computed in double from the original coordinates), and its slot in
/// the index's Morton order (KnnIndex::order()[slot] == index), for callers that work on the
/// points in that order.
struct Neighbour {
  std::uint32_t index = 0;
  double squaredDistance = 0;
  std::uint32_t slot = 0;
};

/// Reusable per-thread working memory of KnnIndex queries (so that a loop over 10^6 points does
/// not allocate per query). One per thread; never shared between threads at once.
struct KnnScratch {
  std::vector<std::uint32_t> treeIndices;
  std::vector<float> treeDistances;
  // KnnSweep: the candidates of one cell block (centred float coordinates, tree slots), the
  // keys of one query's nearer candidates, one row, and the last k-th distance seen.
  std::vector<float> x, y, z;
  std::vector<std::uint32_t> slots;
  std::vector<std::uint32_t> runEnds;  // candidates end of each cell's run
  std::vector<float> runBoxes;         // each cell's box: x lo, x hi, y lo, y hi, z lo, z hi
  std::vector<float> distances;
  std::vector<std::uint64_t> keys;
  std::vector<Neighbour> row, treeRow;
  float lastKth = -1;
};

class KnnSweep;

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
  friend class KnnSweep;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The k nearest of every indexed point, answered a run of Morton-ordered points at a time,
/// with the same results as KnnIndex::nearestOfPoint for each of them (nearest first, ties by
/// index), 1.7-2x faster at 10^6 points (bench/knn: knn_bench, against the tree in the same
/// run).
///
/// Why by hand: a kd-tree answers each query from the root. Here the points are binned in the
/// cubic cells of one Morton depth (a cell's points are contiguous in the tree's order); the
/// block of cells within R of a cell is gathered once for all its points, and each query ranks
/// just those, passing over cells beyond its current limit. Depth and R come from a cost model
/// (a cell of m points, a block reaching past the expected k-th distance). The answer is exact
/// when its k-th distance is below the distance from the query to the edge of the block (the
/// cloud holds no nearer point outside it); a query that fails this (sparse regions, outliers),
/// or whose block is too crowded (many points in one place), asks the tree instead. Built once
/// per k and shared by threads; it keeps a pointer to the index.
class KnnSweep {
 public:
  KnnSweep(const KnnIndex& index, int k, int threads = 0);
  ~KnnSweep();
  KnnSweep(const KnnSweep&) = delete;
  KnnSweep& operator=(const KnnSweep&) = delete;

  /// Neighbours per row: min(k, n - 1).
  int k() const { return want_; }

  /// Rows for the points in tree slots [begin, end) of index.order(): row s - begin, at
  /// rows[(s - begin) * k() ..], holds the neighbours of point index.order()[s]. Thread safe;
  /// `scratch` must be owned by the calling thread. Returns how many of the queries fell back
  /// to the tree (for tests and benchmarks).
  std::size_t nearestOfSlots(std::size_t begin, std::size_t end, std::vector<Neighbour>& rows,
                             KnnScratch& scratch) const;

 private:
  const KnnIndex::Impl* index_;
  int want_ = 0;  // neighbours per row
  int ask_ = 0;   // ranked by float distance before the exact re-ranking
  int depth_ = 0;
  int radius_ = 1;       // cells from the centre cell to the block's edge
  double cellSize_ = 0;  // model units; infinite for a one-point box
  double margin_ = 0;    // model units kept off the block's edge for float rounding
  std::size_t maxCandidates_ = 0;
  std::vector<std::uint64_t> cellKeys_;    // Morton code at depth_ of each non-empty cell
  std::vector<std::uint32_t> cellStarts_;  // first slot of each cell, then n
};

}  // namespace pf::pointcloud
