// Section 5.1-5.2 of Linsen (2001): reduction by information content, with detail vectors.

#include "pointcloud/reduction.h"

#include "pointcloud/indexed_heap.h"
#include "pointcloud/kd_tree.h"
#include "pointcloud/knn.h"
#include "pointcloud/large_arrays.h"
#include "pointcloud/local_ring.h"
#include "pointcloud/morton.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/parallel.h"
#include "pointcloud/reduction_workers.h"
#include "pointcloud/smoothing.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <system_error>
#include <thread>
#include <utility>

namespace pf::pointcloud {

namespace {

// The reduction's order: least M first, ties by input index (rank).
struct LessInformation {
  const std::uint32_t* rank;
  bool operator()(const HeapEntry<double>& a, const HeapEntry<double>& b) const {
    return a.key < b.key || (a.key == b.key && rank[a.point] < rank[b.point]);
  }
};
using InformationQueue = IndexedHeap<double, LessInformation>;

using reduction_detail::RefillAhead;
using reduction_detail::ReverseRings;

using reduction_detail::Speculation;

// Whether q is among the n ids from `first` (a ring: at most k). Without an early exit, so that
// it compiles to a few vector compares: the commits' ring comparisons (8 x 8 ids, twice for each
// of some 9 changed rings a deletion) were a fifth of their time with std::find.
inline bool holds(const std::uint32_t* first, std::size_t n, std::uint32_t q) {
  bool found = false;
  for (std::size_t i = 0; i < n; ++i) found |= first[i] == q;
  return found;
}

class Reducer {
 public:
  // The work runs on the points in Morton order (pointcloud/morton.h; index i here is input
  // point perm_[i]): the input may come in random order, and the rings, normals and tree are
  // then cache-friendly. Ties are still broken by input index, so the result is that of the
  // input order whatever the internal one (the outputs did not change when this order went
  // from a Morton sort of its own, per-axis scaled, to mortonOrder's cubic cells).
  Reducer(const PointCloud& cloud, const ReductionOptions& options)
      : cloud_(cloud),
        opt_(options),
        n_(cloud.size()),
        useColour_(cloud.hasColors() && options.weights.colour > 0),
        angle_(options.rings == ReductionRings::Angle),
        setSize_(std::size_t(std::max(options.k, 1)) * (angle_ ? 3 : 1)) {
    perm_ = mortonOrder(cloud.positions, options.threads);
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
  int loopThreads() const { return threadCount(opt_.threads); }
  // The candidate set's size: the k nearest present points (nearest rings) or the k' = 3k
  // (angle rings), fewer when fewer are present.
  std::size_t ringSize() const { return std::min<std::size_t>(setSize_, presentCount_ - 1); }
  // The ring of i from its k (angle rings: k') nearest present points. Each point keeps its
  // candidates_ nearest (in the tree's order: distance, then input index) from its last search;
  // points are only deleted here, so the present ones among them, in that order, are still the
  // nearest present points, and their first k the ring, while at least k remain. Why: every
  // deletion rebuilds ~8 rings, and their tree searches were 28 % of the reduction's time.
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
    thread_local LocalRing r;
    if (angle_) {
      // The candidate set is cached[0, setLen_[i]): reverseCandidates_ lists i under each.
      setLen_[i] = std::uint32_t(std::min<std::size_t>(want, count));
      selectAngleRingInto(pos_, i, cached, setLen_[i], opt_.k, opt_.maxAngle, r);
    } else {
      scratch.assign(cached, cached + std::min<std::size_t>(want, count));
      sortRingInto(pos_, i, scratch, opt_.maxAngle, SIZE_MAX, r);
    }
    std::copy(r.ids.begin(), r.ids.end(), ringIds_.data() + std::size_t(i) * ringCap_);
    ringLen_[i] = std::uint32_t(r.ids.size());
    normals_[i] = r.normal;
    closed_[i] = r.closed;
  }
  // Angle rings: the candidate set of i, its setLen_[i] nearest present points.
  IndexRange candidateSet(std::uint32_t i) const {
    const std::uint32_t* first = candidates_.data() + std::size_t(i) * candidatesPerPoint_;
    return {first, first + setLen_[i]};
  }
  // Rings live in one flat array of k slots per point (a ring has at most k members): no
  // allocation per rebuilt ring, whose malloc/free were ~4 % of the loop (perf, 10^6 points).
  IndexRange ring(std::uint32_t i) const {
    const std::uint32_t* first = ringIds_.data() + std::size_t(i) * ringCap_;
    return {first, first + ringLen_[i]};
  }
  // Every point's first candidates: the sweep of pointcloud/knn.h over an index of the
  // Morton-ordered points (1.7-2x a kd-tree search per point, knn_bench), then ordered by the
  // tree's distance (treeSquaredDistance) and rank, so that they are what MutableKnn::nearest
  // returns. The sweep
  // ranks by Eigen's squaredNorm and breaks ties by slot, so two more are asked for and
  // re-ranked here; where the last of them is not clearly farther than the last one kept (a
  // tie or near-tie across the edge of the list, e.g. on a grid) the point asks the tree:
  // those points are returned, for initialCandidatesFromTree once the tree is built. ready(id)
  // runs for every other point once its list is in place, on the thread that made it (the
  // rings are computed there while the list and positions are still in the cache).
  template <typename Ready>
  std::vector<std::uint32_t> initialCandidates(Ready&& ready) {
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
              {treeSquaredDistance(pos_[id], pos_[q]), (std::uint64_t(perm_[q]) << 32) | q});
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
        ready(id);
      }
    };
    parallelFor(blocks, opt_.threads, work, 1);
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
    return informationFrom(t, i, ring(i));
  }
  // information(b) for member j of a batch: the rings and normals of its affected points are
  // the speculated ones (marks_[q].slot names q's slot where marks_[q].member == j). The same
  // arithmetic as information(), reading the normals through SpeculatedNormals (they had been
  // copied into vectors first, with the ring's positions: a tenth of speculate's time).
  struct SpeculatedNormals {
    const Reducer& r;
    const Speculation& s;
    std::uint32_t j;
    const Eigen::Vector3d& operator[](std::uint32_t q) const {
      const Mark& m = r.marks_[q];
      return m.member == j && m.slot != kNoSlot ? s.normals[m.slot] : r.normals_[q];
    }
  };
  double speculatedInformation(const Speculation& s, std::uint32_t j, std::uint32_t b) const {
    IndexRange ids = ring(b);
    Eigen::Vector3d n = normals_[b];
    const Mark& mb = marks_[b];
    if (mb.member == j && mb.slot != kNoSlot) {
      const std::uint32_t* first = s.rings.data() + std::size_t(mb.slot) * ringCap_;
      ids = {first, first + s.ringLens[mb.slot]};
      n = s.normals[mb.slot];
    }
    const InformationTerms t =
        informationTermsOf(pos_[b], n, ids, pos_, SpeculatedNormals{*this, s, j},
                           useColour_ ? &colors_[b] : nullptr, useColour_ ? &colors_ : nullptr);
    return informationFrom(t, b, ids);
  }
  double informationFrom(const InformationTerms& t, std::uint32_t i, IndexRange ringOfI) const {
    const double m = t.total(opt_.weights);
    if (opt_.redundancyRadius > 0) {
      // Not redundant (no ring member within the radius): never deleted, sorted last.
      const double r2 = opt_.redundancyRadius * opt_.redundancyRadius;
      bool close = false;
      for (std::uint32_t q : ringOfI) close = close || (pos_[q] - pos_[i]).squaredNorm() <= r2;
      if (!close) return std::numeric_limits<double>::infinity();
    }
    return m;
  }
  void recordDetail(std::uint32_t id, MultiresolutionHierarchy& h) {
    thread_local std::vector<float> gamma;
    Eigen::Vector3d detail;
    detailOf(id, gamma, detail);
    appendRecord(id, gamma, detail, h);
  }
  void detailOf(std::uint32_t id, std::vector<float>& gamma, Eigen::Vector3d& detail) const;
  void appendRecord(std::uint32_t id, const std::vector<float>& gamma,
                    const Eigen::Vector3d& detail, MultiresolutionHierarchy& h) const;
  void speculate(std::uint32_t j);

  const PointCloud& cloud_;
  const ReductionOptions& opt_;
  const std::size_t n_;
  const bool useColour_;
  std::vector<std::uint32_t> perm_;   // internal index -> input index
  std::vector<Eigen::Vector3d> pos_;  // positions in internal order
  std::vector<Eigen::Vector3f> colors_;
  std::unique_ptr<MutableKnn> knn_;
  const bool angle_;     // Section 3 angle-criterion rings (else the k nearest)
  std::size_t setSize_;  // candidate set: k (nearest rings) or k' = 3k (angle rings)
  // Nearest rings: 2k, at least 16 (k = 8: 3k measured slower; k = 4: 16 faster than 8).
  // Angle rings: k' + k.
  std::size_t candidatesPerPoint_ = 0;
  UninitializedVector<std::uint32_t> candidates_;  // candidatesPerPoint_ per point (computeRing)
  std::vector<std::uint32_t> candidateCount_;      // how many of them are valid
  std::size_t ringCap_ = 0;                        // k
  UninitializedVector<std::uint32_t> ringIds_;     // ringCap_ per point, the first ringLen_[i] used
  std::vector<std::uint32_t> ringLen_;
  ReverseRings reverse_;  // reverse_.of(q): the points whose ring holds q
  // Angle rings: the points whose candidate set holds q, and each point's set size. A ring and
  // normal depend on the whole set, so these are the points a deletion of q affects.
  ReverseRings reverseCandidates_;
  std::vector<std::uint32_t> setLen_;
  std::vector<Eigen::Vector3d> normals_;
  std::vector<char> closed_;
  // Deleted points: exactly those absent from knn_ (which starts with all), kept here too so
  // that the candidate filter of computeRing tests a byte inline instead of calling out.
  std::vector<char> deleted_;
  std::size_t presentCount_ = 0;
  // Batches (run()): the members, marks_[p].member = the member whose update set U holds p
  // (kNoSlot: none), marks_[a].slot = a's slot among its member's affected points.
  static constexpr std::uint32_t kNoSlot = std::numeric_limits<std::uint32_t>::max();
  std::vector<Speculation> spec_;
  std::vector<std::atomic<std::uint8_t>> ready_;  // spec_[j] is computed
  // Both in one entry: a batch member reads them together, one cache miss per point.
  struct Mark {
    std::uint32_t member = kNoSlot;
    std::uint32_t slot = kNoSlot;
  };
  std::vector<Mark> marks_;
};

