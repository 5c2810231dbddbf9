// Exact k nearest neighbours over a changing point set (mutable_knn.h). The tree is the core's
// KdTree (kd_tree.h) over a copy of the present points; what this file adds is the bookkeeping
// of a set that changes: removed points skipped until they are half of the tree, appended ones
// scanned linearly, rebuilds in the caller's thread or on one of their own.

#include "pointcloud/mutable_knn.h"

#include "pointcloud/kd_tree.h"
#include "pointcloud/morton.h"
#include "pointcloud/parallel.h"

#include <algorithm>
#include <atomic>
#include <utility>

namespace pf::pointcloud {

namespace {

// One build of the kd-tree: the ids it holds (the points present when it was made), their
// positions in that order, contiguous (a query touches few cache lines: the caller's own order
// may be random), and the tree over them (which refers to `points`, so the three live and move
// together: a TreeBuild is made on the heap and never moved).
struct TreeBuild {
  std::vector<std::uint32_t> ids;
  std::vector<Eigen::Vector3d> points;
  std::unique_ptr<KdTree<double>> tree;

  // `ids` must be set (ascending); orders them along a Morton curve unless they already are
  // and copies their positions (after which the build reads nothing but its own members).
  void prepare(const std::vector<Eigen::Vector3d>& positions, bool mortonOrdered) {
    points.resize(ids.size());
    for (std::size_t s = 0; s < ids.size(); ++s) points[s] = positions[ids[s]];
    if (mortonOrdered) return;
    // Ties in Morton code keep the ascending id order, as the ids were.
    const std::vector<std::uint32_t> order = mortonOrder(points);
    std::vector<std::uint32_t> sortedIds(ids.size());
    std::vector<Eigen::Vector3d> sortedPoints(ids.size());
    for (std::size_t s = 0; s < order.size(); ++s) {
      sortedIds[s] = ids[order[s]];
      sortedPoints[s] = points[order[s]];
    }
    ids.swap(sortedIds);
    points.swap(sortedPoints);
  }
  void make(const std::vector<Eigen::Vector3d>& positions, bool mortonOrdered) {
    prepare(positions, mortonOrdered);
    finish();
  }
  // Leaves of 32 points, not the library's 10: the reduction asks for the 16 nearest present
  // points of a shrinking set whose removed points stay in the tree, skipped (up to half of
  // it), and larger leaves scan those as contiguous runs instead of descending to them.
  // `pointfan reduce --keep 0.1` on bunny samples, alternating, the same output: 170,000
  // points 3.14 -> 2.78 s (leaves of 48: 2.32 against 2.64 s in the next rounds), 10^6 points
  // 19.8 -> 17.3 s (48: 17.8 s), means of 3-6 runs in a slow phase of this VM.
  static constexpr int kLeafSize = 32;
  void finish() {
    tree.reset();
    if (!ids.empty()) tree = std::make_unique<KdTree<double>>(points, kLeafSize);
  }
};

}  // namespace

struct MutableKnn::Impl {
  const std::vector<Eigen::Vector3d>* positions = nullptr;
  std::vector<char> present;
  std::vector<char> inTree;
  std::vector<std::uint32_t> recent;  // present but not in the tree, searched linearly
  std::size_t absentInTree = 0;
  std::size_t count = 0;
  std::size_t builds = 0;
  const std::vector<std::uint32_t>* rank = nullptr;  // tie order, null = index
  MutableKnnOptions options;
  // Replaced with std::atomic_store, so that nearestConcurrently (another thread) can take
  // it with std::atomic_load; this thread reads it directly.
  std::shared_ptr<const TreeBuild> current = std::make_shared<TreeBuild>();
  // A build on its own thread (options.backgroundRebuild): searches go on in `current`
  // meanwhile, and the finished build replaces it at the next remove() or add().
  std::unique_ptr<TreeBuild> pending;
  std::unique_ptr<BackgroundTask> builder;  // finishing `pending`

  ~Impl() { waitPending(); }

