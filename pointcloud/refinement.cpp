// Section 5.3 of Linsen (2001): refinement without detail information.

#include "pointcloud/refinement.h"

#include "pointcloud/indexed_heap.h"
#include "pointcloud/kd_tree.h"
#include "pointcloud/local_ring.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/smoothing.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>

namespace pf::pointcloud {

namespace {

// Candidates per point, over k: nearest rings fit their plane to 2k (Section 3's k'), angle
// rings choose from 3k, as the reduction's and `pointfan fans`' do.
constexpr std::size_t kNearestCandidates = 2;
constexpr std::size_t kAngleCandidates = 3;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// Highest M first; among equal M the smaller index.
struct MoreInformation {
  bool operator()(const HeapEntry<double>& a, const HeapEntry<double>& b) const {
    return a.key > b.key || (a.key == b.key && a.point < b.point);
  }
};

// Which points may have a new point among their candidates: each point's candidate ball (its
// centre, radius the distance to its farthest candidate) is registered in the cells its
// bounding box meets, on the finest level whose cells are at least as wide as the ball (so in at
// most eight cells); a query looks at the one cell holding it on every level in use. Why: the
// points whose k' nearest gain s are not all among the nearest of s (kNN is not symmetric:
// a sparse point's candidates reach far), and only all of them give the result of recomputing
// every ring. Balls are never moved: a candidate ball only shrinks when points are added, so
// its old registration still covers it.
class ReachGrid {
 public:
  // Forgets every ball; the finest cells are `cell` wide (> 0).
  void reset(double cell) {
    cell_ = cell;
    levels_ = 0;
    cells_.clear();
    everywhere_.clear();
  }
  void add(std::uint32_t id, const Eigen::Vector3d& centre, double radius) {
    // Widened by far more than the rounding of the radius, the box and the distances: a
    // superset is exact.
    const double r = radius * (1 + 1e-9);
    int level = 0;
    double cell = cell_;
    while (cell < 2 * r && level + 1 < kLevels) cell *= 2, ++level;
    if (!(cell >= 2 * r)) {  // too large for any level, or not finite
      everywhere_.push_back({centre, std::numeric_limits<float>::infinity(), id});
      return;
    }
    levels_ |= std::uint64_t(1) << level;
    const Eigen::Vector3d lo = centre.array() - r, hi = centre.array() + r;
    for (std::int64_t x = index(lo.x(), cell); x <= index(hi.x(), cell); ++x)
      for (std::int64_t y = index(lo.y(), cell); y <= index(hi.y(), cell); ++y)
        for (std::int64_t z = index(lo.z(), cell); z <= index(hi.z(), cell); ++z)
          cells_[Key{x, y, z, level}].push_back({centre, squareUp(r), id});
  }
  // f(id) for every ball as registered that holds q (a superset of the balls as they are now),
  // each once.
  template <typename F>
  void forEachHolding(const Eigen::Vector3d& q, F&& f) const {
    for (int level = 0; level < kLevels; ++level) {
      if (!((levels_ >> level) & 1)) continue;
      const double cell = std::ldexp(cell_, level);  // as add's doublings, exactly
      const auto it =
          cells_.find(Key{index(q.x(), cell), index(q.y(), cell), index(q.z(), cell), level});
      if (it != cells_.end())
        for (const Ball& b : it->second)
          if ((b.centre - q).squaredNorm() <= double(b.radius2)) f(b.id);
    }
    for (const Ball& b : everywhere_) f(b.id);
  }

