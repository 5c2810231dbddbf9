// Section 5.1-5.2 of Linsen (2001): reduction by information content, with detail vectors.

#include "pointcloud/reduction.h"

#include "pointcloud/angle.h"
#include "pointcloud/indexed_heap.h"
#include "pointcloud/knn.h"
#include "pointcloud/smoothing.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Geometry>
#include <nanoflann.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <utility>

namespace pf::pointcloud {

namespace {

// The kd-tree sees the points through a list of ids (the points present when it was built).
// The tree reads a contiguous copy of the present points in Morton order (`points`, aligned with
// `ids`), so that a query touches few cache lines: the input's own order may be random.
struct TreeAdaptor {
  const std::vector<Eigen::Vector3d>* points = nullptr;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::uint32_t slot, std::size_t dim) const { return (*points)[slot][dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, TreeAdaptor>,
                                                 TreeAdaptor, 3, std::uint32_t>;

// The distance the kd-tree computes (nanoflann's L2_Simple_Adaptor: left to right), so that a
// linear scan and the tree agree bit for bit.
inline double squaredDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  double r = 0;
  for (int i = 0; i < 3; ++i) {
    const double d = a[i] - b[i];
    r += d * d;
  }
  return r;
}

// k nearest by (distance, index), skipping absent points. worstDist() is inflated slightly so
// that the tree also hands over points tied with the current k-th, which are then ordered by
// index here: the result does not depend on the tree's layout.
class FilteredKnn {
 public:
  // `rank` (may be null: the index itself) orders points of equal distance. A point `id` is
  // present when flags[id] != absent; the flags are read with relaxed atomic loads, since the
  // reduction's refills ahead (RefillAhead) read them while the loop deletes points.
  FilteredKnn(std::size_t capacity, const char* flags, char absent, const std::uint32_t* slots,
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
  bool addPoint(double dist, std::uint32_t slot) {
    offer(dist, slots_ ? slots_[slot] : slot);
    return true;
  }
  void offer(double dist, std::uint32_t id) {
    if (__atomic_load_n(flags_ + id, __ATOMIC_RELAXED) == absent_ || id == exclude_) return;
    const std::uint64_t key = (std::uint64_t(rank_ ? rank_[id] : id) << 32) | id;
    const std::pair<double, std::uint64_t> item{dist, key};
    if (items_.size() == capacity_) {
      if (!(item < items_.back())) return;
      items_.pop_back();
    }
    items_.insert(std::upper_bound(items_.begin(), items_.end(), item), item);
  }
  double worstDist() const {
    if (items_.size() < capacity_) return std::numeric_limits<double>::max();
    // Relative slack well above the rounding of nanoflann's incremental box distances.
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

// Orders `ids` along a Morton (Z-order) curve of 21 bits per axis over their bounding box
// (ties by id), so that points near in space are near in memory.
void mortonSort(const std::vector<Eigen::Vector3d>& positions, std::vector<std::uint32_t>& ids) {
  if (ids.size() < 2) return;
  Eigen::Vector3d lo = positions[ids[0]], hi = lo;
  for (std::uint32_t id : ids) {
    lo = lo.cwiseMin(positions[id]);
    hi = hi.cwiseMax(positions[id]);
  }
  const Eigen::Vector3d extent = (hi - lo).cwiseMax(Eigen::Vector3d::Constant(1e-300));
  auto spread = [](std::uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffull;
    v = (v | v << 16) & 0x1f0000ff0000ffull;
    v = (v | v << 8) & 0x100f00f00f00f00full;
    v = (v | v << 4) & 0x10c30c30c30c30c3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(ids.size());
  for (std::size_t s = 0; s < ids.size(); ++s) {
    const Eigen::Vector3d u = (positions[ids[s]] - lo).cwiseQuotient(extent);
    std::uint64_t code = 0;
    for (int a = 0; a < 3; ++a)
      code |= spread(std::uint64_t(std::clamp(u[a], 0.0, 1.0) * 2097151.0)) << a;
    keyed[s] = {code, ids[s]};
  }
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t s = 0; s < keyed.size(); ++s) ids[s] = keyed[s].second;
}

// Runs `task` on a thread of its own when `inBackground` (and a thread can be had), else at
// once; done() says whether it has finished, wait() (or the destructor) joins it and rethrows
// what it threw.
class BackgroundTask {
 public:
  BackgroundTask(std::function<void()> task, bool inBackground) : task_(std::move(task)) {
    if (inBackground) {
      try {
        thread_ = std::thread([this] { run(); });
        return;
      } catch (const std::system_error&) {
        // no thread: run it here
      }
    }
    run();
  }
  ~BackgroundTask() {
    if (thread_.joinable()) thread_.join();
  }
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;
  bool done() const { return done_.load(std::memory_order_acquire); }
  void wait() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void run() {
    try {
      task_();
    } catch (...) {
      error_ = std::current_exception();
    }
    done_.store(true, std::memory_order_release);
  }
  std::function<void()> task_;
  std::thread thread_;
  std::exception_ptr error_;
  std::atomic<bool> done_{false};
};

template <typename F>
void parallelFor(std::size_t n, int threads, F&& body) {
  auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
                      });
  };
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(run);
  } else {
    run();
  }
}

// Closest distance from x to triangle abc (Ericson, Real-Time Collision Detection, 5.1.5).
double pointTriangleDistance(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = x - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (x - a).norm();
  const Eigen::Vector3d bp = x - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (x - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (x - (a + ab * (d1 / (d1 - d3)))).norm();
  const Eigen::Vector3d cp = x - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (x - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (x - (a + ac * (d2 / (d2 - d6)))).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (x - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).norm();
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return std::min({(x - a).norm(), (x - b).norm(), (x - c).norm()});
  const double v = vb / denom, w = vc / denom;
  return (x - (a + ab * v + ac * w)).norm();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// MutableKnn

// One build of the kd-tree: the ids it holds (the points present when it was made), their
// positions in that order, contiguous, and the tree over them (which refers to the adaptor, so
// the three live and move together).
struct TreeBuild {
  std::vector<std::uint32_t> ids;
  std::vector<Eigen::Vector3d> points;
  TreeAdaptor adaptor;
  std::unique_ptr<Tree> tree;

  // `ids` must be set; sorts them along a Morton curve unless they already are and copies
  // their positions (after which the build reads nothing but its own members), then builds.
  void prepare(const std::vector<Eigen::Vector3d>& positions, bool mortonOrdered) {
    if (!mortonOrdered) mortonSort(positions, ids);
    points.resize(ids.size());
    for (std::size_t s = 0; s < ids.size(); ++s) points[s] = positions[ids[s]];
  }
  void make(const std::vector<Eigen::Vector3d>& positions, bool mortonOrdered) {
    prepare(positions, mortonOrdered);
    finish();
  }
  void finish() {
    adaptor.points = &points;
    tree.reset();
    if (!ids.empty()) {
      tree = std::make_unique<Tree>(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
      tree->buildIndex();
    }
  }
};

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
  FilteredKnn result(k, m.present.data(), 0, t.ids.data(), m.rank ? m.rank->data() : nullptr,
                     exclude, items);
  if (t.tree) t.tree->findNeighbors(result, query.data(), nanoflann::SearchParams(32, 0.0f));
  for (std::uint32_t id : m.recent) result.offer(squaredDistance(query, (*m.positions)[id]), id);
  for (const auto& it : items) out.push_back(std::uint32_t(it.second & 0xffffffffu));
}

void MutableKnn::nearestConcurrently(const Eigen::Vector3d& query, std::size_t k,
                                     std::uint32_t exclude, const char* removed,
                                     std::vector<std::uint32_t>& out) const {
  const Impl& m = *impl_;
  out.clear();
  if (k == 0) return;
  thread_local std::vector<std::pair<double, std::uint64_t>> items;
  const std::shared_ptr<const TreeBuild> t = std::atomic_load(&m.current);
  FilteredKnn result(k, removed, 1, t->ids.data(), m.rank ? m.rank->data() : nullptr, exclude,
                     items);
  if (t->tree) t->tree->findNeighbors(result, query.data(), nanoflann::SearchParams(32, 0.0f));
  for (const auto& it : items) out.push_back(std::uint32_t(it.second & 0xffffffffu));
}

// ---------------------------------------------------------------------------------------------
// Rings

LocalRing sortRing(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                   const std::vector<std::uint32_t>& nearest, double maxAngle,
                   std::size_t ringMembers) {
  LocalRing ring;
  sortRingInto(positions, centre, nearest, maxAngle, ringMembers, ring);
  return ring;
}

void sortRingInto(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                  const std::vector<std::uint32_t>& nearest, double maxAngle,
                  std::size_t ringMembers, LocalRing& ring) {
  ring.ids.clear();
  ring.normal = Eigen::Vector3d::UnitZ();
  ring.closed = true;
  const Eigen::Vector3d& p = positions[centre];
  thread_local std::vector<Eigen::Vector3d> pts;
  pts.clear();
  for (std::uint32_t q : nearest) pts.push_back(positions[q]);
  ring.normal = leastSquaresNormal(p, pts);
  const std::size_t m = std::min(ringMembers, nearest.size());
  pts.resize(m);
  if (m == 0) return;
  const Eigen::Vector3d& n = ring.normal;
  // In-plane axes from the nearest neighbour whose projection is not negligible.
  Eigen::Vector3d e1 = Eigen::Vector3d::Zero();
  double scale2 = 0;
  for (const auto& q : pts) scale2 = std::max(scale2, (q - p).squaredNorm());
  constexpr double kNegligible = 1e-24;
  for (const auto& q : pts) {
    const Eigen::Vector3d d = q - p;
    const Eigen::Vector3d t = d - d.dot(n) * n;
    if (t.squaredNorm() > kNegligible * scale2 && t.squaredNorm() > 0) {
      e1 = t.normalized();
      break;
    }
  }
  if (e1.squaredNorm() == 0) e1 = n.unitOrthogonal();
  const Eigen::Vector3d e2 = n.cross(e1);
  thread_local std::vector<std::pair<double, std::uint32_t>> byAngle;
  byAngle.clear();
  for (std::size_t j = 0; j < m; ++j) {
    const Eigen::Vector3d d = pts[j] - p;
    double a = polarAngle(d.dot(e2), d.dot(e1));
    if (a < 0) a += 2 * M_PI;
    byAngle.emplace_back(a, std::uint32_t(j));  // j: nearness rank breaks angle ties
  }
  std::sort(byAngle.begin(), byAngle.end());
  // The largest gap, the closing one (last to first, across 2 pi) included.
  std::size_t gapAfter = m - 1;
  double largest = 2 * M_PI - byAngle[m - 1].first + byAngle[0].first;
  for (std::size_t j = 0; j + 1 < m; ++j) {
    const double gap = byAngle[j + 1].first - byAngle[j].first;
    if (gap > largest) {
      largest = gap;
      gapAfter = j;
    }
  }
  ring.closed = m >= 3 && largest <= maxAngle;
  const std::size_t start = ring.closed ? 0 : (gapAfter + 1) % m;
  ring.ids.reserve(m);
  for (std::size_t j = 0; j < m; ++j) ring.ids.push_back(nearest[byAngle[(start + j) % m].second]);
}

// ---------------------------------------------------------------------------------------------
// Reduction

namespace {

// The reduction's order: least M first, ties by input index (rank).
struct LessInformation {
  const std::uint32_t* rank;
  bool operator()(const HeapEntry<double>& a, const HeapEntry<double>& b) const {
    return a.key < b.key || (a.key == b.key && rank[a.point] < rank[b.point]);
  }
};
using InformationQueue = IndexedHeap<double, LessInformation>;

// The reverse rings: for each point q, the points whose ring holds q. Up to `perPoint` of them
// live in one flat array (in the reduction's Morton order, so the lists one deletion touches lie
// near each other in memory; as one std::vector each, their headers and blocks were a cache
// miss apiece, the largest share of the loop's own time in perf), longer lists in an overflow
// vector of their point. Removal moves the last entry into the gap, as before, so every list
// keeps the order it had.
class ReverseRings {
 public:
  void reset(std::size_t n, std::size_t perPoint) {
    cap_ = std::max<std::size_t>(perPoint, 1);
    data_.assign(n * cap_, 0);
    count_.assign(n, 0);
    spill_.assign(n, kNone);
    overflow_.clear();
  }
  IndexRange of(std::uint32_t q) const {
    if (spill_[q] != kNone) {
      const auto& v = overflow_[spill_[q]];
      return {v.data(), v.data() + v.size()};
    }
    const std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    return {first, first + count_[q]};
  }
  void push(std::uint32_t q, std::uint32_t a) {
    if (spill_[q] != kNone) {
      overflow_[spill_[q]].push_back(a);
      return;
    }
    std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    if (count_[q] < cap_) {
      first[count_[q]++] = a;
      return;
    }
    spill_[q] = std::uint32_t(overflow_.size());
    overflow_.emplace_back(first, first + count_[q]);
    overflow_.back().push_back(a);
  }
  // Removes the first `a` of q's list (the last entry takes its place).
  void erase(std::uint32_t q, std::uint32_t a) {
    if (spill_[q] != kNone) {
      auto& v = overflow_[spill_[q]];
      const auto it = std::find(v.begin(), v.end(), a);
      if (it != v.end()) {
        *it = v.back();
        v.pop_back();
      }
      return;
    }
    std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    for (std::uint32_t j = 0; j < count_[q]; ++j)
      if (first[j] == a) {
        first[j] = first[--count_[q]];
        return;
      }
  }
  void clear(std::uint32_t q) {
    if (spill_[q] != kNone)
      overflow_[spill_[q]].clear();
    else
      count_[q] = 0;
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::size_t cap_ = 1;
  std::vector<std::uint32_t> data_;   // cap_ per point
  std::vector<std::uint32_t> count_;  // entries of data_ used
  std::vector<std::uint32_t> spill_;  // index into overflow_, or kNone
  std::vector<std::vector<std::uint32_t>> overflow_;
};

// Candidate lists refilled ahead of need, on a second thread. A point's cached list is asked
// for again (request) when only a few of its members are left, and the answer (the point's
// nearest present points, from MutableKnn::nearestConcurrently: the loop's own kd-tree, whose
// rebuilds it shares) is put in place by the loop (drain) when it beats what the point has by
// then. Why: the loop's own refills, when a list runs out, were a fifth of its time at 10^6
// points (some 5 us each, 200,000 of them).
//
// The answer is exact whenever it arrives: it lists the nearest points of a set S between the
// points present when the search ended and those present when it began (a point deleted
// meanwhile may or may not be in it). Points are only deleted, so every point present later is
// in S, and the present members of the answer, in its order, are the nearest present points
// then, as with any cached list (Reducer::computeRing). Nothing else is shared: positions are
// not written during the loop, the deleted flags are written and read atomically, and the two
// queues hand over their entries with release and acquire.
class RefillAhead {
 public:
  RefillAhead(const std::vector<Eigen::Vector3d>& positions, const std::vector<char>& deleted,
              const MutableKnn& knn, std::size_t listSize)
      : positions_(positions),
        deleted_(deleted),
        knn_(knn),
        listSize_(listSize),
        answers_(kQueue * (listSize + 2)) {
    thread_ = std::thread([this] { serve(); });
  }
  ~RefillAhead() {
    stop_.store(true, std::memory_order_release);
    thread_.join();
  }
  RefillAhead(const RefillAhead&) = delete;
  RefillAhead& operator=(const RefillAhead&) = delete;

  /// Asks for point i's list; false when the queue is full.
  bool request(std::uint32_t i) {
    const std::uint32_t tail = requestTail_.load(std::memory_order_relaxed);
    if (tail - requestHead_.load(std::memory_order_acquire) == kQueue) return false;
    requests_[tail % kQueue] = i;
    requestTail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  /// install(point, ids, count) for every answer that has arrived.
  template <typename F>
  void drain(F&& install) {
    const std::uint32_t tail = answerTail_.load(std::memory_order_acquire);
    std::uint32_t head = answerHead_.load(std::memory_order_relaxed);
    for (; head != tail; ++head) {
      const std::uint32_t* slot = answers_.data() + std::size_t(head % kQueue) * (listSize_ + 2);
      install(slot[0], slot + 2, slot[1]);
    }
    answerHead_.store(head, std::memory_order_release);
  }

 private:
  static constexpr std::uint32_t kQueue = 4096;

  void serve() {
    std::vector<std::uint32_t> found;
    std::uint32_t idle = 0;
    for (;;) {
      const std::uint32_t head = requestHead_.load(std::memory_order_relaxed);
      if (head == requestTail_.load(std::memory_order_acquire)) {
        if (stop_.load(std::memory_order_acquire)) return;
        if (++idle % 64 == 0) std::this_thread::yield();
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
        continue;
      }
      const std::uint32_t i = requests_[head % kQueue];
      requestHead_.store(head + 1, std::memory_order_release);
      knn_.nearestConcurrently(positions_[i], listSize_, i, deleted_.data(), found);
      // Wait for room (the loop drains at every deletion).
      const std::uint32_t tail = answerTail_.load(std::memory_order_relaxed);
      while (tail - answerHead_.load(std::memory_order_acquire) == kQueue) {
        if (stop_.load(std::memory_order_acquire)) return;
        std::this_thread::yield();
      }
      std::uint32_t* slot = answers_.data() + std::size_t(tail % kQueue) * (listSize_ + 2);
      slot[0] = i;
      slot[1] = std::uint32_t(found.size());
      std::copy(found.begin(), found.end(), slot + 2);
      answerTail_.store(tail + 1, std::memory_order_release);
    }
  }

  const std::vector<Eigen::Vector3d>& positions_;
  const std::vector<char>& deleted_;
  const MutableKnn& knn_;
  const std::size_t listSize_;
  std::uint32_t requests_[kQueue];
  std::vector<std::uint32_t> answers_;  // kQueue slots of (point, count, listSize ids)
  alignas(64) std::atomic<std::uint32_t> requestHead_{0};
  alignas(64) std::atomic<std::uint32_t> requestTail_{0};
  alignas(64) std::atomic<std::uint32_t> answerHead_{0};
  alignas(64) std::atomic<std::uint32_t> answerTail_{0};
  alignas(64) std::atomic<bool> stop_{false};
  std::thread thread_;
};

class Reducer {
 public:
  // The work runs on the points in Morton order (index i here is input point perm_[i]): the
  // input may come in random order, and the rings, normals and tree are then cache-friendly.
  // Ties are still broken by input index, so the result is that of the input order.
  Reducer(const PointCloud& cloud, const ReductionOptions& options)
      : cloud_(cloud),
        opt_(options),
        n_(cloud.size()),
        useColour_(cloud.hasColors() && options.weights.colour > 0) {
    perm_.resize(n_);
    std::iota(perm_.begin(), perm_.end(), 0u);
    mortonSort(cloud.positions, perm_);
    pos_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) pos_[i] = cloud.positions[perm_[i]];
    if (useColour_) {
      colors_.resize(n_);
      for (std::size_t i = 0; i < n_; ++i) colors_[i] = cloud.colors[perm_[i]];
    }
  }

  ReductionResult run();

 private:
  // Threads for the deletion loop: the caller's count, or what the enclosing task arena allows.
  int loopThreads() const {
    return opt_.threads > 0 ? opt_.threads : tbb::this_task_arena::max_concurrency();
  }
  std::size_t ringSize() const { return std::min<std::size_t>(opt_.k, presentCount_ - 1); }
  // The ring of i from its k nearest present points. Each point keeps its candidates_ nearest
  // (in the tree's order: distance, then input index) from its last search; points are only
  // deleted here, so the present ones among them, in that order, are still the nearest present
  // points, and their first k the ring, while at least k remain. Why: every deletion rebuilds
  // ~8 rings, and their tree searches were 28 % of the reduction's time.
  void computeRing(std::uint32_t i, std::vector<std::uint32_t>& scratch) {
    const std::size_t want = ringSize();
    std::uint32_t* cached = candidates_.data() + std::size_t(i) * candidatesPerPoint_;
    std::uint32_t count = candidateCount_[i], kept = 0;
    for (std::uint32_t c = 0; c < count; ++c)
      if (!deleted_[cached[c]]) cached[kept++] = cached[c];
    count = kept;
    if (count < want) {
      knn_->nearest(pos_[i], candidatesPerPoint_, i, scratch);
      count = std::uint32_t(scratch.size());
      std::copy(scratch.begin(), scratch.end(), cached);
    }
    candidateCount_[i] = count;
    scratch.assign(cached, cached + std::min<std::size_t>(want, count));
    thread_local LocalRing r;
    sortRingInto(pos_, i, scratch, opt_.maxAngle, SIZE_MAX, r);
    std::copy(r.ids.begin(), r.ids.end(), ringIds_.data() + std::size_t(i) * ringCap_);
    ringLen_[i] = std::uint32_t(r.ids.size());
    normals_[i] = r.normal;
    closed_[i] = r.closed;
  }
  // Rings live in one flat array of k slots per point (a ring has at most k members): no
  // allocation per rebuilt ring, whose malloc/free were ~4 % of the loop (perf, 10^6 points).
  IndexRange ring(std::uint32_t i) const {
    const std::uint32_t* first = ringIds_.data() + std::size_t(i) * ringCap_;
    return {first, first + ringLen_[i]};
  }
  // Every point's first candidates: the sweep of pointcloud/knn.h over an index of the
  // Morton-ordered points (1.7-2x a kd-tree search per point, knn_bench), then ordered by this
  // file's distance and rank, so that they are what MutableKnn::nearest returns. The sweep
  // ranks by Eigen's squaredNorm and breaks ties by slot, so two more are asked for and
  // re-ranked here; where the last of them is not clearly farther than the last one kept (a
  // tie or near-tie across the edge of the list, e.g. on a grid) the point asks the tree:
  // those points are returned, for initialCandidatesFromTree once the tree is built.
  std::vector<std::uint32_t> initialCandidates() {
    const KnnIndex index(pos_, opt_.threads);
    const KnnSweep sweep(index, int(candidatesPerPoint_) + 2, opt_.threads);
    const std::size_t row = std::size_t(sweep.k());
    const auto& order = index.order();  // slot -> internal index
    constexpr std::size_t kBlock = 2048;
    constexpr double kClearlyFarther = 1 + 1e-9;
    const std::size_t blocks = (n_ + kBlock - 1) / kBlock;
    std::vector<std::vector<std::uint32_t>> askTree(blocks);
    auto work = [&](std::size_t b) {
      thread_local KnnScratch scratch;
      thread_local std::vector<Neighbour> rows;
      thread_local std::vector<std::pair<double, std::uint64_t>> ranked;
      const std::size_t begin = b * kBlock, end = std::min(n_, begin + kBlock);
      sweep.nearestOfSlots(begin, end, rows, scratch);
      for (std::size_t s = begin; s < end; ++s) {
        const std::uint32_t id = order[s];
        std::uint32_t* cached = candidates_.data() + std::size_t(id) * candidatesPerPoint_;
        ranked.clear();
        for (std::size_t j = 0; j < row; ++j) {
          const std::uint32_t q = rows[(s - begin) * row + j].index;
          ranked.push_back(
              {squaredDistance(pos_[id], pos_[q]), (std::uint64_t(perm_[q]) << 32) | q});
        }
        const double last = ranked.empty() ? 0.0 : ranked.back().first;
        std::sort(ranked.begin(), ranked.end());
        const std::size_t count = std::min(candidatesPerPoint_, ranked.size());
        if (count < ranked.size() && !(last > ranked[count - 1].first * kClearlyFarther)) {
          askTree[b].push_back(id);
          continue;
        }
        for (std::size_t j = 0; j < count; ++j) cached[j] = std::uint32_t(ranked[j].second);
        candidateCount_[id] = std::uint32_t(count);
      }
    };
    tbb::task_arena arena(opt_.threads > 0 ? opt_.threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) work(b);
      });
    });
    std::vector<std::uint32_t> ids;
    for (const auto& list : askTree) ids.insert(ids.end(), list.begin(), list.end());
    return ids;
  }
  void initialCandidatesFromTree(const std::vector<std::uint32_t>& ids) {
    parallelFor(ids.size(), opt_.threads, [&](std::size_t j) {
      thread_local std::vector<std::uint32_t> found;
      const std::uint32_t id = ids[j];
      knn_->nearest(pos_[id], candidatesPerPoint_, id, found);
      std::copy(found.begin(), found.end(),
                candidates_.data() + std::size_t(id) * candidatesPerPoint_);
      candidateCount_[id] = std::uint32_t(found.size());
    });
  }
  double information(std::uint32_t i) const {
    const InformationTerms t =
        informationTermsOf(pos_[i], normals_[i], ring(i), pos_, normals_,
                           useColour_ ? &colors_[i] : nullptr, useColour_ ? &colors_ : nullptr);
    return t.total(opt_.weights);
  }
  void recordDetail(std::uint32_t id, MultiresolutionHierarchy& h);

  const PointCloud& cloud_;
  const ReductionOptions& opt_;
  const std::size_t n_;
  const bool useColour_;
  std::vector<std::uint32_t> perm_;   // internal index -> input index
  std::vector<Eigen::Vector3d> pos_;  // positions in internal order
  std::vector<Eigen::Vector3f> colors_;
  std::unique_ptr<MutableKnn> knn_;
  // 2k, at least 16 (k = 8: 3k measured slower; k = 4: 16 faster than 8).
  std::size_t candidatesPerPoint_ = 0;
  std::vector<std::uint32_t> candidates_;      // candidatesPerPoint_ per point (computeRing)
  std::vector<std::uint32_t> candidateCount_;  // how many of them are valid
  std::size_t ringCap_ = 0;                    // k
  std::vector<std::uint32_t> ringIds_;         // ringCap_ per point, the first ringLen_[i] used
  std::vector<std::uint32_t> ringLen_;
  ReverseRings reverse_;  // reverse_.of(q): the points whose ring holds q
  std::vector<Eigen::Vector3d> normals_;
  std::vector<char> closed_;
  // Deleted points: exactly those absent from knn_ (which starts with all), kept here too so
  // that the candidate filter of computeRing tests a byte inline instead of calling out.
  std::vector<char> deleted_;
  std::size_t presentCount_ = 0;
};

void Reducer::recordDetail(std::uint32_t id, MultiresolutionHierarchy& h) {
  thread_local std::vector<Eigen::Vector3d> ring;
  ring.clear();
  for (std::uint32_t q : this->ring(id)) ring.push_back(pos_[q]);
  std::vector<float> gamma(ring.size());
  if (!ring.empty()) {
    const RingWeights w = linsenWeights(pos_[id], ring, closed_[id] != 0);
    bool usable = w.gamma.size() == ring.size();
    for (double g : w.gamma) usable = usable && std::isfinite(g);
    for (std::size_t j = 0; j < ring.size(); ++j)
      gamma[j] = usable ? float(w.gamma[j]) : float(1.0 / double(ring.size()));
  }
  // The weights are stored in single precision; p' is computed from the stored values so that
  // reinsertion reproduces it bit for bit.
  const DetailFrame frame = detailFrame(ring);
  const Eigen::Vector3d base =
      ring.empty() ? frame.origin : detailBasePoint(frame, ring, gamma.data());
  const std::uint32_t input = perm_[id];
  h.recordIds.push_back(input);
  h.recordClosed.push_back(closed_[id] ? 1 : 0);
  for (std::uint32_t q : this->ring(id)) h.ringIds.push_back(perm_[q]);
  h.ringOffsets.push_back(h.ringIds.size());
  h.gammas.insert(h.gammas.end(), gamma.begin(), gamma.end());
  h.details.push_back(frame.axes.transpose() * (pos_[id] - base));
  if (cloud_.hasNormals()) h.recordNormals.push_back(cloud_.normals[input]);
  if (cloud_.hasColors()) h.recordColors.push_back(cloud_.colors[input]);
  if (cloud_.hasScanIds()) h.recordScanIds.push_back(cloud_.scanIds[input]);
  for (std::size_t f = 0; f < cloud_.scalars.size(); ++f)
    h.recordScalars[f].push_back(cloud_.scalars[f].values[input]);
}

ReductionResult Reducer::run() {
  ReductionResult result;
  MultiresolutionHierarchy& h = result.hierarchy;
  h.totalPoints = n_;
  h.recordScalars.assign(cloud_.scalars.size(), {});
  std::vector<bool> deletable(n_, true);
  if (!opt_.mask.empty())
    for (std::size_t i = 0; i < n_; ++i) deletable[i] = opt_.mask[perm_[i]];
  const std::size_t deletableCount =
      std::size_t(std::count(deletable.begin(), deletable.end(), true));
  std::size_t target = opt_.targetPoints;
  if (target == 0) target = std::size_t(std::llround(opt_.keepFraction * double(n_)));
  target = std::clamp<std::size_t>(target, std::min<std::size_t>(1, n_), n_);
  const std::size_t toDelete = std::min(n_ - target, deletableCount);

  auto watch = [] { return std::chrono::steady_clock::now(); };
  auto since = [](auto t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto t0 = watch();
  MutableKnnOptions knnOptions;
  knnOptions.tieRank = &perm_;
  knnOptions.mortonOrdered = true;  // pos_ is
  knnOptions.backgroundRebuild = loopThreads() >= 2;
  // The kd-tree is first needed by the few points whose sweep list ends in a tie: it is built
  // on a thread of its own meanwhile (0.2-0.4 s at 10^6 points, in one thread).
  BackgroundTask knnBuild([&] { knn_ = std::make_unique<MutableKnn>(pos_, knnOptions); },
                          toDelete > 0 && loopThreads() >= 2);
  candidatesPerPoint_ = std::max<std::size_t>(2 * std::size_t(std::max(opt_.k, 1)), 16);
  candidates_.assign(toDelete > 0 ? n_ * candidatesPerPoint_ : 0, 0);
  candidateCount_.assign(n_, 0);
  ringCap_ = std::size_t(std::max(opt_.k, 1));
  ringIds_.assign(n_ * ringCap_, 0);
  ringLen_.assign(n_, 0);
  reverse_.reset(n_, 2 * ringCap_);
  normals_.assign(n_, Eigen::Vector3d::UnitZ());
  closed_.assign(n_, 0);
  deleted_.assign(n_, 0);
  presentCount_ = n_;
  std::vector<double> info(n_, 0.0);
  if (toDelete > 0) {
    ProgressCounter rings(opt_.progress, "neighbourhoods", 2 * n_);
    const std::vector<std::uint32_t> askTree = initialCandidates();
    knnBuild.wait();
    initialCandidatesFromTree(askTree);
    parallelFor(n_, opt_.threads, [&](std::size_t i) {
      thread_local std::vector<std::uint32_t> scratch;
      computeRing(std::uint32_t(i), scratch);
      rings.add(1);
    });
    parallelFor(n_, opt_.threads, [&](std::size_t i) {
      if (deletable[i]) info[i] = information(std::uint32_t(i));
      rings.add(1);
    });
    for (std::size_t i = 0; i < n_; ++i)
      for (std::uint32_t q : ring(std::uint32_t(i))) reverse_.push(q, std::uint32_t(i));
    rings.finish();
  }
  result.secondsNeighbourhoods = since(t0);

  t0 = watch();
  // Each deletable point once, moved when its M changes: the same order as a queue with lazy
  // updates (the keys are a total order) without its stale entries.
  InformationQueue queue(n_, LessInformation{perm_.data()});
  {
    std::vector<HeapEntry<double>> entries;
    entries.reserve(deletableCount);
    for (std::size_t i = 0; i < n_; ++i)
      if (deletable[i]) entries.push_back({info[i], std::uint32_t(i)});
    queue.assign(std::move(entries));
  }
  std::vector<std::uint32_t> stamp(n_, 0);
  std::uint32_t round = 0;
  std::vector<std::uint32_t> affected, update, scratch, oldRing;
  std::vector<HeapEntry<double>> fresh;  // the points of `update` still in the queue, new M
  std::unique_ptr<RefillAhead> ahead;
  std::vector<char> requested;  // a refill ahead is on its way
  if (loopThreads() >= 2 && toDelete > 0) {
    try {
      ahead = std::make_unique<RefillAhead>(pos_, deleted_, *knn_, candidatesPerPoint_);
      requested.assign(n_, 0);
    } catch (const std::system_error&) {
      // no second thread: the loop refills every list itself
    }
  }
  // An answer replaces the list a point has if more of its members are present.
  auto install = [&](std::uint32_t i, const std::uint32_t* ids, std::uint32_t count) {
    requested[i] = 0;
    if (deleted_[i]) return;
    std::uint32_t* cached = candidates_.data() + std::size_t(i) * candidatesPerPoint_;
    std::uint32_t now = 0, offered = 0;
    for (std::uint32_t c = 0; c < candidateCount_[i]; ++c) now += !deleted_[cached[c]];
    for (std::uint32_t c = 0; c < count; ++c) offered += !deleted_[ids[c]];
    if (offered <= now) return;
    std::uint32_t kept = 0;
    for (std::uint32_t c = 0; c < count; ++c)
      if (!deleted_[ids[c]]) cached[kept++] = ids[c];
    candidateCount_[i] = kept;
  };
  // Asked for once a list is down to this many present members beyond the ring's.
  constexpr std::uint32_t kAskAhead = 2;
  reportProgress(opt_.progress, "reduction", 0.0);
  constexpr std::size_t kProgressEvery = 4096;
  while (result.deletionOrder.size() < toDelete && !queue.empty()) {
    const std::uint32_t del = queue.pop();
    if (ahead) ahead->drain(install);
    if (opt_.recordDetails) recordDetail(del, h);
    __atomic_store_n(&deleted_[del], char(1), __ATOMIC_RELAXED);  // RefillAhead reads it
    --presentCount_;
    result.deletionOrder.push_back(perm_[del]);
    knn_->remove(del);
    for (std::uint32_t q : ring(del)) reverse_.erase(q, del);
    const IndexRange rev = reverse_.of(del);
    affected.assign(rev.begin(), rev.end());
    reverse_.clear(del);
    ringLen_[del] = 0;
    // The reverse lists change only where a ring did: a new ring mostly keeps all but del of
    // its old members, so only the members it lost or gained are touched. Their order does not
    // matter: it only orders recomputations whose results do not depend on it.
    for (std::uint32_t a : affected) {
      const IndexRange before = ring(a);
      oldRing.assign(before.begin(), before.end());
      computeRing(a, scratch);
      if (ahead && !requested[a] && candidateCount_[a] <= ringSize() + kAskAhead &&
          candidateCount_[a] + 1 < presentCount_ && ahead->request(a))
        requested[a] = 1;
      const IndexRange now = ring(a);
      for (std::uint32_t q : oldRing)
        if (q != del && std::find(now.begin(), now.end(), q) == now.end()) reverse_.erase(q, a);
      for (std::uint32_t q : now)
        if (std::find(oldRing.begin(), oldRing.end(), q) == oldRing.end()) reverse_.push(q, a);
    }
    result.ringUpdates += affected.size();
    // M of a point depends on its ring and on its neighbours' normals: the affected points and
    // every point whose ring holds one of them.
    if (++round == 0) {
      std::fill(stamp.begin(), stamp.end(), 0);
      round = 1;
    }
    update.clear();
    for (std::uint32_t a : affected) {
      if (stamp[a] != round) stamp[a] = round, update.push_back(a);
      for (std::uint32_t b : reverse_.of(a))
        if (stamp[b] != round) stamp[b] = round, update.push_back(b);
    }
    // M first, then the queue: the heap entries are far apart in memory, so they are fetched
    // while M is computed rather than one at a time as each set() reaches them (the entries'
    // cache misses were a fifth of this loop's own time in perf); likewise the positions and
    // normals M reads. The order of the sets does not matter: the queue's order is a total
    // order on (M, rank).
    fresh.clear();
    for (std::uint32_t b : update) {
      if (!deletable[b] || deleted_[b]) continue;
      queue.prefetch(b);
      for (std::uint32_t q : ring(b)) {
        __builtin_prefetch(&pos_[q]);
        __builtin_prefetch(&normals_[q]);
      }
      fresh.push_back({0.0, b});
    }
    for (HeapEntry<double>& e : fresh) e.key = information(e.point);
    for (const HeapEntry<double>& e : fresh) queue.set(e.point, e.key);
    result.informationUpdates += fresh.size();
    affected.clear();
    if (result.deletionOrder.size() % kProgressEvery == 0)
      reportProgress(opt_.progress, "reduction",
                     double(result.deletionOrder.size()) / double(toDelete));
  }
  reportProgress(opt_.progress, "reduction", 1.0);
  result.secondsReduction = since(t0);
  result.treeRebuilds = knn_->rebuilds();

  std::vector<bool> keep(n_);
  for (std::size_t i = 0; i < n_; ++i) keep[perm_[i]] = !deleted_[i];
  for (std::size_t i = 0; i < n_; ++i)
    if (keep[i]) result.keptIds.push_back(std::uint32_t(i));
  result.cloud = selectPoints(cloud_, keep);
  if (opt_.recordDetails) {
    h.coarse = result.cloud;
    h.coarse.rangeGrid.reset();
    h.coarseIds = result.keptIds;
  } else {
    h = MultiresolutionHierarchy{};
  }
  return result;
}

}  // namespace

void validate(const ReductionOptions& options) {
  // The words of the command line (--k, --keep) and the Python module (k, keep, max_angle_deg).
  if (options.k < 1 || options.k > kMaxReductionNeighbours)
    throw InputError("k = " + std::to_string(options.k) + ": must be 1 to " +
                     std::to_string(kMaxReductionNeighbours));
  if (options.targetPoints == 0 && !(options.keepFraction > 0 && options.keepFraction <= 1)) {
    std::ostringstream keep;  // 6 significant digits: 1.5, not 1.500000
    keep << options.keepFraction;
    throw InputError("keep = " + keep.str() + ": must be in (0, 1]");
  }
  validateMaxAngle(options.maxAngle);  // the rule of the Section 3 rings (neighbourhood.h)
}

ReductionResult reducePointCloud(const PointCloud& cloud, const ReductionOptions& options) {
  validate(options);
  checkConsistent(cloud);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!cloud.positions[i].allFinite())
      throw InputError("reduce: point " + std::to_string(i) + " has a non-finite coordinate");
  if (!options.mask.empty() && options.mask.size() != cloud.size())
    throw InputError("reduce: mask has " + std::to_string(options.mask.size()) + " entries for " +
                     std::to_string(cloud.size()) + " points");
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max() - 1)
    throw InputError("reduce: more than 2^32 - 2 points");
  Reducer reducer(cloud, options);
  return reducer.run();
}

// ---------------------------------------------------------------------------------------------
// Distance to fans

FanDistance distanceToFans(const std::vector<Eigen::Vector3d>& points, const PointCloud& cloud,
                           int k, int searchPoints, int threads) {
  FanDistance out;
  if (points.empty() || cloud.empty()) return out;
  const auto& pos = cloud.positions;
  MutableKnn knn(pos);
  const std::size_t ringK = std::min<std::size_t>(std::size_t(std::max(k, 1)), pos.size() - 1);
  std::vector<LocalRing> rings(pos.size());
  parallelFor(pos.size(), threads, [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> scratch;
    knn.nearest(pos[i], ringK, std::uint32_t(i), scratch);
    rings[i] = sortRing(pos, std::uint32_t(i), scratch);
  });
  std::vector<double> dist(points.size());
  const std::size_t search =
      std::min<std::size_t>(std::size_t(std::max(searchPoints, 1)), pos.size());
  parallelFor(points.size(), threads, [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> near;
    const Eigen::Vector3d& x = points[i];
    knn.nearest(x, search, std::numeric_limits<std::uint32_t>::max(), near);
    double best = (x - pos[near[0]]).norm();
    for (std::uint32_t c : near) {
      const LocalRing& r = rings[c];
      const std::size_t m = r.ids.size();
      if (m < 2) continue;
      const std::size_t tris = r.closed ? m : m - 1;
      for (std::size_t j = 0; j < tris; ++j)
        best = std::min(best,
                        pointTriangleDistance(x, pos[c], pos[r.ids[j]], pos[r.ids[(j + 1) % m]]));
    }
    dist[i] = best;
  });
  double sum = 0;
  for (double d : dist) {
    sum += d;
    out.max = std::max(out.max, d);
  }
  out.mean = sum / double(dist.size());
  const std::size_t at =
      std::min(dist.size() - 1, std::size_t(std::ceil(0.95 * double(dist.size()))) - 1);
  std::nth_element(dist.begin(), dist.begin() + std::ptrdiff_t(at), dist.end());
  out.p95 = dist[at];
  return out;
}

}  // namespace pf::pointcloud