  std::vector<std::uint32_t> presentIds() const {
    std::vector<std::uint32_t> ids;
    ids.reserve(count);
    for (std::size_t i = 0; i < present.size(); ++i)
      if (present[i]) ids.push_back(std::uint32_t(i));
    return ids;
  }
  // Makes `b` the tree: marks its points, counts those removed since it was started, and
  // lists the present points it lacks (added since) for the linear scan.
  void install(std::unique_ptr<TreeBuild> b) {
    std::atomic_store(&current, std::shared_ptr<const TreeBuild>(std::move(b)));
    std::fill(inTree.begin(), inTree.end(), 0);
    absentInTree = 0;
    for (std::uint32_t id : current->ids) {
      inTree[id] = 1;
      if (!present[id]) ++absentInTree;
    }
    recent.clear();
    for (std::size_t i = 0; i < present.size(); ++i)
      if (present[i] && !inTree[i]) recent.push_back(std::uint32_t(i));
    ++builds;
  }
  void rebuild() {
    waitPending();
    auto b = std::make_unique<TreeBuild>();
    b->ids = presentIds();
    b->make(*positions, options.mortonOrdered);
    install(std::move(b));
  }
  // Starts a build of the present points on the builder thread. The positions are copied here,
  // so that the thread reads nothing the caller may change (positions may grow by add).
  void startRebuild() {
    pending = std::make_unique<TreeBuild>();
    pending->ids = presentIds();
    pending->prepare(*positions, options.mortonOrdered);
    builder = std::make_unique<BackgroundTask>([b = pending.get()] { b->finish(); }, true);
  }
  void waitPending() {
    if (builder) {
      builder->wait();
      builder.reset();
    }
    if (pending) install(std::move(pending));
  }
  // After a remove or add: install a finished background build, or start one (or build now)
  // when absent points have become half of the tree or recent ones too many for the scan.
  void maintain() {
    if (pending && builder->done()) waitPending();
    // Absent points cost search time while they stay in the tree: rebuild once they are half.
    constexpr std::size_t kMinRebuild = 64;
    // A linear scan of the recent points is cheap while they are few against the tree.
    constexpr std::size_t kMinRecent = 256;
    const std::size_t size = current->ids.size();
    const bool stale = size > kMinRebuild && 2 * absentInTree > size;
    const bool crowded = recent.size() > std::max(kMinRecent, size / 8);
    if (!stale && !crowded) return;
    if (!options.backgroundRebuild || crowded)
      rebuild();
    else if (!pending)
      startRebuild();
  }
};

MutableKnn::MutableKnn(const std::vector<Eigen::Vector3d>& positions,
                       const std::vector<bool>* present, const std::vector<std::uint32_t>* tieRank)
    : MutableKnn(positions, MutableKnnOptions{present, tieRank}) {}

MutableKnn::MutableKnn(const std::vector<Eigen::Vector3d>& positions,
                       const MutableKnnOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->positions = &positions;
  impl_->rank = options.tieRank;
  impl_->options = options;
  impl_->present.assign(positions.size(), 1);
  if (options.present)
    for (std::size_t i = 0; i < positions.size(); ++i)
      impl_->present[i] = (*options.present)[i] ? 1 : 0;
  impl_->inTree.assign(positions.size(), 0);
  impl_->count = std::size_t(std::count(impl_->present.begin(), impl_->present.end(), 1));
  impl_->rebuild();
}

MutableKnn::~MutableKnn() = default;

void MutableKnn::remove(std::uint32_t i) {
  Impl& m = *impl_;
  if (!m.present[i]) return;
  m.present[i] = 0;
  --m.count;
  if (m.inTree[i]) ++m.absentInTree;
  m.maintain();
}

void MutableKnn::add(std::uint32_t i) {
  Impl& m = *impl_;
  if (i >= m.present.size()) {
    m.present.resize(i + 1, 0);
    m.inTree.resize(i + 1, 0);
  }
  if (m.present[i]) return;
  m.present[i] = 1;
  ++m.count;
  if (m.inTree[i])
    --m.absentInTree;
  else
    m.recent.push_back(i);
  m.maintain();
}

bool MutableKnn::present(std::uint32_t i) const {
  return i < impl_->present.size() && impl_->present[i];
}

std::size_t MutableKnn::presentCount() const {
  return impl_->count;
}

std::size_t MutableKnn::rebuilds() const {
  return impl_->builds;
}

void MutableKnn::nearest(const Eigen::Vector3d& query, std::size_t k, std::uint32_t exclude,
                         std::vector<std::uint32_t>& out) const {
  const Impl& m = *impl_;
  out.clear();
  if (k == 0) return;
  thread_local std::vector<std::pair<double, std::uint64_t>> items;
  const TreeBuild& t = *m.current;
  RankedNearest result(k, m.present.data(), 0, t.ids.data(), m.rank ? m.rank->data() : nullptr,
                       exclude, items);
  if (t.tree) t.tree->nearestRanked(query, result);
  for (std::uint32_t id : m.recent)
    result.offer(treeSquaredDistance(query, (*m.positions)[id]), id);
  result.ids(out);
}

void MutableKnn::nearestConcurrently(const Eigen::Vector3d& query, std::size_t k,
                                     std::uint32_t exclude, const char* removed,
                                     std::vector<std::uint32_t>& out) const {
  const Impl& m = *impl_;
  out.clear();
  if (k == 0) return;
  thread_local std::vector<std::pair<double, std::uint64_t>> items;
  const std::shared_ptr<const TreeBuild> t = std::atomic_load(&m.current);
  RankedNearest result(k, removed, 1, t->ids.data(), m.rank ? m.rank->data() : nullptr, exclude,
                       items);
  if (t->tree) t->tree->nearestRanked(query, result);
  result.ids(out);
}

}  // namespace pf::pointcloud
