#include "pointcloud/neighbourhood.h"
#include "pointcloud/neighbourhood_where.h"

#include "pointcloud/angle.h"
#include "pointcloud/knn.h"
#include "pointcloud/local_ring.h"
#include "pointcloud/progress.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

namespace pf::pointcloud {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;

// Gaps are differences of atan2 values, exact to a few ulps of 2 pi; a regular grid's gaps of
// exactly pi/2 must count as meeting a limit of pi/2.
constexpr double kAngleSlack = 1e-9;

// A candidate whose projection onto the plane is shorter than this fraction of its distance
// lies (numerically) on the normal line through p: it has no direction around p.
constexpr double kMinProjectedFraction = 1e-9;

// Used when the candidates do not span a plane (one point, all points equal): a defined,
// finite normal instead of whatever the eigen solver makes of a zero matrix.
const Eigen::Vector3d kFallbackNormal(0.0, 0.0, 1.0);

// A candidate with its direction in the plane.
struct Candidate {
  std::uint32_t index;
  std::uint32_t slot;  // in the index's Morton order
  double distance;     // from p, model units
  double x, y;         // its offset from p projected into the plane (u, w axes)
  double angle;        // in the plane, (-pi, pi], counter-clockwise about the plane normal
};

// The angle is taken only for the candidates the selection looks at: the k nearest, and the
// further ones only while a gap stays open. Most interior rings close with the k nearest, so
// this skips about two thirds of the atan2 calls (10 % of a one-thread fan pipeline in perf).
void takeAngle(Candidate& c) {
  c.angle = polarAngle(c.y, c.x);
}

// One point's candidates: its row of the block's kNN rows (read in place, not copied).
struct NeighbourRow {
  const Neighbour* first = nullptr;
  const Neighbour* last = nullptr;
  const Neighbour* begin() const { return first; }
  const Neighbour* end() const { return last; }
  std::size_t size() const { return std::size_t(last - first); }
};

// Working memory of one thread.
struct Scratch {
  KnnScratch knn;
  std::vector<Neighbour> rows;  // the kNN rows of the current block of points
  NeighbourRow found;
  std::vector<Candidate> candidates;
  std::vector<Candidate> ring;  // kept sorted by angle
};

// The ccw gap of a ring sorted by angle from member `from` to member `to`; the step that passes
// the end of the array is the one across the branch cut of atan2 and adds a full turn (also
// when all angles are equal: a ring of points in one direction has one gap of 2 pi).
double gapBetween(const std::vector<Candidate>& ring, std::size_t from, std::size_t to) {
  const double g = ring[to].angle - ring[from].angle;
  return to > from ? g : g + kTwoPi;
}

// Largest gap of a ring sorted by angle, and the position i whose gap is ring[i] -> ring[i+1].
std::pair<double, std::size_t> largestGap(const std::vector<Candidate>& ring) {
  if (ring.size() < 2) return {kTwoPi, 0};
  double best = -1;
  std::size_t at = 0;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const double g = gapBetween(ring, i, (i + 1) % ring.size());
    if (g > best) best = g, at = i;
  }
  return {best, at};
}

void insertSorted(std::vector<Candidate>& ring, const Candidate& c) {
  auto it =
      std::upper_bound(ring.begin(), ring.end(), c,
                       [](const Candidate& a, const Candidate& b) { return a.angle < b.angle; });
  ring.insert(it, c);
}

// Whether c lies in the direction of a ring member (it would only add a zero-area triangle).
bool sharesDirection(const std::vector<Candidate>& ring, const Candidate& c) {
  for (const Candidate& r : ring) {
    const double d = std::abs(r.angle - c.angle);
    if (d <= kAngleSlack || d >= kTwoPi - kAngleSlack) return true;
  }
  return false;
}

