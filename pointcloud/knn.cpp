#include "pointcloud/knn.h"

#include "pointcloud/kd_tree.h"
#include "pointcloud/morton.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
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

// Float rounding (relative 6e-8 of the centred coordinates) can swap candidates whose distances
// nearly tie, so the tree is asked for a few more than needed and the exact doubles decide.
constexpr int kExtraCandidates = 2;

// A lambda rather than a function, so that std::sort inlines it (a call per comparison was
// 13 % of a sweep).
constexpr auto nearerThan = [](const Neighbour& a, const Neighbour& b) {
  return a.squaredDistance < b.squaredDistance ||
         (a.squaredDistance == b.squaredDistance && a.index < b.index);
};

}  // namespace

struct KnnIndex::Impl {
  const std::vector<Eigen::Vector3d>* positions = nullptr;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  MortonFrame frame;
  std::vector<std::uint32_t> order;  // tree slot -> caller index
  // The tree's view of the points: Morton-ordered, centred, single precision. float halves the
  // memory traffic of the search; the exact order is restored afterwards from the doubles.
  std::vector<Eigen::Vector3f> treePoints;
  // Built on the first search that needs it: the sweep answers most queries without it (its
  // build was 0.17 s of the 10^6-point fan pipeline, on one thread).
  mutable std::once_flag treeBuilt;
  mutable std::unique_ptr<KdTree<float>> tree;

  const KdTree<float>& kdTree() const {
    std::call_once(treeBuilt, [this] { tree = std::make_unique<KdTree<float>>(treePoints, 16); });
    return *tree;
  }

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
    const std::size_t found =
        kdTree().nearest(query, ask, scratch.treeIndices.data(), scratch.treeDistances.data());
    for (std::size_t j = 0; j < found; ++j) {
      const std::uint32_t slot = scratch.treeIndices[j];
      const std::uint32_t index = order[slot];
      if (std::int64_t(index) == exclude) continue;
      out.push_back({index, ((*positions)[index] - exactQuery).squaredNorm(), slot});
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
  impl_->frame = MortonFrame::ofBox(lo, hi);
  impl_->order = mortonOrder(positions, impl_->frame, threads);
  impl_->treePoints.resize(n);
  for (std::size_t s = 0; s < n; ++s)
    impl_->treePoints[s] = (positions[impl_->order[s]] - impl_->centre).cast<float>();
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
  const KnnSweep sweep(*this, graph.k, options.threads);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const auto& range) {
      KnnScratch scratch;
      std::vector<Neighbour> rows;
      sweep.nearestOfSlots(range.begin(), range.end(), rows, scratch);
      for (std::size_t s = range.begin(); s != range.end(); ++s) {
        const std::uint32_t i = impl_->order[s];
        const Neighbour* row = rows.data() + (s - range.begin()) * kk;
        for (std::size_t j = 0; j < kk; ++j) {
          graph.indices[i * kk + j] = row[j].index;
          graph.squaredDistances[i * kk + j] = row[j].squaredDistance;
        }
      }
      counter.add(range.size());
    });
  });
  counter.finish();
  return graph;
}

namespace {

// How far beyond the expected k-th distance the block reaches: less makes it too small more
// often (the query then asks the tree), more makes every query rank more candidates. Chosen
// with bench/knn (knn_bench) on the bunny samples and a range scan.
constexpr double kReach = 1.3;
// A query first gathers the candidates within this factor of the previous query's squared
// k-th distance (a neighbour: similar density), and widens the search only if too few are.
constexpr float kNextReach = 1.3f;
// Blocks reach at most this many cells from their centre cell (else the lookups dominate).
constexpr int kMaxRadius = 3;
// A cell lookup (a binary search) costs about this many candidate distances.
constexpr double kLookupCost = 10;
// A block with more candidates than this many per ranked one asks the tree instead (clusters of
// coincident points would otherwise make the sweep quadratic).
constexpr std::size_t kMaxCandidatesPerRanked = 64;

// A candidate's rank key: its float distance's bits (non-negative floats order as their bit
// patterns) above its position among the candidates.
std::uint64_t keyOf(float distance, std::size_t candidate) {
  std::uint32_t bits;
  std::memcpy(&bits, &distance, sizeof bits);
  return std::uint64_t(bits) << 32 | candidate;
}

float floatOfKey(std::uint64_t key) {
  const std::uint32_t bits = std::uint32_t(key >> 32);
  float distance;
  std::memcpy(&distance, &bits, sizeof distance);
  return distance;
}

}  // namespace

