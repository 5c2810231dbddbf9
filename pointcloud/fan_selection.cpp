#include "pointcloud/fan_selection.h"

#include "pointcloud/fan_stars.h"
#include "pointcloud/progress.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <numeric>
#include <string>
#include <utility>

namespace pf::pointcloud {

namespace {

using namespace fan_stars;

// Sectors are kept as 16-bit pseudo-angles (fan_stars.h: 4 for a full turn), 16384 to a
// quarter turn: 4 bytes per triangle corner instead of 16, and the wrap-around of a turn is the
// wrap-around of the integers. Rays through one point have one pseudo-angle, so sectors that
// share a ray still meet exactly.
constexpr double kUnitsPerQuarter = 16384;
// Two sectors overlap when they share more than this (1/16384 of a quarter turn, 0.0055
// degrees): rounding, not geometry.
constexpr int kOverlapUnits = 1;
// An uncovered arc of a point's star narrower than this (16 units, about 0.09 degrees) is no gap
// worth a triangle: no pixel sees it.
constexpr int kGapUnits = 16;
// After this many passes every candidate is kept at once: each pass keeps at least one, so the
// passes end anyway, but a pathological input should not need one pass per triangle.
constexpr std::size_t kMaxPasses = 64;
// A star point counts as above a triangle's plane (on the side its normal points to) when its
// elevation, seen from the corner, exceeds this sine (about 2.9 degrees): clearly outside the
// triangle, not noise on a flat part.
constexpr double kAboveSine = 0.05;
// Per corner, the points above are capped so that three fit a byte, as the circumcircle counts.
constexpr std::uint32_t kMaxAbove = 63;

// A corner's sector: from (low 16 bits) and to (high 16 bits); from == to = no sector.
using Sector = std::uint32_t;
std::uint16_t fromOf(Sector s) {
  return std::uint16_t(s & 0xffff);
}
std::uint16_t toOf(Sector s) {
  return std::uint16_t(s >> 16);
}
bool faces(Sector s) {
  return fromOf(s) != toOf(s);
}
int lengthOf(Sector s) {
  return std::uint16_t(toOf(s) - fromOf(s));
}

bool overlap(Sector s, Sector t) {
  return int(std::uint16_t(fromOf(t) - fromOf(s))) + kOverlapUnits < lengthOf(s) ||
         int(std::uint16_t(fromOf(s) - fromOf(t))) + kOverlapUnits < lengthOf(t);
}

std::uint16_t quantize(double pseudoAngle) {
  return std::uint16_t(std::uint32_t(std::lround(pseudoAngle * kUnitsPerQuarter)) & 0xffff);
}

// Per triangle: out (not kept, not a candidate), a candidate of the current pass, kept in the
// current pass, kept in an earlier one.
enum Status : std::uint8_t { kOut = 0, kCandidate = 1, kKeptNow = 2, kKept = 3 };
// Per triangle, set during a round: a better candidate overlaps it / a triangle kept in this
// pass does.
constexpr std::uint8_t kBlocked = 1, kRejected = 2;

// The arcs of a turn (65536 units) that no interval covers, as (start, length); intervals
// are (start, length) in units, and may wrap past a turn. A full cover gives none, no interval
// gives the whole turn.
void uncoveredArcs(std::vector<std::pair<int, int>>& intervals,
                   std::vector<std::pair<int, int>>& arcs) {
  arcs.clear();
  if (intervals.empty()) {
    arcs.push_back({0, 65536});
    return;
  }
  std::sort(intervals.begin(), intervals.end());
  // Start after the first interval's start, carrying what wrapping intervals cover past 65536.
  const int origin = intervals.front().first;
  int reach = origin;
  for (const auto& [start, len] : intervals) reach = std::max(reach, start + len - 65536);
  reach = std::max(reach, origin);  // intervals wrapping past the origin cover up to `reach`
  for (const auto& [start, len] : intervals) {
    if (start > reach) arcs.push_back({reach, start - reach});
    reach = std::max(reach, start + len);
  }
  if (reach < origin + 65536) arcs.push_back({reach, origin + 65536 - reach});
}

// The longest overlap of the sector (from, length) with one of the arcs (start, length), all in
// units modulo a turn.
int widestOverlap(int from, int length, const std::vector<std::pair<int, int>>& arcs) {
  int widest = 0;
  for (const auto& [start, len] : arcs) {
    // The arc relative to the sector's start; it may also reach into the sector from before.
    const int s = std::uint16_t(start - from);
    if (len >= 65536) return length;
    if (s < length) widest = std::max(widest, std::min(length, s + len) - s);
    if (s + len > 65536) widest = std::max(widest, std::min(length, s + len - 65536));
  }
  return widest;
}

}  // namespace

FanSelection selectFanTriangles(const std::vector<Eigen::Vector3d>& x,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<Triangle>& triangles,
                                const FanSelectionOptions& options) {
  const std::size_t n = x.size(), count = triangles.size();
  checkFanInput("fan selection", n, normals, triangles);
  FanSelection result;
  if (count == 0) return result;
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const Stars stars = starsOf(n, triangles);
  constexpr std::size_t kGrain = 1024;
  tbb::enumerable_thread_specific<Star> starOfThread(
      [&] { return Star(x, normals, triangles, stars); });

  // The order's parts and, per position in the stars, the corner's sector.
  std::vector<Sector> sector(stars.slots.size(), 0);
  // Per triangle and corner, the corner's star points above the triangle's plane.
  std::vector<std::array<std::uint8_t, 3>> above(count, {0, 0, 0});
  const std::vector<RankParts> parts = rankParts(
      x, triangles, stars, starOfThread, arena, /*full=*/true,
      [&](const Star& star, const Star::Slot& c, std::size_t position) {
        const StarPoint &q1 = star.points[c.first], &q2 = star.points[c.second];
        const Eigen::Vector3d facing = q1.d.cross(q2.d);
        const double limit = kAboveSine * facing.norm();
        std::uint32_t up = 0;
        for (const StarPoint& q : star.points) up += q.d.dot(facing) > limit * q.d.norm();
        above[c.slot / 3][c.slot % 3] = std::uint8_t(std::min(up, kMaxAbove));
        const double along = facing.dot(star.normal());
        if (!(cross(q1.p, q2.p) > 0 && along > 0 &&
              along * along > kMinFacingCosine * kMinFacingCosine * facing.squaredNorm()))
          return;
        sector[position] = Sector(quantize(q1.angle)) | (Sector(quantize(q2.angle)) << 16);
      });
  auto better = [&](std::uint32_t s, std::uint32_t t) {
    const RankParts &p = parts[s], &q = parts[t];
    const std::uint32_t cp = std::uint32_t(p.inCircle[0]) + p.inCircle[1] + p.inCircle[2] +
                             above[s][0] + above[s][1] + above[s][2];
    const std::uint32_t cq = std::uint32_t(q.inCircle[0]) + q.inCircle[1] + q.inCircle[2] +
                             above[t][0] + above[t][1] + above[t][2];
    if (cp != cq) return cp < cq;
    if (p.longestBits != q.longestBits) return p.longestBits < q.longestBits;
    auto edge = [&](std::uint32_t i, const RankParts& r) {
      const std::uint32_t u = triangles[i][r.longest], v = triangles[i][(r.longest + 1) % 3];
      return (std::uint64_t(std::min(u, v)) << 32) | std::max(u, v);
    };
    const std::uint64_t ep = edge(s, p), eq = edge(t, q);
    if (ep != eq) return ep < eq;
    return s < t;
  };

  // Per point, the pairs of its corners whose sectors overlap (star positions relative to the
  // point's first, both below 256; a point with a larger star is a corner of over 255 triangles
  // and has its pairs found in every round instead): the rounds then read only those.
  std::vector<std::uint64_t> pairOffsets(n + 1, 0);
  // Two sweeps, counting and then writing in place: no growing buffers (first writes to fresh
  // pages are costly on a virtual machine).
  auto pairsAt = [&](std::size_t a, auto&& emit) {
    const std::uint32_t begin = stars.offsets[a], end = stars.offsets[a + 1];
    if (end - begin > 256) return;
    for (std::uint32_t i = begin; i < end; ++i) {
      const Sector si = sector[i];
      if (!faces(si)) continue;
      for (std::uint32_t j = i + 1; j < end; ++j)
        if (faces(sector[j]) && overlap(si, sector[j]))
          emit(std::uint8_t(i - begin), std::uint8_t(j - begin));
    }
  };
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
      for (std::size_t a = r.begin(); a != r.end(); ++a) {
        std::uint32_t c = 0;
        pairsAt(a, [&](std::uint8_t, std::uint8_t) { ++c; });
        pairOffsets[a + 1] = c;
      }
    });
  });
  std::partial_sum(pairOffsets.begin(), pairOffsets.end(), pairOffsets.begin());
  std::vector<std::array<std::uint8_t, 2>> pairs(pairOffsets[n]);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
      for (std::size_t a = r.begin(); a != r.end(); ++a) {
        std::uint64_t q = pairOffsets[a];
        pairsAt(a, [&](std::uint8_t i, std::uint8_t j) { pairs[q++] = {i, j}; });
      }
    });
  });

  std::vector<std::atomic<std::uint8_t>> status(count), marks(count);
  auto statusOf = [&](std::uint32_t t) { return status[t].load(std::memory_order_relaxed); };
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 1 << 14), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        marks[i].store(0, std::memory_order_relaxed);
        status[i].store(kOut, std::memory_order_relaxed);
      }
    });
  });
  // The first pass's candidates: every triangle that faces one of its corners.
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
      for (std::size_t a = r.begin(); a != r.end(); ++a)
        for (std::uint32_t i = stars.offsets[a]; i < stars.offsets[a + 1]; ++i)
          if (faces(sector[i]))
            status[stars.slots[i] / 3].store(kCandidate, std::memory_order_relaxed);
    });
  });

  // Rounds stamp the points that still hold a candidate; a round visits only those.
  std::vector<std::atomic<std::uint32_t>> stamp(n);
  for (auto& s : stamp) s.store(0, std::memory_order_relaxed);
  std::uint32_t round = 0;
  std::vector<std::uint32_t> active;
  auto collect = [&](auto&& keep, std::size_t size, std::vector<std::uint32_t>& out) {
    // In index order, in parallel: per block, then joined.
    constexpr std::size_t kBlock = 1 << 14;
    const std::size_t blocks = (size + kBlock - 1) / kBlock;
    std::vector<std::vector<std::uint32_t>> pieces(blocks);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b)
          for (std::size_t i = b * kBlock; i < std::min(size, (b + 1) * kBlock); ++i)
            if (keep(i)) pieces[b].push_back(std::uint32_t(i));
      });
    });
    out.clear();
    for (const auto& p : pieces) out.insert(out.end(), p.begin(), p.end());
  };

  // One greedy pass over the candidates: rounds until none is left.
  std::vector<std::uint32_t> undecided;
  auto pass = [&] {
    collect([&](std::size_t i) { return statusOf(std::uint32_t(i)) == kCandidate; }, count,
            undecided);
    while (!undecided.empty()) {
      ++round;
      ++result.rounds;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, undecided.size(), kGrain),
                          [&](const auto& r) {
                            for (std::size_t k = r.begin(); k != r.end(); ++k)
                              for (std::uint32_t c : triangles[undecided[k]])
                                stamp[c].store(round, std::memory_order_relaxed);
                          });
      });
      collect([&](std::size_t a) { return stamp[a].load(std::memory_order_relaxed) == round; }, n,
              active);
      arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<std::size_t>(0, active.size(), 256), [&](const auto& r) {
              // Marks t for the overlapping u: rejected when u was kept in this pass, blocked when
              // u is a better candidate.
              auto against = [&](std::uint32_t t, std::uint32_t u, std::uint8_t& mark) {
                const std::uint8_t su = statusOf(u);
                if (su == kKeptNow)
                  mark |= kRejected;
                else if (su == kCandidate && better(u, t))
                  mark |= kBlocked;
              };
              for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::uint32_t a = active[k];
                const std::uint32_t begin = stars.offsets[a], end = stars.offsets[a + 1];
                if (end - begin > 256) {
                  for (std::uint32_t i = begin; i < end; ++i) {
                    const std::uint32_t t = stars.slots[i] / 3;
                    if (!faces(sector[i]) || statusOf(t) != kCandidate) continue;
                    std::uint8_t mark = 0;
                    for (std::uint32_t j = begin; j < end; ++j)
                      if (j != i && faces(sector[j]) && overlap(sector[i], sector[j]))
                        against(t, stars.slots[j] / 3, mark);
                    if (mark != 0) marks[t].fetch_or(mark, std::memory_order_relaxed);
                  }
                  continue;
                }
                for (std::uint64_t q = pairOffsets[a]; q < pairOffsets[a + 1]; ++q) {
                  const std::uint32_t t = stars.slots[begin + pairs[q][0]] / 3;
                  const std::uint32_t u = stars.slots[begin + pairs[q][1]] / 3;
                  const std::uint8_t st = statusOf(t), su = statusOf(u);
                  if (st == kCandidate) {
                    std::uint8_t mark = 0;
                    against(t, u, mark);
                    if (mark != 0) marks[t].fetch_or(mark, std::memory_order_relaxed);
                  }
                  if (su == kCandidate) {
                    std::uint8_t mark = 0;
                    against(u, t, mark);
                    if (mark != 0) marks[u].fetch_or(mark, std::memory_order_relaxed);
                  }
                }
              }
            });
      });
      // Decided: rejected by a kept one, or kept when no better candidate overlaps it.
      arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<std::size_t>(0, undecided.size(), kGrain), [&](const auto& r) {
              for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::uint32_t t = undecided[k];
                const std::uint8_t m = marks[t].exchange(0, std::memory_order_relaxed);
                if (m & kRejected)
                  status[t].store(kOut, std::memory_order_relaxed);
                else if (m == 0)
                  status[t].store(kKeptNow, std::memory_order_relaxed);
              }
            });
      });
      std::vector<std::uint32_t> next;
      next.reserve(undecided.size());
      for (std::uint32_t t : undecided)
        if (statusOf(t) == kCandidate) next.push_back(t);
      undecided.swap(next);
    }
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 1 << 14), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          if (statusOf(std::uint32_t(i)) == kKeptNow)
            status[i].store(kKept, std::memory_order_relaxed);
      });
    });
    ++result.passes;
  };

  std::size_t facingSomewhere = 0;
  for (std::size_t i = 0; i < count; ++i)
    facingSomewhere += statusOf(std::uint32_t(i)) == kCandidate;
  result.folded = count - facingSomewhere;
  pass();
  for (std::size_t i = 0; i < count; ++i) result.greedy += statusOf(std::uint32_t(i)) == kKept;

  // Gaps: at every point, the arcs of its star that its kept triangles leave uncovered; the
  // triangles not kept over them are the next pass's candidates. A point without a gap keeps
  // none (kept triangles are only added), so a pass looks only where the last one found gaps.
  std::vector<std::uint32_t> gapPoints(n);
  for (std::uint32_t a = 0; a < n; ++a) gapPoints[a] = a;
  std::vector<std::atomic<std::uint8_t>> hasGap(n);
  for (;;) {
    std::atomic<bool> any{false};
    arena.execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, gapPoints.size(), 256), [&](const auto& r) {
            std::vector<std::pair<int, int>> intervals;  // the kept sectors, then the gaps
            std::vector<std::pair<int, int>> gaps;
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
              const std::uint32_t a = gapPoints[k];
              const std::uint32_t begin = stars.offsets[a], end = stars.offsets[a + 1];
              // The arcs around a that no kept sector covers, as (start, length) from angle 0.
              intervals.clear();
              for (std::uint32_t j = begin; j < end; ++j)
                if (faces(sector[j]) && statusOf(stars.slots[j] / 3) == kKept)
                  intervals.push_back({fromOf(sector[j]), lengthOf(sector[j])});
              uncoveredArcs(intervals, gaps);
              bool gap = false;
              for (std::uint32_t i = begin; i < end && !gaps.empty(); ++i) {
                const std::uint32_t t = stars.slots[i] / 3;
                if (!faces(sector[i]) || statusOf(t) == kKept) continue;
                if (widestOverlap(fromOf(sector[i]), lengthOf(sector[i]), gaps) > kGapUnits) {
                  status[t].store(kCandidate, std::memory_order_relaxed);
                  gap = true;
                }
              }
              hasGap[a].store(gap, std::memory_order_relaxed);
              if (gap) any.store(true, std::memory_order_relaxed);
            }
          });
    });
    if (!any.load()) break;
    std::vector<std::uint32_t> still;
    for (std::uint32_t a : gapPoints)
      if (hasGap[a].load(std::memory_order_relaxed)) still.push_back(a);
    gapPoints.swap(still);
    if (result.passes >= kMaxPasses) {
      for (std::size_t i = 0; i < count; ++i)
        if (statusOf(std::uint32_t(i)) == kCandidate)
          status[i].store(kKept, std::memory_order_relaxed);
      break;
    }
    pass();
  }

  // Kept ones in input order.
  std::vector<std::uint32_t> kept;
  collect([&](std::size_t i) { return statusOf(std::uint32_t(i)) == kKept; }, count, kept);
  result.triangles.reserve(kept.size());
  for (std::uint32_t t : kept) result.triangles.push_back(triangles[t]);
  result.filled = kept.size() - result.greedy;
  result.dropped = count - kept.size();
  return result;
}

}  // namespace pf::pointcloud