// Whether c lies strictly inside a gap of `ring` wider than `limit`.
bool fillsWideGap(const std::vector<Candidate>& ring, const Candidate& c, double limit) {
  if (ring.empty()) return true;
  auto it = std::upper_bound(ring.begin(), ring.end(), c.angle,
                             [](double a, const Candidate& b) { return a < b.angle; });
  const std::size_t next = it == ring.end() ? 0 : std::size_t(it - ring.begin());
  const std::size_t prev =
      it == ring.begin() ? ring.size() - 1 : std::size_t(it - ring.begin()) - 1;
  if (sharesDirection(ring, c)) return false;
  const double gap = ring.size() == 1 ? kTwoPi : gapBetween(ring, prev, next);
  return gap > limit + kAngleSlack;
}

// The selection rule of the angle criterion (Linsen 2001, Section 3). The paper asks for k
// neighbours, near ones first, with no angle between successive ones above the limit, but does
// not say how to choose among candidates. Chosen here, because every step is defined and it
// reduces to the plain k nearest wherever those already surround p:
//   1. take the k nearest candidates, skipping any in the direction of one already taken (it
//      would only add a zero-area triangle);
//   2. while some gap exceeds the limit, go on through the candidates in distance order and
//      add a candidate only if it lies strictly inside a gap wider than the limit (gaps only
//      shrink, so a skipped candidate never becomes useful later);
//   3. if the ring closed with more than k members, drop members one by one back towards k,
//      always the one whose removal leaves the smallest merged gap (ties: the farther, then
//      the larger index), never one whose removal would open a gap above the limit. This
//      thins out the one-sided cluster of Figure 1 of the paper instead of keeping it.
// A ring that cannot close is a boundary ring: steps 1 and 2 only, rotated so that its
// largest gap runs from the last member to the first. Pinned by neighbourhood_test.cpp
// (Figure1CaseIsRepaired, SelectionRuleIsPinned).
void selectRing(Scratch& s, int k, double limit, bool bySlot, std::vector<std::uint32_t>& out,
                bool& boundary) {
  auto& cands = s.candidates;
  auto& ring = s.ring;
  ring.clear();
  std::size_t j = 0;
  for (; j < cands.size() && ring.size() < std::size_t(k); ++j) {
    takeAngle(cands[j]);
    if (!sharesDirection(ring, cands[j])) insertSorted(ring, cands[j]);
  }
  double gap = largestGap(ring).first;
  for (; j < cands.size() && gap > limit + kAngleSlack; ++j) {
    takeAngle(cands[j]);
    if (!fillsWideGap(ring, cands[j], limit)) continue;
    insertSorted(ring, cands[j]);
    gap = largestGap(ring).first;
  }
  boundary = ring.size() < 2 || gap > limit + kAngleSlack;
  if (!boundary) {
    while (ring.size() > std::size_t(k)) {
      std::size_t best = ring.size();
      double bestGap = 0;
      const std::size_t m = ring.size();
      for (std::size_t i = 0; i < m; ++i) {
        const double merged = gapBetween(ring, (i + m - 1) % m, (i + 1) % m);
        if (merged > limit + kAngleSlack) continue;
        const bool better =
            best == m || merged < bestGap ||
            (merged == bestGap &&
             (ring[i].distance > ring[best].distance ||
              (ring[i].distance == ring[best].distance && ring[i].index > ring[best].index)));
        if (better) best = i, bestGap = merged;
      }
      if (best == m) break;
      ring.erase(ring.begin() + std::ptrdiff_t(best));
    }
  }
  out.clear();
  std::size_t start = 0;
  if (boundary && ring.size() >= 2) start = (largestGap(ring).second + 1) % ring.size();
  for (std::size_t j = 0; j < ring.size(); ++j) {
    const Candidate& c = ring[(start + j) % ring.size()];
    out.push_back(bySlot ? c.slot : c.index);
  }
}

