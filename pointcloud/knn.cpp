#include "pointcloud/knn.h"

#include "pointcloud/morton.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <limits>
#include <string>

namespace pf::pointcloud {

void requireFinitePositions(const std::vector<Eigen::Vector3d>& positions) {
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Eigen::Vector3d& p = positions[i];
    if (!p.allFinite())
      throw InputError("point " + std::to_string(i) + ": coordinate not finite (" +
                       std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
                       std::to_string(p.z()) + ")");
  }
}

namespace {

// The tree's view of the points: Morton-ordered, centred, single precision. float halves the
// memory traffic of the search; the exact order is restored afterwards from the doubles.
struct TreePoints {
  std::vector<Eigen::Vector3f> points;
  std::size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(std::uint32_t i, std::size_t dim) const { return points[i][int(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, TreePoints>,
                                                 TreePoints, 3, std::uint32_t>;

// Float rounding (relative 6e-8 of the centred coordinates) can swap candidates whose distances
// nearly tie, so the tree is asked for a few more than needed and the exact doubles decide.
constexpr int kExtraCandidates = 2;

bool nearerThan(const Neighbour& a, const Neighbour& b) {
  return a.squaredDistance < b.squaredDistance ||
         (a.squaredDistance == b.squaredDistance && a.index < b.index);
}

}  // namespace

struct KnnIndex::Impl {
  const std::vector<Eigen::Vector3d>* positions = nullptr;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<std::uint32_t> order;  // tree slot -> caller index
  TreePoints tree_points;
  std::unique_ptr<Tree> tree;

  // Runs the tree search for `query` (centred float coordinates) and re-ranks exactly.
  void search(const Eigen::Vector3f& query, const Eigen::Vector3d& exactQuery, int want,
              std::int64_t exclude, std::vector<Neighbour>& out, KnnScratch& scratch) const {
    out.clear();
    const std::size_t n = order.size();
    if (want <= 0 || n == 0) return;
    const std::size_t ask =
        std::min<std::size_t>(n, std::size_t(want) + (exclude >= 0 ? 1 : 0) + kExtraCandidates);
    scratch.treeIndices.resize(ask);
    scratch.treeDistances.resize(ask);
    nanoflann::KNNResultSet<float, std::uint32_t, std::size_t> result(ask);
    result.init(scratch.treeIndices.data(), scratch.treeDistances.data());
    tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
    const std::size_t found = result.size();
    for (std::size_t j = 0; j < found; ++j) {
      const std::uint32_t index = order[scratch.treeIndices[j]];
      if (std::int64_t(index) == exclude) continue;
      out.push_back({index, ((*positions)[index] - exactQuery).squaredNorm()});
    }
    std::sort(out.begin(), out.end(), nearerThan);
    if (out.size() > std::size_t(want)) out.resize(std::size_t(want));
  }
};

KnnIndex::KnnIndex(const std::vector<Eigen::Vector3d>& positions, int threads)
    : impl_(std::make_unique<Impl>()) {
  const std::size_t n = positions.size();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InputError("kNN: " + std::to_string(n) + " points, at most 4294967294 supported");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = positions[i];
    if (!p.allFinite()) requireFinitePositions(positions);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  impl_->positions = &positions;
  if (n > 0) impl_->centre = 0.5 * (lo + hi);
  impl_->order = mortonOrder(positions, threads);
  impl_->tree_points.points.resize(n);
  for (std::size_t s = 0; s < n; ++s)
    impl_->tree_points.points[s] = (positions[impl_->order[s]] - impl_->centre).cast<float>();
  impl_->tree =
      std::make_unique<Tree>(3, impl_->tree_points, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  if (n > 0) impl_->tree->buildIndex();
}

KnnIndex::~KnnIndex() = default;
KnnIndex::KnnIndex(KnnIndex&&) noexcept = default;
KnnIndex& KnnIndex::operator=(KnnIndex&&) noexcept = default;

std::size_t KnnIndex::size() const {
  return impl_->order.size();
}

const std::vector<std::uint32_t>& KnnIndex::order() const {
  return impl_->order;
}

void KnnIndex::nearestOfPoint(std::uint32_t point, int k, std::vector<Neighbour>& out,
                              KnnScratch& scratch) const {
  const Eigen::Vector3d& p = (*impl_->positions)[point];
  const Eigen::Vector3f query = (p - impl_->centre).cast<float>();
  impl_->search(query, p, k, point, out, scratch);
}

std::vector<Neighbour> KnnIndex::nearest(const Eigen::Vector3d& query, int k) const {
  std::vector<Neighbour> out;
  KnnScratch scratch;
  if (!query.allFinite()) throw InputError("kNN query: coordinate not finite");
  impl_->search((query - impl_->centre).cast<float>(), query, k, -1, out, scratch);
  return out;
}

KnnGraph KnnIndex::allNearest(int k, const KnnOptions& options) const {
  if (k < 1) throw InputError("kNN: k = " + std::to_string(k) + ", must be at least 1");
  const std::size_t n = size();
  KnnGraph graph;
  graph.k = int(std::min<std::size_t>(std::size_t(k), n > 0 ? n - 1 : 0));
  if (graph.k == 0) return graph;
  const std::size_t kk = std::size_t(graph.k);
  graph.indices.resize(n * kk);
  graph.squaredDistances.resize(n * kk);
  ProgressCounter counter(options.progress, "neighbours", n);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const auto& range) {
      KnnScratch scratch;
      std::vector<Neighbour> found;
      for (std::size_t s = range.begin(); s != range.end(); ++s) {
        const std::uint32_t i = impl_->order[s];
        nearestOfPoint(i, graph.k, found, scratch);
        for (std::size_t j = 0; j < kk; ++j) {
          graph.indices[i * kk + j] = found[j].index;
          graph.squaredDistances[i * kk + j] = found[j].squaredDistance;
        }
      }
      counter.add(range.size());
    });
  });
  counter.finish();
  return graph;
}

}  // namespace pf::pointcloud