void Reducer::detailOf(std::uint32_t id, std::vector<float>& gamma, Eigen::Vector3d& detail) const {
  thread_local std::vector<Eigen::Vector3d> ring;
  ring.clear();
  for (std::uint32_t q : this->ring(id)) ring.push_back(pos_[q]);
  gamma.assign(ring.size(), 0.0f);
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
  detail = frame.axes.transpose() * (pos_[id] - base);
}

void Reducer::appendRecord(std::uint32_t id, const std::vector<float>& gamma,
                           const Eigen::Vector3d& detail, MultiresolutionHierarchy& h) const {
  const std::uint32_t input = perm_[id];
  h.recordIds.push_back(input);
  h.recordClosed.push_back(closed_[id] ? 1 : 0);
  for (std::uint32_t q : this->ring(id)) h.ringIds.push_back(perm_[q]);
  h.ringOffsets.push_back(h.ringIds.size());
  h.gammas.insert(h.gammas.end(), gamma.begin(), gamma.end());
  h.details.push_back(detail);
  if (cloud_.hasNormals()) h.recordNormals.push_back(cloud_.normals[input]);
  if (cloud_.hasColors()) h.recordColors.push_back(cloud_.colors[input]);
  if (cloud_.hasScanIds()) h.recordScanIds.push_back(cloud_.scanIds[input]);
  for (std::size_t f = 0; f < cloud_.scalars.size(); ++f)
    h.recordScalars[f].push_back(cloud_.scalars[f].values[input]);
}