// Plane of p and its candidates by PCA of the coordinates relative to p (double), then the
// candidates' directions in that plane.
Eigen::Vector3d fitAndProject(const std::vector<Eigen::Vector3d>& positions, std::uint32_t i,
                              Scratch& s) {
  const Eigen::Vector3d& p = positions[i];
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // of p (at 0) and the candidates, relative to p
  for (const Neighbour& nb : s.found) mean += positions[nb.index] - p;
  const double count = double(s.found.size() + 1);
  mean /= count;
  // The six sums of the symmetric covariance in scalars: Eigen's cov += d d^T went through a
  // temporary on the stack whose reloads stalled (a quarter of this loop's time in perf).
  // p's own term is (0 - mean)(0 - mean)^T.
  double xx = mean.x() * mean.x(), xy = mean.x() * mean.y(), xz = mean.x() * mean.z();
  double yy = mean.y() * mean.y(), yz = mean.y() * mean.z(), zz = mean.z() * mean.z();
  for (const Neighbour& nb : s.found) {
    const Eigen::Vector3d d = positions[nb.index] - p - mean;
    xx += d.x() * d.x(), xy += d.x() * d.y(), xz += d.x() * d.z();
    yy += d.y() * d.y(), yz += d.y() * d.z(), zz += d.z() * d.z();
  }
  Eigen::Matrix3d cov;
  cov << xx, xy, xz, xy, yy, yz, xz, yz, zz;
  Eigen::Vector3d normal = kFallbackNormal;
  if (s.found.size() >= 2 && cov.allFinite() && cov.trace() > 0) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov / cov.trace());
    const Eigen::Vector3d v = eig.eigenvectors().col(0);
    if (v.allFinite() && v.norm() > 0.5) normal = v.normalized();
  }
  const Eigen::Vector3d u = normal.unitOrthogonal();
  const Eigen::Vector3d w = normal.cross(u);
  s.candidates.clear();
  for (const Neighbour& nb : s.found) {
    if (nb.squaredDistance == 0) continue;  // a duplicate of p: no direction, a zero-area fan
    const Eigen::Vector3d d = positions[nb.index] - p;
    const double x = d.dot(u), y = d.dot(w);
    const double dist = std::sqrt(nb.squaredDistance);
    // Squared lengths, not std::hypot (7 % of the whole fan pipeline): x and y are bounded by
    // the distance to a neighbour, far from overflow.
    if (x * x + y * y <= kMinProjectedFraction * kMinProjectedFraction * nb.squaredDistance)
      continue;
    // A second copy of an accepted candidate (duplicates in the cloud) would make a
    // zero-area triangle; copies have equal distances and come one after another.
    bool copy = false;
    for (auto it = s.candidates.rbegin(); it != s.candidates.rend() && it->distance == dist; ++it)
      copy = copy || positions[it->index] == positions[nb.index];
    if (copy) continue;
    // Filled in place (a Candidate built on the stack and copied stalled its reload).
    Candidate& added = s.candidates.emplace_back();
    added.index = nb.index, added.slot = nb.slot, added.distance = dist, added.x = x, added.y = y;
    added.angle = 0.0;
  }
  return normal;
}

}  // namespace

void selectAngleRingInto(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                         const std::uint32_t* candidates, std::size_t count, int k, double maxAngle,
                         LocalRing& ring) {
  thread_local Scratch s;
  thread_local std::vector<Neighbour> rows;
  const Eigen::Vector3d& p = positions[centre];
  rows.resize(count);
  for (std::size_t j = 0; j < count; ++j) {
    // Left to right, as the kd-trees rank (kd_tree.h treeSquaredDistance).
    const Eigen::Vector3d& q = positions[candidates[j]];
    double d2 = 0;
    for (int c = 0; c < 3; ++c) d2 += (p[c] - q[c]) * (p[c] - q[c]);
    rows[j].index = candidates[j];
    rows[j].squaredDistance = d2;
    rows[j].slot = 0;
  }
  s.found = {rows.data(), rows.data() + count};
  ring.normal = fitAndProject(positions, centre, s);
  bool boundary = true;
  selectRing(s, k, maxAngle, false, ring.ids, boundary);
  ring.closed = !boundary;
}