KnnSweep::KnnSweep(const KnnIndex& index, int k, int threads) : index_(index.impl_.get()) {
  if (k < 1) throw InputError("kNN: k = " + std::to_string(k) + ", must be at least 1");
  const std::size_t n = index_->order.size();
  want_ = int(std::min<std::size_t>(std::size_t(k), n > 0 ? n - 1 : 0));
  if (want_ == 0) return;
  ask_ = int(std::min<std::size_t>(n - 1, std::size_t(want_) + kExtraCandidates));
  maxCandidates_ = kMaxCandidatesPerRanked * std::size_t(ask_);

  // The points' Morton codes in tree order (sorted), then for every depth the number of
  // non-empty cells: consecutive codes fall in different cells from the depth of their highest
  // differing bit on.
  const MortonFrame& frame = index_->frame;
  const auto& positions = *index_->positions;
  std::vector<std::uint64_t> codes(n);
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
      for (std::size_t s = range.begin(); s != range.end(); ++s)
        codes[s] = MortonFrame::code(frame.cell(positions[index_->order[s]]));
    });
  });
  constexpr int kBits = MortonFrame::kBits;
  std::vector<std::size_t> splitsAt(kBits + 1, 0);
  for (std::size_t s = 1; s < n; ++s) {
    const std::uint64_t diff = codes[s] ^ codes[s - 1];
    if (diff != 0) ++splitsAt[std::size_t(kBits - (63 - __builtin_clzll(diff)) / 3)];
  }
  // The depth and block radius (in cells) of least expected work per query. On a surface the
  // k-th neighbour of a cell holding m points on average lies about h sqrt(k / (pi m)) away
  // (h the cell's side); the block must reach that far with room to spare, so radius R =
  // ceil(kReach sqrt(k / (pi m))). A query then ranks about (2R + 1)^2 m candidates, and each
  // cell looks up (2R + 1)^3 others, shared by its m points. Depth 0 is one cell: brute force.
  double bestCost = double(n);
  std::size_t cells = 1;
  for (int d = 1; d <= kBits; ++d) {
    cells += splitsAt[std::size_t(d)];
    const double m = double(n) / double(cells);
    const int radius = int(std::ceil(kReach * std::sqrt(double(ask_) / (M_PI * m))));
    if (radius > kMaxRadius) break;
    const double side = 2.0 * radius + 1.0;
    const double cost = side * side * m + kLookupCost * side * side * side / m;
    if (cost < bestCost) bestCost = cost, depth_ = d, radius_ = radius;
  }
  const int shift = 3 * (kBits - depth_);
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint64_t key = depth_ == 0 ? 0 : codes[s] >> shift;
    if (s == 0 || key != cellKeys_.back()) {
      cellKeys_.push_back(key);
      cellStarts_.push_back(std::uint32_t(s));
    }
  }
  cellStarts_.push_back(std::uint32_t(n));
  cellSize_ = frame.scale > 0 ? double(std::uint64_t(1) << (kBits - depth_)) / frame.scale
                              : std::numeric_limits<double>::infinity();
  // Float coordinates and distances are exact to a few 1e-7 of the box; the block's edge is
  // moved in by far more than that, so no point outside it can rank among those inside.
  margin_ = frame.scale > 0 ? 4e-6 * double((1u << kBits) - 1) / frame.scale : 0.0;
}

KnnSweep::~KnnSweep() = default;