 private:
  static constexpr int kLevels = 48;
  // Stored with the ball (its registered radius, widened): the scan of a cell reads no other
  // array (the points' positions, one cache miss each, had been a fifth of the loop).
  struct Ball {
    Eigen::Vector3d centre;
    float radius2;  // rounded up (32 bytes a ball, not 40)
    std::uint32_t id;
  };
  static float squareUp(double r) {
    const double r2 = r * r;
    const float f = float(r2);
    return double(f) >= r2 ? f : std::nextafter(f, std::numeric_limits<float>::infinity());
  }
  struct Key {
    std::int64_t x, y, z;
    int level;
    bool operator==(const Key& o) const {
      return x == o.x && y == o.y && z == o.z && level == o.level;
    }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = std::uint64_t(k.x) * 0x9E3779B97F4A7C15ull;
      h ^= std::uint64_t(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
      h ^= std::uint64_t(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
      return std::size_t(h ^ std::uint64_t(k.level));
    }
  };
  // floor(v / cell), clamped (monotone, so a box still holds every point of its ball).
  static std::int64_t index(double v, double cell) {
    constexpr double kLimit = 1e15;
    return std::int64_t(std::clamp(std::floor(v / cell), -kLimit, kLimit));
  }
  double cell_ = 1;
  std::uint64_t levels_ = 0;  // bit l: a ball on level l
  std::unordered_map<Key, std::vector<Ball>, KeyHash> cells_;
  std::vector<Ball> everywhere_;
};

class Refiner {
 public:
  Refiner(const PointCloud& cloud, const RefinementOptions& opt)
      : opt_(opt),
        out_(cloud),
        useColour_(cloud.hasColors()),
        angle_(opt.rings == ReductionRings::Angle),
        setSize_(std::size_t(opt.k) * (angle_ ? kAngleCandidates : kNearestCandidates)) {}

  RefinementResult run();

 private:
  const std::vector<Eigen::Vector3d>& pos() const { return out_.positions; }
  std::uint32_t* candidates(std::uint32_t i) { return cand_.data() + std::size_t(i) * setSize_; }
  // The candidates of i: its setSize_ nearest present points (fewer when fewer are present),
  // nearest first, ties by index, as MutableKnn::nearest lists them.
  void searchCandidates(std::uint32_t i) {
    knn_->nearest(pos()[i], setSize_, i, found_);
    std::copy(found_.begin(), found_.end(), candidates(i));
    candLen_[i] = std::uint32_t(found_.size());
    candReach2_[i] = found_.empty() ? 0.0 : treeSquaredDistance(pos()[i], pos()[found_.back()]);
  }
  // s (just added, the largest index) enters the candidates of x: after every candidate as
  // near or nearer, the last one dropped when the list is full. The list is then the one a new
  // search would return, without the search.
  void addCandidate(std::uint32_t x, std::uint32_t s) {
    std::uint32_t* c = candidates(x);
    const double d2 = treeSquaredDistance(pos()[x], pos()[s]);
    std::size_t at = 0, hi = candLen_[x];  // the first candidate farther than s
    while (at < hi) {
      const std::size_t mid = (at + hi) / 2;
      if (treeSquaredDistance(pos()[x], pos()[c[mid]]) > d2)
        hi = mid;
      else
        at = mid + 1;
    }
    const std::size_t len = std::min<std::size_t>(candLen_[x] + 1, setSize_);
    for (std::size_t j = len - 1; j > at; --j) c[j] = c[j - 1];
    c[at] = s;
    candLen_[x] = std::uint32_t(len);
    candReach2_[x] = treeSquaredDistance(pos()[x], pos()[c[len - 1]]);
  }
  // The ring of `centre` from `count` candidates (nearest first) of the kind asked for.
  void ringInto(std::uint32_t centre, const std::uint32_t* ids, std::size_t count, LocalRing& r) {
    if (angle_) {
      selectAngleRingInto(pos(), centre, ids, count, opt_.k, opt_.maxAngle, r);
    } else {
      scratch_.assign(ids, ids + count);
      sortRingInto(pos(), centre, scratch_, opt_.maxAngle, std::size_t(opt_.k), r);
    }
  }
  // Ring, normal, boundary flag and reach of i from its candidates; the reverse rings follow.
  void updateRing(std::uint32_t i) {
    ringInto(i, candidates(i), candLen_[i], ring_);
    std::vector<std::uint32_t>& old = rings_[i];
    for (std::uint32_t q : old)
      if (std::find(ring_.ids.begin(), ring_.ids.end(), q) == ring_.ids.end()) {
        auto& rev = reverse_[q];
        *std::find(rev.begin(), rev.end(), i) = rev.back();
        rev.pop_back();
      }
    for (std::uint32_t q : ring_.ids)
      if (std::find(old.begin(), old.end(), q) == old.end()) reverse_[q].push_back(i);
    old.assign(ring_.ids.begin(), ring_.ids.end());
    normals_[i] = ring_.normal;
    closed_[i] = ring_.closed;
    double far = 0;
    for (std::uint32_t q : old) far = std::max(far, (pos()[q] - pos()[i]).squaredNorm());
    reach2_[i] = far;
  }
  double information(std::uint32_t i) const {
    return informationTermsOf(pos()[i], normals_[i], rings_[i], pos(), normals_,
                              useColour_ ? &out_.colors[i] : nullptr,
                              useColour_ ? &out_.colors : nullptr)
        .total(opt_.weights);
  }
  // The grid again, its finest cells twice the median candidate reach (the points' spacing
  // shrinks as they are added; a ball of median size meets about eight cells).
  void rebuildGrid() {
    const std::size_t n = out_.size();
    std::vector<double> r(candReach2_.begin(), candReach2_.begin() + std::ptrdiff_t(n));
    std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(n / 2), r.end());
    double cell = 2 * std::sqrt(r[n / 2]);
    if (!(cell > 0) || !std::isfinite(cell)) {
      cell = 0;
      for (double x : candReach2_)
        if (std::isfinite(x)) cell = std::max(cell, 2 * std::sqrt(x));
      if (!(cell > 0)) cell = 1;  // every ball a point: any width finds them
    }
    grid_.reset(cell);
    for (std::uint32_t i = 0; i < n; ++i) grid_.add(i, pos()[i], std::sqrt(candReach2_[i]));
    gridBuiltAt_ = n;
  }
  void grow() {
    rings_.emplace_back(), reverse_.emplace_back(), normals_.emplace_back();
    closed_.push_back(0), reach2_.push_back(0), info_.push_back(0);
    retired_.push_back(0), candLen_.push_back(0), candReach2_.push_back(0);
    cand_.resize(cand_.size() + setSize_);
  }