void validate(const NeighbourhoodOptions& options) {
  // The names are the words shared by the command line (--k, --candidates, --max-angle-deg)
  // and the Python module (k, candidates, max_angle_deg); the angle is shown in degrees, the
  // unit both take.
  if (options.k < kMinNeighbours || options.k > kMaxNeighbours)
    throw InputError("k = " + std::to_string(options.k) + ": must be " +
                     std::to_string(kMinNeighbours) + " to " + std::to_string(kMaxNeighbours));
  if (options.candidates != 0 &&
      (options.candidates <= options.k || options.candidates > kMaxCandidates))
    throw InputError("candidates = " + std::to_string(options.candidates) +
                     ": must exceed k = " + std::to_string(options.k) + " and be at most " +
                     std::to_string(kMaxCandidates) + " (or 0 for 3k)");
  validateMaxAngle(options.maxAngle);
}

void validateMaxAngle(double maxAngle) {
  if (maxAngle > 0 && maxAngle < M_PI) return;
  std::ostringstream degrees;  // 6 significant digits: 180, not 180.000000 or 179.99999999
  degrees << maxAngle * 180.0 / M_PI;
  throw InputError("max angle = " + degrees.str() +
                   " degrees: must lie strictly between 0 and 180");
}

Neighbourhoods computeNeighbourhoods(const std::vector<Eigen::Vector3d>& positions,
                                     const NeighbourhoodOptions& options) {
  validate(options);  // before the index, whose build checks the points
  return computeNeighbourhoods(KnnIndex(positions, options.threads), positions, options);
}