// Member j of a batch from the state at the batch's start, as the one-at-a-time order computes
// it after members 0 .. j-1 (see run()): the new rings of the points whose ring held del, M
// around them, del's detail record. Writes only spec_[j]: members run on both threads at once,
// and the loop's thread commits the earlier ones meanwhile (runBatch). A commit of member i
// writes the rows of its affected points, del_i's flag and the tree: a later member j reads
// none of those rows (affected_i lies in U_i, and j reads rows of U_j and of ring members of U_j,
// which would put that point in U_i too), reads the flags atomically and searches the tree
// with nearestConcurrently.
void Reducer::speculate(std::uint32_t j) {
  Speculation& s = spec_[j];
  s.valid = true;
  s.last = false;
  const std::size_t want = setSize_;  // batches run only while many more points are present
  const std::size_t m = s.affected.size();
  s.rings.resize(m * ringCap_);
  s.ringLens.resize(m);
  s.normals.resize(m);
  s.closed.resize(m);
  s.lists.resize(m * candidatesPerPoint_);
  s.listLens.resize(m);
  thread_local std::vector<std::uint32_t> found, members;
  thread_local LocalRing r;
  // What a member reads is cold (members lie apart by construction): asked for in waves of
  // independent loads, not met one miss at a time (the loads of positions and normals were
  // half of this function's own time in perf at 170,000 points; then 21.5 -> 12.9 % of all).
  for (std::uint32_t a : s.affected) {
    __builtin_prefetch(candidates_.data() + std::size_t(a) * candidatesPerPoint_);
    __builtin_prefetch(&candidateCount_[a]);
    __builtin_prefetch(ringIds_.data() + std::size_t(a) * ringCap_);
  }
  for (std::uint32_t b : s.update) {
    __builtin_prefetch(ringIds_.data() + std::size_t(b) * ringCap_);
    __builtin_prefetch(&ringLen_[b]);
    __builtin_prefetch(&normals_[b]);
    __builtin_prefetch(&pos_[b]);
  }
  for (std::uint32_t a : s.affected) {
    const std::uint32_t* cached = candidates_.data() + std::size_t(a) * candidatesPerPoint_;
    for (std::uint32_t c = 0; c < candidateCount_[a]; ++c) {
      __builtin_prefetch(&deleted_[cached[c]]);
      __builtin_prefetch(&pos_[cached[c]]);
      __builtin_prefetch(&marks_[cached[c]]);
    }
  }
  for (std::uint32_t b : s.update)
    for (std::uint32_t q : ring(b)) {
      __builtin_prefetch(&pos_[q]);
      __builtin_prefetch(&normals_[q]);
      __builtin_prefetch(&marks_[q]);
    }
  // An earlier member of this batch: deleted before j in the one-at-a-time order.
  auto earlier = [&](std::uint32_t q) {
    const std::uint32_t mq = marks_[q].member;
    return mq != kNoSlot && mq < j && spec_[mq].del == q;
  };
  for (std::size_t idx = 0; idx < m; ++idx) {
    const std::uint32_t a = s.affected[idx];
    const std::uint32_t* cached = candidates_.data() + std::size_t(a) * candidatesPerPoint_;
    std::uint32_t* list = s.lists.data() + idx * candidatesPerPoint_;
    std::uint32_t kept = 0;
    // Earlier members are committed (deleted) meanwhile, by the loop's thread: a flag read
    // before that keeps one in the list, where it is caught below if it matters (an earlier
    // member among the first `want`) and skipped later if not, as in any cached list.
    for (std::uint32_t c = 0; c < candidateCount_[a]; ++c)
      if (!__atomic_load_n(&deleted_[cached[c]], __ATOMIC_RELAXED) && cached[c] != s.del)
        list[kept++] = cached[c];
    if (kept < want) {
      // The tree's answer lists the nearest points of a set between the present ones at j's
      // turn and those of the batch's start (earlier members may still be in it, see
      // MutableKnn::nearestConcurrently): without del, the list of the present points at j's
      // turn as computeRing would find it unless an earlier member lies among its first `want`
      // (checked below).
      knn_->nearestConcurrently(pos_[a], candidatesPerPoint_, a, deleted_.data(), found);
      kept = 0;
      for (std::uint32_t q : found)
        if (q != s.del) list[kept++] = q;
      if (kept < want) {
        s.valid = false;
        return;
      }
    }
    s.listLens[idx] = kept;
    // The ring is the first `want` present candidates; an earlier member among them would be
    // gone at j's turn. Beyond them it changes nothing.
    for (std::size_t t = 0; t < want; ++t)
      if (earlier(list[t])) {
        s.valid = false;
        return;
      }
    members.assign(list, list + want);
    sortRingInto(pos_, a, members, opt_.maxAngle, SIZE_MAX, r);
    std::copy(r.ids.begin(), r.ids.end(), s.rings.data() + idx * ringCap_);
    s.ringLens[idx] = std::uint32_t(r.ids.size());
    s.normals[idx] = r.normal;
    s.closed[idx] = r.closed;
    // A member a ring gains must lie outside the other members' update sets: then M of the
    // points around it is unchanged by them (an earlier one: j is not valid; a later one: the
    // batch ends with j).
    const IndexRange old = ring(a);
    for (std::uint32_t q : r.ids) {
      if (holds(old.begin(), old.size(), q)) continue;
      const std::uint32_t mq = marks_[q].member;
      if (mq == kNoSlot || mq == j) continue;
      if (mq < j) {
        s.valid = false;
        return;
      }
      s.last = true;
    }
  }
  s.keys.resize(s.update.size());
  for (std::size_t u = 0; u < s.update.size(); ++u)
    s.keys[u] = speculatedInformation(s, j, s.update[u]);
  if (opt_.recordDetails) detailOf(s.del, s.gamma, s.detail);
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
  const std::size_t k = std::size_t(std::max(opt_.k, 1));
  candidatesPerPoint_ = angle_ ? setSize_ + k : std::max<std::size_t>(2 * k, 16);
  // The candidate and ring rows are written before they are read (initialCandidates,
  // computeRing): not zeroed first (large_arrays.h).
  candidates_.resize(toDelete > 0 ? n_ * candidatesPerPoint_ : 0);
  candidateCount_.assign(n_, 0);
  ringCap_ = setSize_;  // an angle ring may hold every candidate
  ringIds_.resize(n_ * ringCap_);
  ringLen_.assign(n_, 0);
  reverse_.reset(n_, 2 * k);
  if (angle_) {
    reverseCandidates_.reset(toDelete > 0 ? n_ : 0, setSize_ + setSize_ / 2);
    setLen_.assign(n_, 0);
  }
  normals_.assign(n_, Eigen::Vector3d::UnitZ());
  closed_.assign(n_, 0);
  deleted_.assign(n_, 0);
  presentCount_ = n_;
  std::vector<double> info(n_, 0.0);
  if (toDelete > 0) {
    ProgressCounter rings(opt_.progress, "neighbourhoods", 2 * n_);
    // A ring needs only its own point's list (never the tree here: every list has at least
    // the ring's size), so it is computed as soon as the list is there.
    auto ringOf = [&](std::uint32_t i) {
      thread_local std::vector<std::uint32_t> scratch;
      computeRing(i, scratch);
      rings.add(1);
    };
    const std::vector<std::uint32_t> askTree = initialCandidates(ringOf);
    knnBuild.wait();
    initialCandidatesFromTree(askTree);
    parallelFor(askTree.size(), opt_.threads, [&](std::size_t j) { ringOf(askTree[j]); });
    // The reverse rings (one thread) beside M (the others): both only read the rings.
    BackgroundTask reverseBuild(
        [&] {
          for (std::size_t i = 0; i < n_; ++i)
            for (std::uint32_t q : ring(std::uint32_t(i))) reverse_.push(q, std::uint32_t(i));
        },
        loopThreads() >= 2);
    parallelFor(n_, opt_.threads, [&](std::size_t i) {
      if (deletable[i]) info[i] = information(std::uint32_t(i));
      rings.add(1);
    });
    reverseBuild.wait();
    if (angle_)
      for (std::size_t i = 0; i < n_; ++i)
        for (std::uint32_t q : candidateSet(std::uint32_t(i)))
          reverseCandidates_.push(q, std::uint32_t(i));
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
  std::vector<std::uint32_t> oldRings, oldRingAt, oldSets;  // of the affected points
  auto rebuildRing = [&](std::uint32_t j) {
    thread_local std::vector<std::uint32_t> found;
    computeRing(affected[j], found);
  };
  std::vector<HeapEntry<double>> fresh;  // the points of `update` still in the queue, new M
  auto computeInformation = [&](std::uint32_t j) { fresh[j].key = information(fresh[j].point); };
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
  // After point a's ring changed from oldRing (del deleted): a refill asked ahead where its list
  // runs low, and the reverse lists moved to the new ring (both deletion steps).
  auto relink = [&](std::uint32_t a, std::uint32_t del) {
    if (ahead && !requested[a] && candidateCount_[a] <= ringSize() + kAskAhead &&
        candidateCount_[a] + 1 < presentCount_ && ahead->request(a))
      requested[a] = 1;
    const IndexRange now = ring(a);
    for (std::uint32_t q : oldRing)
      if (q != del && !holds(now.begin(), now.size(), q)) reverse_.erase(q, a);
    for (std::uint32_t q : now)
      if (!holds(oldRing.data(), oldRing.size(), q)) reverse_.push(q, a);
  };
  reportProgress(opt_.progress, "reduction", 0.0);
  constexpr std::size_t kProgressEvery = 4096;
  // Keys also in `info` where read; with a redundancy radius the loop ends at the first point
  // not redundant (key +inf): no point after it in the queue is either.
  const bool redundancyLimit = opt_.redundancyRadius > 0;
  const LessInformation before{perm_.data()};
  // Batches of deletions, with the nearest rings on two threads: the next kBatch points of the
  // queue whose update sets U (the point, the points whose ring holds it, and the points whose
  // ring holds one of those) do not meet are computed at once, each from the state at the
  // batch's start (speculate), on both threads, and committed in the queue's order for as long
  // as that is the one-at-a-time result: a member is committed only while it is still the least
  // entry of the queue (the M values its predecessors set may undercut it) and its rings did not
  // read what a predecessor changed (speculate checks). Why: in the one-at-a-time loop the
  // second thread took under a fifth of the rings and M (a deletion's 9 rings and 25 M values are
  // too small to share: the hand-overs' atomic words were a fifth of the loop's own time in
  // perf), and the main thread did nearly all the work; a batch's members are coarse items
  // (some 10 us each) shared with no per-item contention, and batches rarely break early (14.4
  // deletions per batch at 170,000 points). Measured (--keep 0.1, bunny samples, medians of 3,
  // idle machine): 10^6 points 13.0 s against 16.8 s, 170,000 1.82 s against 2.39 s (whole
  // process; under load see Speculation in reduction_workers.h). The loop's thread commits a
  // member as soon as it is computed, while the others still are: before, it did the commits
  // alone after the last member, and the other thread, having shared the members evenly, waited
  // (1.4-2.3 s idle of 10.4 s at 10^6 points). The deletion loop on 10^6 points sampled from
  // bunny00.off (seed 1), alternating: 10.5-10.9 s -> 9.7-9.8 s, the same output. Since then
  // batches of up to 32 rather than 16: the loop 9.20-9.31 s against 9.31-9.46 s (4
  // alternations; 170,000 points 1.42-1.45 against 1.41-1.44 s).
  constexpr std::uint32_t kBatch = 32;
  const bool batching = ahead && !angle_;
  std::vector<std::uint32_t> marked;  // the points marks_ names, to clear after a batch
  if (batching) {
    spec_.resize(kBatch);
    ready_ = std::vector<std::atomic<std::uint8_t>>(kBatch);
    marks_.assign(n_, Mark{});
  }
  auto speculateMember = [&](std::uint32_t j) {
    speculate(j);
    ready_[j].store(1, std::memory_order_release);
  };
  // Commits member s: the state after deleting s.del, as the one-at-a-time step below leaves it.
  auto commit = [&](const Speculation& s) {
    const std::uint32_t del = s.del;
    if (opt_.recordDetails) appendRecord(del, s.gamma, s.detail, h);
    __atomic_store_n(&deleted_[del], char(1), __ATOMIC_RELAXED);  // RefillAhead reads it
    --presentCount_;
    result.deletionOrder.push_back(perm_[del]);
    knn_->remove(del);
    for (std::uint32_t q : ring(del)) reverse_.erase(q, del);
    reverse_.clear(del);
    ringLen_[del] = 0;
    for (std::size_t idx = 0; idx < s.affected.size(); ++idx) {
      const std::uint32_t a = s.affected[idx];
      const IndexRange was = ring(a);
      oldRing.assign(was.begin(), was.end());
      const std::uint32_t* newRing = s.rings.data() + idx * ringCap_;
      std::copy(newRing, newRing + s.ringLens[idx], ringIds_.data() + std::size_t(a) * ringCap_);
      ringLen_[a] = s.ringLens[idx];
      normals_[a] = s.normals[idx];
      closed_[a] = s.closed[idx];
      const std::uint32_t* list = s.lists.data() + idx * candidatesPerPoint_;
      std::copy(list, list + s.listLens[idx],
                candidates_.data() + std::size_t(a) * candidatesPerPoint_);
      candidateCount_[a] = s.listLens[idx];
      relink(a, del);
    }
    result.ringUpdates += s.affected.size();
    for (std::size_t u = 0; u < s.update.size(); ++u) {
      queue.set(s.update[u], s.keys[u]);
      info[s.update[u]] = s.keys[u];
    }
    result.informationUpdates += s.update.size();
    if (result.deletionOrder.size() % kProgressEvery == 0)
      reportProgress(opt_.progress, "reduction",
                     double(result.deletionOrder.size()) / double(toDelete));
  };
  // One batch; returns how many of its members were committed (0: take one step alone).
  auto runBatch = [&]() -> std::size_t {
    ahead->drain(install);
    std::uint32_t count = 0;
    marked.clear();
    while (count < kBatch && result.deletionOrder.size() + count < toDelete && !queue.empty()) {
      const std::uint32_t d = queue.top();
      if (redundancyLimit && std::isinf(info[d])) break;
      const IndexRange rev = reverse_.of(d);
      Speculation& s = spec_[count];
      s.update.clear();
      // U marked as it is walked; a point an earlier member marked ends the batch before d and
      // the marks made for d are taken back (one walk instead of a check and a second walk).
      const std::size_t first = marked.size();
      bool apart = true;
      auto take = [&](std::uint32_t p) {
        const std::uint32_t member = marks_[p].member;
        if (member == count) return;
        if (member != kNoSlot) {
          apart = false;
          return;
        }
        marks_[p].member = count;
        marked.push_back(p);
        if (p != d && deletable[p] && !deleted_[p]) s.update.push_back(p);
      };
      // In waves of independent loads (the walk's cache misses, one after another, were 1.4 s
      // of the loop's own 10 s at 10^6 points; with the waves 0.9-1.0 s).
      for (std::uint32_t a : rev) {
        __builtin_prefetch(&marks_[a]);
        reverse_.prefetch(a);
      }
      take(d);
      for (auto a = rev.begin(); apart && a != rev.end(); ++a) take(*a);
      if (apart)
        for (std::uint32_t a : rev)
          for (std::uint32_t b : reverse_.of(a)) __builtin_prefetch(&marks_[b]);
      for (auto a = rev.begin(); apart && a != rev.end(); ++a)
        for (std::uint32_t b : reverse_.of(*a)) take(b);
      if (!apart) {
        for (std::size_t m = first; m < marked.size(); ++m) marks_[marked[m]].member = kNoSlot;
        marked.resize(first);
        break;
      }
      queue.pop();
      if (!queue.empty()) {  // the next member's first loads
        __builtin_prefetch(&marks_[queue.top()]);
        reverse_.prefetch(queue.top());
      }
      s.del = d;
      s.affected.assign(rev.begin(), rev.end());
      for (std::size_t idx = 0; idx < s.affected.size(); ++idx)
        marks_[s.affected[idx]].slot = std::uint32_t(idx);
      ++count;
    }
    // The heap entries and the rows the commits move, fetched at once (see the one-at-a-time
    // step; with the rows: 10^6 bunny points 10.9 -> 10.6 s, alternating).
    for (std::uint32_t j = 0; j < count; ++j) {
      for (std::uint32_t b : spec_[j].update) queue.prefetch(b);
      for (std::uint32_t a : spec_[j].affected) {
        __builtin_prefetch(&requested[a]);
        __builtin_prefetch(&ringLen_[a]);
        __builtin_prefetch(ringIds_.data() + std::size_t(a) * ringCap_);
      }
    }
    for (std::uint32_t j = 0; j < count; ++j) ready_[j].store(0, std::memory_order_relaxed);
    // Members are committed as soon as they are ready, in order, while the others are still
    // being computed (see speculate: a commit writes nothing a later member reads).
    std::uint32_t committed = 0;
    bool open = true;
    auto commitReady = [&] {
      while (open && committed < count && ready_[committed].load(std::memory_order_acquire)) {
        const Speculation& s = spec_[committed];
        if (!s.valid || (committed > 0 && !queue.empty() &&
                         !before({info[s.del], s.del}, {info[queue.top()], queue.top()}))) {
          open = false;
          break;
        }
        commit(s);
        ++result.batchedDeletions;
        ++committed;
        if (s.last) open = false;
      }
    };
    ahead->split(count, speculateMember, commitReady);
    commitReady();
    for (std::uint32_t j = committed; j < count; ++j) queue.set(spec_[j].del, info[spec_[j].del]);
    for (std::uint32_t p : marked) marks_[p].member = kNoSlot;
    for (std::uint32_t j = 0; j < count; ++j)
      for (std::uint32_t a : spec_[j].affected) marks_[a].slot = kNoSlot;
    return committed;
  };
  while (result.deletionOrder.size() < toDelete && !queue.empty()) {
    if (redundancyLimit && std::isinf(info[queue.top()])) break;
    // Batches while every member's ring has its full size (want = setSize_ in speculate).
    if (batching && presentCount_ > 2 * (kBatch + setSize_ + 2) && runBatch() > 0) continue;
    const std::uint32_t del = queue.pop();
    if (ahead) ahead->drain(install);
    if (opt_.recordDetails) recordDetail(del, h);
    __atomic_store_n(&deleted_[del], char(1), __ATOMIC_RELAXED);  // RefillAhead reads it
    --presentCount_;
    result.deletionOrder.push_back(perm_[del]);
    knn_->remove(del);
    for (std::uint32_t q : ring(del)) reverse_.erase(q, del);
    if (angle_) {
      // Every point whose candidate set held del gets a new set, plane and ring.
      for (std::uint32_t q : candidateSet(del)) reverseCandidates_.erase(q, del);
      const IndexRange rev = reverseCandidates_.of(del);
      affected.assign(rev.begin(), rev.end());
      reverseCandidates_.clear(del);
      setLen_[del] = 0;
    } else {
      const IndexRange rev = reverse_.of(del);
      affected.assign(rev.begin(), rev.end());
    }
    reverse_.clear(del);
    ringLen_[del] = 0;
    // The reverse lists change only where a ring did: a new ring mostly keeps all but del of
    // its old members, so only the members it lost or gained are touched. Their order does not
    // matter: it only orders recomputations whose results do not depend on it.
    // The rings first, on both threads (each writes only its own point's ring, normal and
    // candidates, and reads positions and the deleted flags, which stay as they are), then
    // the lists, in the order of `affected` as before.
    oldRings.clear();
    oldRingAt.assign(1, 0);
    oldSets.clear();
    for (std::uint32_t a : affected) {
      const IndexRange before = ring(a);
      oldRings.insert(oldRings.end(), before.begin(), before.end());
      oldRingAt.push_back(std::uint32_t(oldRings.size()));
      oldSets.push_back(angle_ ? setLen_[a] : 0);
    }
    if (ahead)
      ahead->split(std::uint32_t(affected.size()), rebuildRing);
    else
      for (std::uint32_t j = 0; j < affected.size(); ++j) rebuildRing(j);
    for (std::size_t j = 0; j < affected.size(); ++j) {
      const std::uint32_t a = affected[j];
      oldRing.assign(oldRings.begin() + oldRingAt[j], oldRings.begin() + oldRingAt[j + 1]);
      const std::uint32_t oldSet = oldSets[j];
      // The new set is the old one without del and, unless it shrank (fewer points than k' + 1
      // left), with the next nearest present point, which ranks after all the old ones.
      if (angle_ && setLen_[a] == oldSet) reverseCandidates_.push(candidateSet(a)[oldSet - 1], a);
      relink(a, del);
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
    if (ahead)
      ahead->split(std::uint32_t(fresh.size()), computeInformation);
    else
      for (HeapEntry<double>& e : fresh) e.key = information(e.point);
    for (const HeapEntry<double>& e : fresh) queue.set(e.point, e.key);
    // Batches and the redundancy limit read the keys; elsewhere the writes (a cache miss
    // apiece) are left out.
    if (batching || redundancyLimit)
      for (const HeapEntry<double>& e : fresh) info[e.point] = e.key;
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

}  // namespace pf::pointcloud