std::size_t KnnSweep::nearestOfSlots(std::size_t begin, std::size_t end,
                                     std::vector<Neighbour>& rows, KnnScratch& scratch) const {
  const std::size_t kk = std::size_t(want_);
  rows.resize((end - begin) * kk);
  if (kk == 0 || begin >= end) return 0;
  const auto& positions = *index_->positions;
  const auto& order = index_->order;
  const auto& points = index_->treePoints;
  const MortonFrame& frame = index_->frame;
  constexpr int kBits = MortonFrame::kBits;
  const std::uint32_t cellsPerAxis = std::uint32_t(1) << depth_;
  const std::size_t ask = std::size_t(ask_);
  std::size_t fallbacks = 0;

  auto viaTree = [&](std::size_t s) {
    const std::uint32_t i = order[s];
    const Eigen::Vector3d& p = positions[i];
    index_->search((p - index_->centre).cast<float>(), p, want_, i, scratch.treeRow, scratch);
    std::copy(scratch.treeRow.begin(), scratch.treeRow.end(),
              rows.begin() + std::ptrdiff_t((s - begin) * kk));
    ++fallbacks;
  };

  std::size_t cell =
      std::size_t(std::upper_bound(cellStarts_.begin(), cellStarts_.end(), std::uint32_t(begin)) -
                  cellStarts_.begin() - 1);
  for (; cell + 1 < cellStarts_.size() && cellStarts_[cell] < end; ++cell) {
    const std::size_t first = std::max<std::size_t>(begin, cellStarts_[cell]);
    const std::size_t last = std::min<std::size_t>(end, cellStarts_[cell + 1]);
    // The cell's coordinates, from any of its points; then the block of up to 27 cells.
    const Eigen::Matrix<std::uint32_t, 3, 1> c =
        depth_ == 0 ? Eigen::Matrix<std::uint32_t, 3, 1>::Zero()
                    : Eigen::Matrix<std::uint32_t, 3, 1>(
                          frame.cell(positions[order[cellStarts_[cell]]]).array() /
                          (std::uint32_t(1) << (kBits - depth_)));
    scratch.x.clear(), scratch.y.clear(), scratch.z.clear(), scratch.slots.clear();
    scratch.runEnds.clear(), scratch.runBoxes.clear();
    std::size_t selfOffset = 0;  // where the cell's own points start among the candidates
    bool crowded = false;
    const int r = radius_;
    for (int dz = -r; dz <= r && !crowded; ++dz)
      for (int dy = -r; dy <= r && !crowded; ++dy)
        for (int dx = -r; dx <= r && !crowded; ++dx) {
          const Eigen::Matrix<std::int64_t, 3, 1> nc =
              c.cast<std::int64_t>() + Eigen::Matrix<std::int64_t, 3, 1>(dx, dy, dz);
          if ((nc.array() < 0).any() || (nc.array() >= std::int64_t(cellsPerAxis)).any()) continue;
          std::size_t at = cell;
          if (dx != 0 || dy != 0 || dz != 0) {
            const std::uint64_t key = MortonFrame::code(nc.cast<std::uint32_t>());
            const auto it = std::lower_bound(cellKeys_.begin(), cellKeys_.end(), key);
            if (it == cellKeys_.end() || *it != key) continue;
            at = std::size_t(it - cellKeys_.begin());
          } else {
            selfOffset = scratch.x.size();
          }
          for (std::uint32_t s = cellStarts_[at]; s < cellStarts_[at + 1]; ++s) {
            scratch.x.push_back(points[s].x());
            scratch.y.push_back(points[s].y());
            scratch.z.push_back(points[s].z());
            scratch.slots.push_back(s);
          }
          scratch.runEnds.push_back(std::uint32_t(scratch.x.size()));
          // The cell's box (centred float coordinates), widened by the rounding margin.
          for (int a = 0; a < 3; ++a) {
            const double base = frame.lo[a] - index_->centre[a] + double(nc[a]) * cellSize_;
            scratch.runBoxes.push_back(float(base - margin_));
            scratch.runBoxes.push_back(float(base + cellSize_ + margin_));
          }
          crowded = scratch.x.size() > maxCandidates_;
        }
    if (crowded) {
      for (std::size_t s = first; s < last; ++s) viaTree(s);
      continue;
    }
    // The block's extent (centred model units, as the float points), open where it reaches
    // the edge of the grid: no point lies beyond that.
    Eigen::Vector3d blockLo, blockHi;
    for (int a = 0; a < 3; ++a) {
      const double inf = std::numeric_limits<double>::infinity();
      const double base = frame.lo[a] - index_->centre[a];
      const std::int64_t lo = std::int64_t(c[a]) - r, hi = std::int64_t(c[a]) + r + 1;
      blockLo[a] = depth_ == 0 || lo <= 0 ? -inf : base + double(lo) * cellSize_;
      blockHi[a] =
          depth_ == 0 || hi >= std::int64_t(cellsPerAxis) ? inf : base + double(hi) * cellSize_;
    }
    const std::size_t count = scratch.x.size();
    scratch.keys.resize(count + 1);
    scratch.distances.resize(count);
    scratch.row.resize(ask);
    const float* xs = scratch.x.data();
    const float* ys = scratch.y.data();
    const float* zs = scratch.z.data();
    std::uint64_t* keys = scratch.keys.data();
    for (std::size_t s = first; s < last; ++s) {
      const std::size_t self = selfOffset + (s - cellStarts_[cell]);
      const float qx = xs[self], qy = ys[self], qz = zs[self];
      const Eigen::Vector3d q(qx, qy, qz);
      const double edge = std::min((q - blockLo).minCoeff(), (blockHi - q).minCoeff()) - margin_;
      if (!(edge > 0)) {
        viaTree(s);
        continue;
      }
      const float reach = float(std::min(edge * edge, double(std::numeric_limits<float>::max())));
      // Start from the previous query's k-th distance (a neighbour, a similar density).
      float t = scratch.lastKth > 0 ? kNextReach * scratch.lastKth
                                    : float(std::min(0.25 * cellSize_ * cellSize_, double(reach)));
      if (!(t > 0)) t = reach;
      scratch.x[self] = std::numeric_limits<float>::quiet_NaN();  // never ranks (NaN <= t fails)
      // Cells whose box lies beyond the limit are passed over; in the others, distances in one
      // loop the compiler vectorises, the nearer ones gathered in another.
      float* dist = scratch.distances.data();
      const std::size_t runs = scratch.runEnds.size();
      std::size_t nearer = 0;
      for (;;) {
        const float limit = std::min(t, reach);
        nearer = 0;
        for (std::size_t r = 0, from = 0; r < runs; from = scratch.runEnds[r++]) {
          const float* box = scratch.runBoxes.data() + 6 * r;
          const float gx = std::max({box[0] - qx, qx - box[1], 0.0f});
          const float gy = std::max({box[2] - qy, qy - box[3], 0.0f});
          const float gz = std::max({box[4] - qz, qz - box[5], 0.0f});
          if (gx * gx + gy * gy + gz * gz > limit) continue;
          const std::size_t to = scratch.runEnds[r];
          for (std::size_t j = from; j < to; ++j) {
            const float ddx = xs[j] - qx, ddy = ys[j] - qy, ddz = zs[j] - qz;
            dist[j] = ddx * ddx + ddy * ddy + ddz * ddz;
          }
          for (std::size_t j = from; j < to; ++j) {
            keys[nearer] = keyOf(dist[j], j);
            nearer += dist[j] <= limit ? 1 : 0;
          }
        }
        if (nearer >= ask || limit >= reach) break;
        t = t > 0 ? 4 * t : reach;
      }
      scratch.x[self] = qx;
      if (nearer < ask) {
        viaTree(s);
        continue;
      }
      // The ask nearest by float distance, in that order (integer keys sort fast); their exact
      // distances then differ from it only by rounding, so an insertion sort puts them in the
      // exact order (ties by index) at little more than one pass.
      if (nearer > ask) std::nth_element(keys, keys + (ask - 1), keys + nearer);
      std::sort(keys, keys + ask);
      scratch.lastKth = floatOfKey(keys[ask - 1]);
      const Eigen::Vector3d& p = positions[order[s]];
      Neighbour* row = scratch.row.data();
      for (std::size_t j = 0; j < ask; ++j) {
        const std::uint32_t slot = scratch.slots[std::uint32_t(keys[j])];
        const std::uint32_t index = order[slot];
        Neighbour nb{index, (positions[index] - p).squaredNorm(), slot};
        std::size_t at = j;
        for (; at > 0 && nearerThan(nb, row[at - 1]); --at) row[at] = row[at - 1];
        row[at] = nb;
      }
      std::copy(row, row + kk, rows.begin() + std::ptrdiff_t((s - begin) * kk));
    }
  }
  return fallbacks;
}

}  // namespace pf::pointcloud