  const RefinementOptions& opt_;
  PointCloud out_;
  const bool useColour_;
  const bool angle_;           // Section 3 angle-criterion rings (else the k nearest)
  const std::size_t setSize_;  // candidates per point: 2k (nearest rings) or 3k (angle rings)
  std::unique_ptr<MutableKnn> knn_;
  std::vector<std::uint32_t> cand_;  // setSize_ per point, the first candLen_[i] used
  std::vector<std::uint32_t> candLen_;
  std::vector<double> candReach2_;  // squared distance to the last candidate
  std::vector<std::vector<std::uint32_t>> rings_;
  std::vector<std::vector<std::uint32_t>> reverse_;  // reverse_[q]: the points whose ring holds q
  std::vector<Eigen::Vector3d> normals_;
  std::vector<char> closed_;
  std::vector<double> reach2_;  // squared distance to the farthest ring member
  std::vector<double> info_;
  std::vector<char> retired_;
  // Every point not retired, once, by its current M: the order of a recomputation from scratch
  // (a queue of lazy entries had grown to one per M update, and its sifts through them were a
  // sixth of the loop).
  std::unique_ptr<IndexedHeap<double, MoreInformation>> queue_;
  ReachGrid grid_;
  std::size_t gridBuiltAt_ = 0;
  LocalRing ring_;
  std::vector<std::uint32_t> found_, scratch_;
};

RefinementResult Refiner::run() {
  RefinementResult result;
  const std::size_t n = out_.size();
  const std::size_t target = std::size_t(std::llround(opt_.factor * double(n)));
  out_.positions.reserve(target);
  knn_ = std::make_unique<MutableKnn>(out_.positions);
  std::size_t knnBuiltAt = n;
  for (std::size_t i = 0; i < n; ++i) grow();
  cand_.reserve(target * setSize_);
  for (std::uint32_t i = 0; i < n; ++i) searchCandidates(i);
  for (std::uint32_t i = 0; i < n; ++i) updateRing(i);
  queue_ = std::make_unique<IndexedHeap<double, MoreInformation>>(std::max(target, n));
  {
    std::vector<HeapEntry<double>> entries(n);
    for (std::uint32_t i = 0; i < n; ++i) info_[i] = information(i), entries[i] = {info_[i], i};
    queue_->assign(std::move(entries));
  }
  rebuildGrid();
  const bool normals = out_.hasNormals();
  const bool scanIds = out_.hasScanIds();
  reportProgress(opt_.progress, "refinement", 0.0);
  constexpr std::size_t kProgressEvery = 2048;
  // s closer than this fraction of p's ring reach to an existing point would nearly duplicate
  // it (the reach spans about two spacings, so this is a tenth of a spacing).
  constexpr double kCoincident = 0.05;
  std::vector<std::uint32_t> near, affected, update, stamp;
  stamp.reserve(target);
  std::uint32_t round = 0;
  LocalRing sr;
  std::vector<Eigen::Vector3d> rp;
  // p leaves the queue only when it is retired (it is never chosen again).
  auto retire = [&](std::uint32_t p) {
    queue_->pop();
    retired_[p] = 1;
    ++result.retired;
  };
  while (out_.size() < target && !queue_->empty()) {
    const std::uint32_t p = queue_->top();
    const auto& ring = rings_[p];
    if (ring.size() < 2) {
      retire(p);
      continue;
    }
    // q: the ring member of highest M; r: its ring predecessor or successor of higher M.
    std::size_t qi = 0;
    for (std::size_t j = 1; j < ring.size(); ++j) {
      const double a = info_[ring[j]], b = info_[ring[qi]];
      if (a > b || (a == b && ring[j] < ring[qi])) qi = j;
    }
    const std::size_t m = ring.size();
    const bool hasPrev = closed_[p] || qi > 0;
    const bool hasNext = closed_[p] || qi + 1 < m;
    const std::uint32_t prev = ring[(qi + m - 1) % m], next = ring[(qi + 1) % m];
    std::uint32_t r;
    if (hasPrev && hasNext)
      r = (info_[prev] > info_[next] || (info_[prev] == info_[next] && prev < next)) ? prev : next;
    else
      r = hasPrev ? prev : next;
    const std::uint32_t q = ring[qi];
    const double mp = info_[p], mq = info_[q], mr = info_[r];
    const double sum = mp + mq + mr;
    const Eigen::Vector3d& P = pos()[p];
    // Offsets from p keep precision far from the origin.
    Eigen::Vector3d s = sum > 0
                            ? Eigen::Vector3d(P + (mq * (pos()[q] - P) + mr * (pos()[r] - P)) / sum)
                            : Eigen::Vector3d(P + ((pos()[q] - P) + (pos()[r] - P)) / 3.0);
    // Move s along its ring's normal by the operator (Section 5.3); its ring is of the same kind
    // as every point's, from its candidates among the present points.
    knn_->nearest(s, setSize_, kNone, near);
    if (near.empty() ||
        (pos()[near[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2_[p]) {
      retire(p);
      continue;
    }
    {
      // The ring functions need s as a member of the positions.
      out_.positions.push_back(s);
      const std::uint32_t sid = std::uint32_t(out_.size() - 1);
      ringInto(sid, near.data(), near.size(), sr);
      rp.clear();
      for (std::uint32_t x : sr.ids) rp.push_back(pos()[x]);
      const Eigen::Vector3d star = linsenPoint(s, rp, sr.closed);
      const Eigen::Vector3d move = (star - s).dot(sr.normal) * sr.normal;
      out_.positions.pop_back();
      // Only where the ring of s closes: on a one-sided ring (s at the front of a region that is
      // already refined) p* extrapolates, and s stays in the triangle p q r instead.
      if (sr.closed && move.allFinite()) {
        s += move;
        // The candidates of s where it is now (unmoved, `near` holds them already).
        knn_->nearest(s, setSize_, kNone, near);
      }
    }
    if ((pos()[near[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2_[p]) {
      retire(p);
      continue;
    }
    // Attributes of the new point.
    const std::uint32_t sid = std::uint32_t(out_.size());
    const std::size_t presentBefore = knn_->presentCount();
    out_.positions.push_back(s);
    if (useColour_) {
      const Eigen::Vector3f c =
          sum > 0 ? Eigen::Vector3f((float(mp) * out_.colors[p] + float(mq) * out_.colors[q] +
                                     float(mr) * out_.colors[r]) /
                                    float(sum))
                  : Eigen::Vector3f((out_.colors[p] + out_.colors[q] + out_.colors[r]) / 3.0f);
      out_.colors.push_back(c.cwiseMax(0.0f).cwiseMin(1.0f));  // rounding may step past 1
    }
    if (scanIds) out_.scanIds.push_back(out_.scanIds[p]);
    for (auto& f : out_.scalars) f.values.push_back(f.values[p]);
    knn_->add(sid);
    // MutableKnn scans its added points linearly until they are an eighth of its tree (some 20,000
    // at 170,000 points, three scans per insertion); a new tree every ~16 sqrt(n) additions
    // costs less than those scans.
    if (out_.size() - knnBuiltAt >=
        std::max<std::size_t>(1024, 16 * std::size_t(std::sqrt(double(out_.size()))))) {
      knn_ = std::make_unique<MutableKnn>(out_.positions);
      knnBuiltAt = out_.size();
    }
    grow();
    // Its candidates: the present points but itself, as before it was added.
    std::copy(near.begin(), near.end(), candidates(sid));
    candLen_[sid] = std::uint32_t(near.size());
    candReach2_[sid] = treeSquaredDistance(s, pos()[near.back()]);
    // The points whose candidates now include s: all of them while every point has all others
    // as candidates, else those whose candidate ball holds s strictly (at the ball's distance s
    // ranks after the last candidate, its index being the largest).
    affected.clear();
    if (presentBefore - 1 < setSize_) {
      for (std::uint32_t x = 0; x < sid; ++x) affected.push_back(x);
    } else {
      grid_.forEachHolding(s, [&](std::uint32_t x) {
        if (treeSquaredDistance(pos()[x], s) < candReach2_[x]) affected.push_back(x);
      });
    }
    for (std::uint32_t x : affected) addCandidate(x, sid);
    updateRing(sid);
    for (std::uint32_t x : affected) updateRing(x);
    if (normals) {
      Eigen::Vector3f nn = normals_[sid].cast<float>();
      if (nn.dot(out_.normals[p]) < 0) nn = -nn;
      out_.normals.push_back(nn);
    }
    if (out_.size() >= 2 * gridBuiltAt_)
      rebuildGrid();
    else
      grid_.add(sid, s, std::sqrt(candReach2_[sid]));
    // M depends on a point's ring and normal and on its ring members' normals: recomputed for
    // s, the points with new rings and every point whose ring holds one of them (retired points
    // too: their M still chooses q and r).
    affected.push_back(sid);
    if (++round == 0) std::fill(stamp.begin(), stamp.end(), 0), round = 1;
    stamp.resize(out_.size(), 0);
    update.clear();
    for (std::uint32_t x : affected) {
      if (stamp[x] != round) stamp[x] = round, update.push_back(x);
      for (std::uint32_t y : reverse_[x])
        if (stamp[y] != round) stamp[y] = round, update.push_back(y);
    }
    for (std::uint32_t x : update) {
      info_[x] = information(x);
      if (!retired_[x]) queue_->set(x, info_[x]);
    }
    ++result.inserted;
    result.ringUpdates += affected.size();
    result.informationUpdates += update.size();
    if (result.inserted % kProgressEvery == 0)
      reportProgress(opt_.progress, "refinement", double(out_.size() - n) / double(target - n));
  }
  reportProgress(opt_.progress, "refinement", 1.0);
  result.cloud = std::move(out_);
  return result;
}

}  // namespace

RefinementResult refinePointCloud(const PointCloud& cloud, const RefinementOptions& options) {
  checkConsistent(cloud);
  if (cloud.size() < 3)
    throw InputError("refine: " + std::to_string(cloud.size()) +
                     " points (at least 3 are needed to insert between them)");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!cloud.positions[i].allFinite())
      throw InputError("refine: point " + std::to_string(i) + " has a non-finite coordinate");
  if (!(options.factor >= 1 && options.factor <= 10))
    throw InputError("refine: factor " + std::to_string(options.factor) + " is not in [1, 10]");
  if (options.k < 2)
    throw InputError("refine: k = " + std::to_string(options.k) + " (must be >= 2)");
  if (options.rings == ReductionRings::Angle && options.k < kMinNeighbours)
    throw InputError("refine: k = " + std::to_string(options.k) + ": must be at least " +
                     std::to_string(kMinNeighbours) + " with angle rings");
  if (double(cloud.size()) * options.factor > double(std::numeric_limits<std::uint32_t>::max() - 1))
    throw InputError("refine: the result would exceed 2^32 - 2 points");
  Refiner refiner(cloud, options);
  return refiner.run();
}

}  // namespace pf::pointcloud