namespace {

// The distance to the k'-th candidate of a sweep row of rowLength entries (infinite when the
// cloud had fewer than k' + 1 points, so that the row is shorter).
double kthOf(const Neighbour* row, std::size_t rowLength, int kPrime) {
  return rowLength == std::size_t(kPrime) ? std::sqrt(row[rowLength - 1].squaredDistance)
                                          : std::numeric_limits<double>::infinity();
}

// Point i's ring from its sweep row into `ring`, its plane normal and boundary flag into entry
// `at` of `result`, and the ring's length into result.offsets[at + 1] (the prefix sum comes
// later). Writes only entry `at`: safe from several threads for distinct entries.
void makeRing(const std::vector<Eigen::Vector3d>& positions, std::uint32_t i, const Neighbour* row,
              std::size_t rowLength, const NeighbourhoodOptions& options, bool bySlot,
              std::size_t at, Scratch& s, std::vector<std::uint32_t>& ring,
              Neighbourhoods& result) {
  s.found = {row, row + rowLength};
  const Eigen::Vector3d normal = fitAndProject(positions, i, s);
  bool boundary = true;
  selectRing(s, options.k, options.maxAngle, bySlot, ring, boundary);
  result.planeNormals[at] = normal.cast<float>();
  result.boundary[at] = boundary ? 1 : 0;
  result.offsets[at + 1] = ring.size();
}

// computeNeighbourhoods and computeNeighbourhoodsBySlot: the same rings, stored and named by
// caller's index or by slot.
Neighbourhoods compute(const KnnIndex& index, const std::vector<Eigen::Vector3d>& positions,
                       const NeighbourhoodOptions& options, bool bySlot,
                       const RingSelector* select = nullptr,
                       std::vector<double>* kthDistance = nullptr) {
  validate(options);
  const std::size_t n = positions.size();
  if (index.size() != n)
    throw InputError("computeNeighbourhoods: the index holds " + std::to_string(index.size()) +
                     " points, not " + std::to_string(n));
  Neighbourhoods result;
  result.offsets.assign(n + 1, 0);
  result.boundary.assign(n, 0);
  result.planeNormals.assign(n, kFallbackNormal.cast<float>());
  if (kthDistance) kthDistance->assign(n, std::numeric_limits<double>::infinity());
  if (n == 0) return result;
  const int kPrime = options.candidates != 0 ? options.candidates : 3 * options.k;

  reportProgress(options.progress, "neighbourhoods", 0.0);
  const auto& order = index.order();

  // Rings are gathered per block of Morton-ordered points (so the work stays cache friendly),
  // then scattered into the caller's order once all sizes are known.
  constexpr std::size_t kBlock = 1024;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::vector<std::uint32_t>> blockRings(blocks);
  ProgressCounter counter(options.progress, "neighbourhoods", n);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const KnnSweep sweep(index, kPrime, options.threads);
  const std::size_t rowLength = std::size_t(sweep.k());
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      Scratch s;
      std::vector<std::uint32_t> ring;
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        auto& data = blockRings[b];
        // Rings hold k members, a few more where gap fillers were needed: k + 2 per point
        // avoids the doubling of a vector that overflows (which made this 64 MB at 10^6 points).
        data.reserve(kBlock * std::size_t(options.k + 2));
        const std::size_t end = std::min(n, (b + 1) * kBlock);
        sweep.nearestOfSlots(b * kBlock, end, s.rows, s.knn);
        for (std::size_t slot = b * kBlock; slot < end; ++slot) {
          const std::uint32_t i = order[slot];
          const Neighbour* row = s.rows.data() + (slot - b * kBlock) * rowLength;
          if (select) {
            // Searched but not kept: an empty boundary ring, the default normal.
            const double kth = kthOf(row, rowLength, kPrime);
            (*kthDistance)[i] = kth;
            if (!(*select)(i, kth)) {
              result.boundary[bySlot ? slot : i] = 1;
              continue;
            }
          }
          makeRing(positions, i, row, rowLength, options, bySlot, bySlot ? slot : i, s, ring,
                   result);
          data.insert(data.end(), ring.begin(), ring.end());
        }
        counter.add(end - b * kBlock);
      }
    });
  });
  std::partial_sum(result.offsets.begin(), result.offsets.end(), result.offsets.begin());
  result.indices.resize(result.offsets[n]);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        const std::uint32_t* src = blockRings[b].data();
        const std::size_t end = std::min(n, (b + 1) * kBlock);
        for (std::size_t slot = b * kBlock; slot < end; ++slot) {
          const std::size_t i = bySlot ? slot : order[slot];
          const std::size_t m = result.offsets[i + 1] - result.offsets[i];
          std::copy(src, src + m, result.indices.begin() + std::ptrdiff_t(result.offsets[i]));
          src += m;
        }
        std::vector<std::uint32_t>().swap(blockRings[b]);
      }
    });
  });
  counter.finish();
  return result;
}

}  // namespace

Neighbourhoods computeNeighbourhoodsWhere(const KnnIndex& index,
                                          const std::vector<Eigen::Vector3d>& positions,
                                          const NeighbourhoodOptions& options,
                                          const RingSelector& select,
                                          std::vector<double>& kthDistance) {
  return compute(index, positions, options, false, &select, &kthDistance);
}

Neighbourhoods computeNeighbourhoods(const KnnIndex& index,
                                     const std::vector<Eigen::Vector3d>& positions,
                                     const NeighbourhoodOptions& options) {
  return compute(index, positions, options, false);
}

