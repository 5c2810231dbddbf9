#include "pointcloud/fan_cover.h"

#include "pointcloud/progress.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>

namespace pf::pointcloud {

namespace {

// A triangle used at a corner must face within 60 degrees of the corner's normal: projected
// along it, its sector then keeps its orientation and most of its width; beyond, a fold or
// the other side of a thin part could pass for a cover.
constexpr double kMinFacingCosine = 0.5;
// A star point within 1 % of the circumradius from the circle counts as on it (squared: 1 -
// 0.99^2): of a quad whose four points are nearly concyclic, both pairs then rank alike and
// the longest edge decides, the same for both triangles of a pair, instead of rounding.
constexpr double kCircleMargin = 1.0 - 0.99 * 0.99;
// A point this close to a line (relative to the squared size of the triangle) counts as on
// it: a shared corner is exactly on its own edges, and nearly collinear corners should not
// turn a cover into a gap by rounding.
constexpr double kOnLine = 1e-9;
// The per-corner count of star points inside a circumcircle is capped so that three fit a
// byte; a star has far fewer points on any sampling.
constexpr std::uint32_t kMaxCornerCount = 63;
// sin(10 degrees): a triangle whose smallest angle is smaller is counted as a sliver.
constexpr double kSliverSine = 0.17364817766693033;

double cross(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

// Which side of the line p -> q the point r lies on (> 0: left), times |q - p|.
double orient(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
  return cross(q - p, r - p);
}

// A monotonic stand-in for the angle of a direction, in [0, 4) for a full turn (2 = pi);
// cheaper than atan2 and exactly the same for the same vector, so that sectors that share a
// ray share its value.
double pseudoAngle(const Eigen::Vector2d& p) {
  const double s = std::abs(p.x()) + std::abs(p.y());
  if (s == 0) return 0;
  const double c = p.x() / s;
  return p.y() >= 0 ? 1 - c : 3 + c;
}

// Counter-clockwise turn from `base` to `angle`, in [0, 4).
double offset(double angle, double base) {
  const double d = angle - base;
  return d < 0 ? d + 4 : d;
}

// The triangles at each point: slot 3 t + j for the corner j of triangle t.
struct Stars {
  std::vector<std::uint32_t> offsets;  // n + 1
  std::vector<std::uint32_t> slots;
};

Stars starsOf(std::size_t n, const std::vector<Triangle>& triangles) {
  Stars s;
  s.offsets.assign(n + 1, 0);
  for (const Triangle& t : triangles)
    for (std::uint32_t c : t) ++s.offsets[c + 1];
  std::partial_sum(s.offsets.begin(), s.offsets.end(), s.offsets.begin());
  s.slots.resize(3 * triangles.size());
  std::vector<std::uint32_t> cursor(s.offsets.begin(), s.offsets.end() - 1);
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (std::uint32_t j = 0; j < 3; ++j)
      s.slots[cursor[triangles[t][j]]++] = std::uint32_t(3 * t + j);
  return s;
}

// A triangle (a, first, second) seen from its corner a, projected along a's normal with a at
// the origin; `first` -> `second` counter-clockwise when usable.
struct Corner {
  std::uint32_t slot;
  Eigen::Vector2d p1, p2;
  std::uint32_t first, second;
  double from, to;  // pseudo-angles of p1 and p2
  double tol;       // how near a line a point counts as on it, for lines through p1 and p2
  bool usable;
};

class StarView {
 public:
  StarView(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3f>& normals,
           const std::vector<Triangle>& triangles, const Stars& stars)
      : x_(x), normals_(normals), triangles_(triangles), stars_(stars) {}

  void build(std::uint32_t a, std::vector<Corner>& out) const {
    out.clear();
    const Eigen::Vector3d n = normals_[a].cast<double>().normalized();
    const Eigen::Vector3d e1 =
        (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
            .cross(n)
            .normalized();
    const Eigen::Vector3d e2 = n.cross(e1);
    const Eigen::Vector3d& xa = x_[a];
    for (std::uint32_t i = stars_.offsets[a]; i < stars_.offsets[a + 1]; ++i) {
      const std::uint32_t slot = stars_.slots[i];
      const Triangle& t = triangles_[slot / 3];
      const std::uint32_t j = slot % 3;
      Corner c;
      c.slot = slot;
      c.first = t[(j + 1) % 3];
      c.second = t[(j + 2) % 3];
      const Eigen::Vector3d du = x_[c.first] - xa, dv = x_[c.second] - xa;
      c.p1 = {du.dot(e1), du.dot(e2)};
      c.p2 = {dv.dot(e1), dv.dot(e2)};
      const Eigen::Vector3d facing = du.cross(dv);
      const double along = facing.dot(n);
      c.usable = cross(c.p1, c.p2) > 0 && along > 0 &&
                 along * along > kMinFacingCosine * kMinFacingCosine * facing.squaredNorm();
      c.tol = kOnLine * (c.p1.squaredNorm() + c.p2.squaredNorm());
      c.from = pseudoAngle(c.p1);
      c.to = pseudoAngle(c.p2);
      out.push_back(c);
    }
  }

 private:
  const std::vector<Eigen::Vector3d>& x_;
  const std::vector<Eigen::Vector3f>& normals_;
  const std::vector<Triangle>& triangles_;
  const Stars& stars_;
};

// The distinct points of a star other than its centre, with their projections.
struct StarPoint {
  std::uint32_t id;
  Eigen::Vector2d p;
};

void starPoints(const std::vector<Corner>& star, std::vector<StarPoint>& out) {
  out.clear();
  auto add = [&](std::uint32_t id, const Eigen::Vector2d& p) {
    for (const StarPoint& q : out)
      if (q.id == id) return;
    out.push_back({id, p});
  };
  for (const Corner& c : star) {
    add(c.first, c.p1);
    add(c.second, c.p2);
  }
}

// Star points strictly inside the circumcircle of the corner's triangle (a at the origin),
// capped at kMaxCornerCount.
std::uint32_t pointsInCircle(const Corner& c, const std::vector<StarPoint>& points) {
  const double d = 2 * cross(c.p1, c.p2);
  const double s1 = c.p1.squaredNorm(), s2 = c.p2.squaredNorm();
  const Eigen::Vector2d centre((c.p2.y() * s1 - c.p1.y() * s2) / d,
                               (c.p1.x() * s2 - c.p2.x() * s1) / d);
  const double limit = centre.squaredNorm() * (1 - kCircleMargin);
  std::uint32_t inside = 0;
  for (const StarPoint& q : points)
    if (q.id != c.first && q.id != c.second && (q.p - centre).squaredNorm() < limit) ++inside;
  return std::min(inside, kMaxCornerCount);
}

struct Piece {
  double lo, hi;
};

// Whether t's sector (a, first, second) is the union of the sectors of better triangles at a
// whose far edges lie beyond (or on) t's far edge; `used` = pieces the cover took.
bool coveredAt(const Corner& t, const Corner* better, const Corner* betterEnd,
               std::vector<Piece>& pieces, int& used) {
  const double length = offset(t.to, t.from);
  const double tolT = t.tol;
  // A point of the cover's far edge at least as far out as t's far edge.
  auto beyondT = [&](const Eigen::Vector2d& w) { return orient(t.p1, t.p2, w) <= tolT; };
  pieces.clear();
  for (const Corner* sp = better; sp != betterEnd; ++sp) {
    const Corner& s = *sp;
    if (!s.usable) continue;
    const double s0 = offset(s.from, t.from), s1 = offset(s.to, t.from);
    if (s0 == s1) continue;
    const double tolS = s.tol;
    // t's ray through w meets s's far edge beyond t's far edge: w lies on a's side of it.
    auto insideS = [&](const Eigen::Vector2d& w) { return orient(s.p1, s.p2, w) >= -tolS; };
    if (s0 < s1) {
      if (s0 >= length) continue;
      const bool endsInside = s1 < length;
      if (beyondT(s.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({s0, endsInside ? s1 : length});
    } else {  // through t's first ray: [s0, 4) and [0, s1]
      const bool endsInside = s1 < length;
      if (s1 > 0 && insideS(t.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({0.0, endsInside ? s1 : length});
      if (s0 < length && beyondT(s.p1) && insideS(t.p2)) pieces.push_back({s0, length});
    }
  }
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

// Per-corner flags of the second pass.
constexpr std::uint8_t kCovered = 1, kCoveredByTwo = 2, kBestAtPoint = 4;

}  // namespace

FanCover fanCover(const std::vector<Eigen::Vector3d>& x,
                  const std::vector<Eigen::Vector3f>& normals,
                  const std::vector<Triangle>& triangles, const FanCoverOptions& options) {
  const std::size_t n = x.size(), count = triangles.size();
  if (normals.size() != n)
    throw InputError("fan cover: " + std::to_string(normals.size()) + " normals for " +
                     std::to_string(n) + " points");
  for (const Triangle& t : triangles)
    for (std::uint32_t c : t)
      if (c >= n)
        throw InputError("fan cover: corner " + std::to_string(c) +
                         " of a triangle is not one of " + std::to_string(n) + " points");
  FanCover result;
  if (count == 0) return result;
  const Stars stars = starsOf(n, triangles);
  const StarView view(x, normals, triangles, stars);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  constexpr std::size_t kGrain = 1024;

  // Pass 1, per point: for each triangle at it, the star points inside its circumcircle.
  std::vector<std::uint8_t> corner(3 * count, 0);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
      std::vector<Corner> star;
      std::vector<StarPoint> points;
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        view.build(std::uint32_t(a), star);
        starPoints(star, points);
        for (const Corner& c : star)
          if (cross(c.p1, c.p2) > 0) corner[c.slot] = std::uint8_t(pointsInCircle(c, points));
      }
    });
  });

  // The rank of every triangle: its points in circumcircles, then its longest edge (lengths
  // taken from the smaller to the larger index, so that two triangles over one edge see the
  // same float), as one sortable integer; ties by that edge's vertices, then the index.
  std::vector<std::uint64_t> rank(count);
  std::vector<std::uint8_t> longest(count);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 1 << 14), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        const Triangle& t = triangles[i];
        float best = -1;
        std::uint64_t bestKey = 0;
        for (std::uint8_t e = 0; e < 3; ++e) {
          const std::uint32_t lo = std::min(t[e], t[(e + 1) % 3]),
                              hi = std::max(t[e], t[(e + 1) % 3]);
          const float l2 = float((x[hi] - x[lo]).squaredNorm());
          const std::uint64_t key = (std::uint64_t(lo) << 32) | hi;
          if (l2 > best || (l2 == best && key < bestKey)) {
            best = l2;
            bestKey = key;
            longest[i] = e;
          }
        }
        std::uint32_t bits;
        std::memcpy(&bits, &best, sizeof bits);  // a positive float's bits sort as its value
        const std::uint64_t inCircles =
            std::uint64_t(corner[3 * i]) + corner[3 * i + 1] + corner[3 * i + 2];
        rank[i] = (inCircles << 32) | bits;
      }
    });
  });
  auto edgeKey = [&](std::size_t i) {
    const Triangle& t = triangles[i];
    const std::uint32_t a = t[longest[i]], b = t[(longest[i] + 1) % 3];
    return (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
  };
  auto better = [&](std::size_t i, std::size_t j) {
    if (rank[i] != rank[j]) return rank[i] < rank[j];
    const std::uint64_t ki = edgeKey(i), kj = edgeKey(j);
    if (ki != kj) return ki < kj;
    return i < j;
  };

  // Pass 2, per point: which triangles at it are covered there by better ones, and its best.
  std::fill(corner.begin(), corner.end(), 0);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
      std::vector<Corner> star;
      std::vector<Piece> pieces;
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        view.build(std::uint32_t(a), star);
        if (star.empty()) continue;
        // Best first: a triangle's possible covers are the ones before it.
        std::sort(star.begin(), star.end(),
                  [&](const Corner& p, const Corner& q) { return better(p.slot / 3, q.slot / 3); });
        corner[star[0].slot] |= kBestAtPoint;
        for (std::size_t i = 1; i < star.size(); ++i) {
          const Corner& c = star[i];
          if (!c.usable) continue;
          int used = 0;
          if (coveredAt(c, star.data(), star.data() + i, pieces, used))
            corner[c.slot] |= std::uint8_t(kCovered | (used == 2 ? kCoveredByTwo : 0));
        }
      }
    });
  });

  auto kept = [&](std::size_t i) {
    const std::uint8_t f = corner[3 * i] | corner[3 * i + 1] | corner[3 * i + 2];
    return (f & kBestAtPoint) || !(f & kCovered);
  };
  std::size_t keptCount = 0;
  for (std::size_t i = 0; i < count; ++i) keptCount += kept(i);
  result.triangles.reserve(keptCount);
  for (std::size_t i = 0; i < count; ++i) {
    if (kept(i)) {
      result.triangles.push_back(triangles[i]);
      continue;
    }
    const std::uint8_t f = corner[3 * i] | corner[3 * i + 1] | corner[3 * i + 2];
    ++result.dropped;
    if (f & kCoveredByTwo) ++result.droppedByTwo;
    const Triangle& t = triangles[i];
    double l[3];
    for (int e = 0; e < 3; ++e) l[e] = (x[t[(e + 1) % 3]] - x[t[e]]).norm();
    std::sort(l, l + 3);
    const double twiceArea = (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
    if (twiceArea < kSliverSine * l[1] * l[2]) ++result.droppedSlivers;
  }
  return result;
}

}  // namespace pf::pointcloud
