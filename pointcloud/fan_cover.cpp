#include "pointcloud/fan_cover.h"

#include "pointcloud/fan_stars.h"
#include "pointcloud/progress.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>

namespace pf::pointcloud {

namespace {

using namespace fan_stars;

// sin(10 degrees): a triangle whose smallest angle is smaller is counted as a sliver.
constexpr double kSliverSine = 0.17364817766693033;

// Which side of the line p -> q the point r lies on (> 0: left), times |q - p|.
double orient(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
  return cross(q - p, r - p);
}

// Counter-clockwise turn from `base` to `angle`, in [0, 4).
double offset(double angle, double base) {
  const double d = angle - base;
  return d < 0 ? d + 4 : d;
}

// A triangle (a, first, second) at its corner a, projected; `first` -> `second`
// counter-clockwise.
struct Corner {
  Eigen::Vector2d p1, p2;
  double from, to;     // pseudo-angles of p1 and p2
  double tol;          // how near a line a point counts as on it, for lines through p1 and p2
  std::uint64_t arcs;  // the star's angular arcs the sector spans (all when there are too many)
};

struct Piece {
  double lo, hi;
};

// Whether t's sector (a, first, second) is the union of the sectors of better usable triangles
// at a whose far edges lie beyond (or on) t's far edge; `used` = pieces the cover took. The
// better ones are `usable[i]` for the bits i of `candidates` (in rank order), or all of
// `usable` when `all`; the others give no piece (the caller's choice).
bool coveredAt(const Corner& t, const std::vector<Corner>& usable, bool all,
               std::uint64_t candidates, std::vector<Piece>& pieces, int& used) {
  const double length = offset(t.to, t.from);
  const double tolT = t.tol;
  // A point of the cover's far edge at least as far out as t's far edge.
  auto beyondT = [&](const Eigen::Vector2d& w) { return orient(t.p1, t.p2, w) <= tolT; };
  pieces.clear();
  std::uint64_t pieceArcs = 0;  // the arcs of the triangles that gave pieces
  auto consider = [&](const Corner& s) {
    const double s0 = offset(s.from, t.from), s1 = offset(s.to, t.from);
    if (s0 == s1) return;
    const double tolS = s.tol;
    // t's ray through w meets s's far edge beyond t's far edge: w lies on a's side of it.
    auto insideS = [&](const Eigen::Vector2d& w) { return orient(s.p1, s.p2, w) >= -tolS; };
    if (s0 < s1) {
      if (s0 >= length) return;
      const bool endsInside = s1 < length;
      if (beyondT(s.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({s0, endsInside ? s1 : length}), pieceArcs |= s.arcs;
    } else {  // through t's first ray: [s0, 4) and [0, s1]
      const bool endsInside = s1 < length;
      if (s1 > 0 && insideS(t.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({0.0, endsInside ? s1 : length}), pieceArcs |= s.arcs;
      if (s0 < length && beyondT(s.p1) && insideS(t.p2))
        pieces.push_back({s0, length}), pieceArcs |= s.arcs;
    }
  };
  if (all) {
    for (const Corner& s : usable) consider(s);
  } else {
    for (std::uint64_t bits = candidates; bits != 0; bits &= bits - 1)
      consider(usable[std::size_t(__builtin_ctzll(bits))]);
  }
  // An arc of t in no piece's triangle is a gap (a piece spans whole arcs).
  if ((pieceArcs & t.arcs) != t.arcs) return false;
  std::sort(pieces.begin(), pieces.end(),
            [](const Piece& p, const Piece& q) { return p.lo < q.lo; });
  double reach = 0;
  used = 0;
  for (const Piece& p : pieces) {
    if (p.lo > reach) return false;
    if (p.hi > reach) {
      reach = p.hi;
      ++used;
      if (reach >= length) return true;
    }
  }
  return false;
}

// Pseudo-angles closer than this are one direction for the arcs (far below any angle between
// two points of a star, far above the rounding of coveredAt's offsets, about 1e-15): the arcs
// then only rule out covers that coveredAt would refuse as well.
constexpr double kSameDirection = 1e-12;
constexpr std::uint32_t kMaxArcs = 64;

// Numbers the star's directions counter-clockwise (pseudo-angles within kSameDirection of the
// previous one join it) and gives every point its arc: the gap after its direction. Returns
// the number of arcs; `mixed` gets the directions (below 64) that join different
// pseudo-angles, where one sector may overlap another by less than kSameDirection.
std::uint32_t numberArcs(std::vector<StarPoint>& points,
                         std::vector<std::pair<double, std::uint32_t>>& byAngle,
                         std::uint64_t& mixed) {
  mixed = 0;
  byAngle.clear();
  for (std::uint32_t k = 0; k < points.size(); ++k) byAngle.push_back({points[k].angle, k});
  std::sort(byAngle.begin(), byAngle.end());
  std::uint32_t arc = 0;
  for (std::size_t k = 0; k < byAngle.size(); ++k) {
    if (k > 0 && byAngle[k].first - byAngle[k - 1].first > kSameDirection)
      ++arc;
    else if (k > 0 && byAngle[k].first != byAngle[k - 1].first && arc < 64)
      mixed |= std::uint64_t(1) << arc;
    points[byAngle[k].second].arc = arc;
  }
  std::uint32_t arcs = arc + 1;
  // The last direction and the first (across angle 0 = 4) may be one too.
  if (arcs > 1 && byAngle.front().first + 4 - byAngle.back().first <= kSameDirection) {
    for (std::size_t k = byAngle.size(); k-- > 0 && points[byAngle[k].second].arc == arc;)
      points[byAngle[k].second].arc = 0;
    // Group `arc` is gone; the first now joins values near 4 and near 0.
    if (arc < 64) mixed &= ~(std::uint64_t(1) << arc);
    mixed |= 1;
    --arcs;
  }
  return arcs;
}

// The arcs from direction `from` counter-clockwise to direction `to`.
std::uint64_t arcsBetween(std::uint32_t from, std::uint32_t to, std::uint32_t arcs) {
  auto below = [](std::uint32_t k) {
    return k >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << k) - 1;
  };
  if (from <= to) return below(to) & ~below(from);
  return below(arcs) & ~(below(from) & ~below(to));
}

// Per-corner flags of the second pass.
constexpr std::uint8_t kCovered = 1, kCoveredByTwo = 2, kBestAtPoint = 4;

// A triangle's place in the order "better": its rank (points in circumcircles, at most 189,
// then the float bits of the longest edge's squared length: 40 bits), packed with the corner's
// position in its star into one integer; among equal ranks, the longest edge's vertices, then
// the input index.
constexpr int kAtBits = 24;
constexpr std::uint64_t kAtMask = (std::uint64_t(1) << kAtBits) - 1;
struct Tie {
  std::uint64_t edge;
  std::uint32_t index;
  bool operator<(const Tie& o) const { return edge != o.edge ? edge < o.edge : index < o.index; }
};

}  // namespace

FanCover fanCover(const std::vector<Eigen::Vector3d>& x,
                  const std::vector<Eigen::Vector3f>& normals,
                  const std::vector<Triangle>& triangles, const FanCoverOptions& options) {
  const std::size_t n = x.size(), count = triangles.size();
  checkFanInput("fan cover", n, normals, triangles);
  FanCover result;
  if (count == 0) return result;
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const Stars stars = starsOf(n, triangles);
  constexpr std::size_t kGrain = 1024;
  tbb::enumerable_thread_specific<Star> starOfThread(
      [&] { return Star(x, normals, triangles, stars); });

  // Pass 1, per point: the order's parts (fan_stars.h).
  const std::vector<RankParts> parts =
      rankParts(x, triangles, stars, starOfThread, arena, /*full=*/false,
                [](const Star&, const Star::Slot&, std::size_t) {});

  // Pass 2, per point: which triangles at it are covered there by better ones, and its best.
  // Each slot is written by its point's thread only; the other corners' flags are read, so
  // that a triangle already kept (best at a point) or covered by two (all its flags can say)
  // is not tried again: the flags' union, all that is used, comes out the same.
  std::vector<std::atomic<std::uint8_t>> flags(3 * count);
  auto mark = [&](std::uint32_t slot, std::uint8_t f) {
    flags[slot].store(flags[slot].load(std::memory_order_relaxed) | f, std::memory_order_relaxed);
  };
  auto flagsOf = [&](std::size_t i) {
    return flags[3 * i].load(std::memory_order_relaxed) |
           flags[3 * i + 1].load(std::memory_order_relaxed) |
           flags[3 * i + 2].load(std::memory_order_relaxed);
  };
  auto settled = [&](std::size_t i) {
    const int f = flagsOf(i);
    return (f & kBestAtPoint) || (f & (kCovered | kCoveredByTwo)) == (kCovered | kCoveredByTwo);
  };
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
      Star& star = starOfThread.local();
      std::vector<std::uint64_t> order;  // rank << kAtBits | position in the star
      std::vector<Tie> ties;             // per position in the star
      std::vector<Corner> usable;
      std::vector<Piece> pieces;
      std::vector<std::pair<double, std::uint32_t>> byAngle;
      std::array<std::uint64_t, kMaxArcs> spanning, startsIn, endsIn;
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        star.build(std::uint32_t(a), true);
        const std::size_t size = star.corners.size();
        if (size == 0) continue;
        if (size > kAtMask)
          throw InputError("fan cover: point " + std::to_string(a) + " is a corner of " +
                           std::to_string(size) + " triangles (at most " + std::to_string(kAtMask) +
                           ")");
        order.clear();
        ties.clear();
        for (std::size_t i = 0; i < size; ++i) {
          const std::uint32_t ti = star.corners[i].slot / 3;
          const Triangle& t = triangles[ti];
          const RankParts& r = parts[ti];
          const std::uint64_t circles =
              std::uint64_t(r.inCircle[0]) + r.inCircle[1] + r.inCircle[2];
          const std::uint32_t u = t[r.longest], v = t[(r.longest + 1) % 3];
          order.push_back((((circles << 32) | r.longestBits) << kAtBits) | i);
          ties.push_back({(std::uint64_t(std::min(u, v)) << 32) | std::max(u, v), ti});
        }
        // Best first: a triangle's possible covers are the usable ones before it. Sorted by
        // rank, then runs of one rank by their ties.
        std::sort(order.begin(), order.end());
        for (std::size_t k = 0; k + 1 < size;) {
          std::size_t end = k + 1;
          while (end < size && (order[end] >> kAtBits) == (order[k] >> kAtBits)) ++end;
          if (end - k > 1)
            std::sort(order.begin() + k, order.begin() + end,
                      [&](std::uint64_t p, std::uint64_t q) {
                        return ties[p & kAtMask] < ties[q & kAtMask];
                      });
          k = end;
        }
        mark(star.corners[order[0] & kAtMask].slot, kBestAtPoint);
        std::uint64_t mixed = 0;  // directions that join different pseudo-angles
        const std::uint32_t arcs = numberArcs(star.points, byAngle, mixed);
        usable.clear();
        std::uint64_t reached = 0;  // the arcs of the usable triangles so far
        // Per arc, the usable triangles so far that span it, and those that span none (within
        // one direction): the candidates for a cover, while there are at most 64 of both
        // (else every usable one is a candidate).
        const bool byArc = arcs <= kMaxArcs;
        if (byArc) {
          std::fill(spanning.begin(), spanning.begin() + arcs, 0);
          std::fill(startsIn.begin(), startsIn.begin() + arcs, 0);
          std::fill(endsIn.begin(), endsIn.begin() + arcs, 0);
        }
        std::uint64_t spanningNone = 0;
        const Eigen::Vector3d& normal = star.normal();
        for (std::size_t k = 0; k < order.size(); ++k) {
          const Star::Slot& corner = star.corners[order[k] & kAtMask];
          const StarPoint &q1 = star.points[corner.first], &q2 = star.points[corner.second];
          const Eigen::Vector3d facing = q1.d.cross(q2.d);
          const double along = facing.dot(normal);
          if (!(cross(q1.p, q2.p) > 0 && along > 0 &&
                along * along > kMinFacingCosine * kMinFacingCosine * facing.squaredNorm()))
            continue;
          const Corner c{q1.p,
                         q2.p,
                         q1.angle,
                         q2.angle,
                         kOnLine * (q1.squared + q2.squared),
                         byArc ? arcsBetween(q1.arc, q2.arc, arcs) : ~std::uint64_t(0)};
          int used = 0;
          // A cover spans every arc t spans (it may lie in one direction only, the arcs then say
          // nothing).
          if (k > 0 && (reached & c.arcs) == c.arcs && !settled(corner.slot / 3)) {
            const bool all = !byArc || usable.size() > 64 || c.arcs == 0;
            // Also those that end in the direction t starts in, or start in the one it ends in:
            // they may overlap t by less than kSameDirection (and fill such a gap).
            std::uint64_t candidates = spanningNone;
            if (!all && (mixed >> q1.arc & 1)) candidates |= endsIn[q1.arc];
            if (!all && (mixed >> q2.arc & 1)) candidates |= startsIn[q2.arc];
            if (!all)
              for (std::uint64_t bits = c.arcs; bits != 0; bits &= bits - 1)
                candidates |= spanning[std::size_t(__builtin_ctzll(bits))];
            if (coveredAt(c, usable, all, candidates, pieces, used))
              mark(corner.slot, std::uint8_t(kCovered | (used == 2 ? kCoveredByTwo : 0)));
          }
          if (byArc && usable.size() < 64) {
            const std::uint64_t bit = std::uint64_t(1) << usable.size();
            if (c.arcs == 0) spanningNone |= bit;
            startsIn[q1.arc] |= bit;
            endsIn[q2.arc] |= bit;
            for (std::uint64_t bits = c.arcs; bits != 0; bits &= bits - 1)
              spanning[std::size_t(__builtin_ctzll(bits))] |= bit;
          }
          usable.push_back(c);
          reached |= c.arcs;
        }
      }
    });
  });

  // Kept: best at one of its corners, or covered at none; written out in input order.
  auto kept = [&](std::size_t i) {
    const int f = flagsOf(i);
    return (f & kBestAtPoint) || !(f & kCovered);
  };
  constexpr std::size_t kBlock = 1 << 15;
  const std::size_t blocks = (count + kBlock - 1) / kBlock;
  std::vector<std::size_t> keptBefore(blocks + 1, 0), byTwo(blocks, 0), slivers(blocks, 0);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        for (std::size_t i = b * kBlock; i < std::min(count, (b + 1) * kBlock); ++i) {
          if (kept(i)) {
            ++keptBefore[b + 1];
            continue;
          }
          if (flagsOf(i) & kCoveredByTwo) ++byTwo[b];
          const Triangle& t = triangles[i];
          double l[3];
          for (int e = 0; e < 3; ++e) l[e] = (x[t[(e + 1) % 3]] - x[t[e]]).norm();
          std::sort(l, l + 3);
          const double twiceArea = (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
          if (twiceArea < kSliverSine * l[1] * l[2]) ++slivers[b];
        }
      }
    });
  });
  std::partial_sum(keptBefore.begin(), keptBefore.end(), keptBefore.begin());
  result.triangles.resize(keptBefore[blocks]);
  result.dropped = count - keptBefore[blocks];
  result.droppedByTwo = std::accumulate(byTwo.begin(), byTwo.end(), std::size_t{0});
  result.droppedSlivers = std::accumulate(slivers.begin(), slivers.end(), std::size_t{0});
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        Triangle* out = result.triangles.data() + keptBefore[b];
        for (std::size_t i = b * kBlock; i < std::min(count, (b + 1) * kBlock); ++i)
          if (kept(i)) *out++ = triangles[i];
      }
    });
  });
  return result;
}

}  // namespace pf::pointcloud