// Why in waves: a tile of S Jacobi steps of smoothing needs the rings of the points within
// S - 1 hops of its own points, and its halo (one candidate ball plus S ring hops, with a
// margin) holds many more: a tile of 170,000 bunny points in 8 had 98,475 points of which 40,803
// lie within 19 hops of its 20,857 own ones, and the kNN sweep over all of them was most of the
// tile's neighbourhood time (0.23 of 0.30 s). So the sweep runs block by block (1,024 points
// along the index's Morton order) where the waves need a point: first the blocks holding
// seeds, then those a wave reaches. The rings are those of computeNeighbourhoods, row for row.
Neighbourhoods computeNeighbourhoodsWithinHops(const KnnIndex& index,
                                               const std::vector<Eigen::Vector3d>& positions,
                                               const NeighbourhoodOptions& options,
                                               const std::vector<std::uint8_t>& seeds, int hops,
                                               std::vector<double>& kthDistance,
                                               std::vector<std::uint16_t>& depth) {
  validate(options);
  const std::size_t n = positions.size();
  if (index.size() != n || seeds.size() != n)
    throw InputError("computeNeighbourhoodsWithinHops: " + std::to_string(n) + " points, " +
                     std::to_string(index.size()) + " in the index, " +
                     std::to_string(seeds.size()) + " seed flags");
  if (hops < 0 || hops >= int(kBeyondHops) - 1)
    throw InputError("computeNeighbourhoodsWithinHops: hops = " + std::to_string(hops) +
                     ": must be 0 to " + std::to_string(int(kBeyondHops) - 2));
  Neighbourhoods result;
  result.offsets.assign(n + 1, 0);
  result.boundary.assign(n, 1);  // empty boundary rings until made
  result.planeNormals.assign(n, kFallbackNormal.cast<float>());
  kthDistance.assign(n, std::numeric_limits<double>::infinity());
  depth.assign(n, kBeyondHops);
  if (n == 0) return result;
  const int kPrime = options.candidates != 0 ? options.candidates : 3 * options.k;
  const auto& order = index.order();
  constexpr std::size_t kBlock = 1024;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::uint32_t> blockOf(n);
  for (std::size_t slot = 0; slot < n; ++slot) blockOf[order[slot]] = std::uint32_t(slot / kBlock);
  const KnnSweep sweep(index, kPrime, options.threads);
  const std::size_t rowLength = std::size_t(sweep.k());
  // Per swept block: the seeds' rings (in slot order) and the other points' candidate rows,
  // row r of the block for the point whose rowOf is r.
  std::vector<std::vector<std::uint32_t>> blockRings(blocks);
  std::vector<std::vector<Neighbour>> blockRows(blocks);
  std::vector<char> swept(blocks, 0);
  std::vector<std::uint32_t> rowOf(n, 0);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  // Until the prefix sum at the end, offsets[i + 1] is the length of i's ring.
  auto ringOf = [&](Scratch& s, std::uint32_t i, const Neighbour* row,
                    std::vector<std::uint32_t>& ring) {
    makeRing(positions, i, row, rowLength, options, false, i, s, ring, result);
  };
  auto sweepBlocks = [&](const std::vector<std::uint32_t>& list) {
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, list.size(), 1), [&](const auto& r) {
        Scratch s;
        std::vector<std::uint32_t> ring;
        for (std::size_t at = r.begin(); at != r.end(); ++at) {
          const std::size_t b = list[at], begin = b * kBlock, end = std::min(n, begin + kBlock);
          sweep.nearestOfSlots(begin, end, s.rows, s.knn);
          std::uint32_t others = 0;
          for (std::size_t slot = begin; slot < end; ++slot) others += seeds[order[slot]] ? 0 : 1;
          blockRows[b].resize(std::size_t(others) * rowLength);
          others = 0;
          for (std::size_t slot = begin; slot < end; ++slot) {
            const std::uint32_t i = order[slot];
            const Neighbour* row = s.rows.data() + (slot - begin) * rowLength;
            kthDistance[i] = kthOf(row, rowLength, kPrime);
            if (!seeds[i]) {
              rowOf[i] = others;
              std::copy(row, row + rowLength,
                        blockRows[b].begin() + std::ptrdiff_t(std::size_t(others++) * rowLength));
              continue;
            }
            ringOf(s, i, row, ring);
            blockRings[b].insert(blockRings[b].end(), ring.begin(), ring.end());
          }
        }
      });
    });
    for (std::uint32_t b : list) swept[b] = 1;
  };
  // The blocks of the seeds, then the waves: the points first reached in hop h from the rings
  // of hop h - 1, their blocks swept where not yet, their rings made.
  std::vector<std::uint32_t> list;
  for (std::size_t i = 0; i < n; ++i)
    if (seeds[i]) {
      depth[i] = 0;
      if (!swept[blockOf[i]]) swept[blockOf[i]] = 1, list.push_back(blockOf[i]);
    }
  for (std::uint32_t b : list) swept[b] = 0;
  std::sort(list.begin(), list.end());
  sweepBlocks(list);
  std::vector<std::uint32_t> wave, next;
  auto reach = [&](int h, const std::uint32_t* ring, std::size_t size) {
    for (std::size_t m = 0; m < size; ++m) {
      const std::uint32_t j = ring[m];
      if (depth[j] != kBeyondHops) continue;
      depth[j] = std::uint16_t(h);
      if (h <= hops) next.push_back(j);
    }
  };
  for (std::uint32_t b : list) {
    const std::uint32_t* ring = blockRings[b].data();
    for (std::size_t slot = b * kBlock, end = std::min(n, slot + kBlock); slot < end; ++slot) {
      const std::uint32_t i = order[slot];
      if (!seeds[i]) continue;
      reach(1, ring, result.offsets[i + 1]);
      ring += result.offsets[i + 1];
    }
  }
  std::vector<std::vector<std::uint32_t>> wavePoints;  // by wave
  std::vector<std::vector<std::uint32_t>> waveRings;   // rowLength slots per wave point
  for (int h = 1; h <= hops && !next.empty(); ++h) {
    wave.swap(next);
    next.clear();
    std::sort(wave.begin(), wave.end());  // the work in index order, whatever the rings' order
    list.clear();
    for (std::uint32_t i : wave)
      if (!swept[blockOf[i]]) swept[blockOf[i]] = 1, list.push_back(blockOf[i]);
    for (std::uint32_t b : list) swept[b] = 0;
    std::sort(list.begin(), list.end());
    sweepBlocks(list);
    std::vector<std::uint32_t> store(wave.size() * rowLength);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, wave.size(), 256), [&](const auto& r) {
        Scratch s;
        std::vector<std::uint32_t> ring;
        for (std::size_t w = r.begin(); w != r.end(); ++w) {
          const std::uint32_t i = wave[w];
          ringOf(s, i, blockRows[blockOf[i]].data() + std::size_t(rowOf[i]) * rowLength, ring);
          std::copy(ring.begin(), ring.end(), store.begin() + std::ptrdiff_t(w * rowLength));
        }
      });
    });
    for (std::size_t w = 0; w < wave.size(); ++w)
      reach(h + 1, store.data() + w * rowLength, result.offsets[wave[w] + 1]);
    waveRings.push_back(std::move(store));
    wavePoints.push_back(wave);
  }
  blockRows = {};
  std::partial_sum(result.offsets.begin(), result.offsets.end(), result.offsets.begin());
  result.indices.resize(result.offsets[n]);
  for (std::size_t b = 0; b < blocks; ++b) {
    if (blockRings[b].empty()) continue;
    const std::uint32_t* src = blockRings[b].data();
    for (std::size_t slot = b * kBlock, end = std::min(n, slot + kBlock); slot < end; ++slot) {
      const std::uint32_t i = order[slot];
      if (!seeds[i]) continue;
      const std::size_t m = result.offsets[i + 1] - result.offsets[i];
      std::copy(src, src + m, result.indices.begin() + std::ptrdiff_t(result.offsets[i]));
      src += m;
    }
  }
  for (std::size_t h = 0; h < wavePoints.size(); ++h)
    for (std::size_t w = 0; w < wavePoints[h].size(); ++w) {
      const std::uint32_t i = wavePoints[h][w];
      const std::uint32_t* src = waveRings[h].data() + w * rowLength;
      std::copy(src, src + (result.offsets[i + 1] - result.offsets[i]),
                result.indices.begin() + std::ptrdiff_t(result.offsets[i]));
    }
  return result;
}

Neighbourhoods computeNeighbourhoodsBySlot(const KnnIndex& index,
                                           const std::vector<Eigen::Vector3d>& positions,
                                           const NeighbourhoodOptions& options) {
  return compute(index, positions, options, true);
}

}  // namespace pf::pointcloud
