#pragma once
// What fanCover (fan_cover.h) and selectFanTriangles (fan_selection.h) share: the triangles at
// every point (its star), projected into the point's tangent plane, and the order "better" of
// the triangles by a local Delaunay criterion. Internal to those two .cpp files.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

namespace pf::pointcloud::fan_stars {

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

inline double cross(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

// A monotonic stand-in for the angle of a direction, in [0, 4) for a full turn (2 = pi);
// cheaper than atan2 and exactly the same for the same vector, so that sectors that share a
// ray share its value.
inline double pseudoAngle(const Eigen::Vector2d& p) {
  const double s = std::abs(p.x()) + std::abs(p.y());
  if (s == 0) return 0;
  const double c = p.x() / s;
  return p.y() >= 0 ? 1 - c : 3 + c;
}

// Throws InputError, naming `what`, unless there is one normal per point, every corner is one of
// the points, and the stars can index the triangles' 3 count corners with 32 bits.
inline void checkFanInput(const std::string& what, std::size_t n,
                          const std::vector<Eigen::Vector3f>& normals,
                          const std::vector<Triangle>& triangles) {
  if (normals.size() != n)
    throw InputError(what + ": " + std::to_string(normals.size()) + " normals for " +
                     std::to_string(n) + " points");
  for (const Triangle& t : triangles)
    for (std::uint32_t c : t)
      if (c >= n)
        throw InputError(what + ": corner " + std::to_string(c) + " of a triangle is not one of " +
                         std::to_string(n) + " points");
  if (3 * std::uint64_t(triangles.size()) > std::numeric_limits<std::uint32_t>::max())
    throw InputError(what + ": " + std::to_string(triangles.size()) +
                     " triangles, more than one process indexes (at most " +
                     std::to_string(std::numeric_limits<std::uint32_t>::max() / 3) + ")");
}

// The triangles at each point: slot 3 t + j for the corner j of triangle t.
struct Stars {
  std::vector<std::uint32_t> offsets;  // n + 1
  std::vector<std::uint32_t> slots;
};

inline Stars starsOf(std::size_t n, const std::vector<Triangle>& triangles) {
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

// A point of a star other than its centre a, projected along a's normal with a at the origin.
// Each is projected once however many of the star's triangles it is a corner of (the same
// arithmetic as per triangle, so the same doubles).
struct StarPoint {
  std::uint32_t id;
  Eigen::Vector3d d;      // x[id] - x[a]
  Eigen::Vector2d p;      // d in a's tangent frame
  double squared = 0;     // |p|^2 (the second pass)
  double angle = 0;       // pseudoAngle(p) (the second pass)
  std::uint32_t arc = 0;  // the arc counter-clockwise after p's direction (numberArcs)
};

constexpr std::uint32_t kNoPoint = ~std::uint32_t(0);

// The star of one point: its distinct points, and per triangle at it the slot and the local
// indices of the triangle's other two corners (in the triangle's order). `local` maps a point
// index to its place in `points` (kNoPoint elsewhere), n entries per thread, reset after use.
class Star {
 public:
  Star(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3f>& normals,
       const std::vector<Triangle>& triangles, const Stars& stars)
      : x_(x),
        normals_(normals),
        triangles_(triangles),
        stars_(stars),
        local_(x.size(), kNoPoint) {}

  // Gathers the star of a; `full` also fills the squared norms and pseudo-angles.
  void build(std::uint32_t a, bool full) {
    for (const StarPoint& q : points) local_[q.id] = kNoPoint;
    points.clear();
    px.clear();
    py.clear();
    corners.clear();
    n_ = normals_[a].cast<double>().normalized();
    e1_ = (std::abs(n_.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
              .cross(n_)
              .normalized();
    e2_ = n_.cross(e1_);
    a_ = a;
    for (std::uint32_t i = stars_.offsets[a]; i < stars_.offsets[a + 1]; ++i) {
      const std::uint32_t slot = stars_.slots[i];
      const Triangle& t = triangles_[slot / 3];
      const std::uint32_t j = slot % 3;
      const std::uint32_t first = local(t[(j + 1) % 3], full);
      corners.push_back({slot, first, local(t[(j + 2) % 3], full)});
    }
  }

  const Eigen::Vector3d& normal() const { return n_; }

  std::vector<StarPoint> points;
  std::vector<double> px, py;  // the points' p, apart (pointsInCircle reads two at a time)
  struct Slot {
    std::uint32_t slot, first, second;  // first and second: into points
  };
  std::vector<Slot> corners;

 private:
  std::uint32_t local(std::uint32_t id, bool full) {
    if (local_[id] != kNoPoint) return local_[id];
    StarPoint q;
    q.id = id;
    q.d = x_[id] - x_[a_];
    q.p = {q.d.dot(e1_), q.d.dot(e2_)};
    if (full) {
      q.squared = q.p.squaredNorm();
      q.angle = pseudoAngle(q.p);
    }
    local_[id] = std::uint32_t(points.size());
    points.push_back(q);
    px.push_back(q.p.x());
    py.push_back(q.p.y());
    return local_[id];
  }

  const std::vector<Eigen::Vector3d>& x_;
  const std::vector<Eigen::Vector3f>& normals_;
  const std::vector<Triangle>& triangles_;
  const Stars& stars_;
  std::vector<std::uint32_t> local_;
  Eigen::Vector3d n_, e1_, e2_;
  std::uint32_t a_ = 0;
};

// Star points strictly inside the circumcircle of the triangle (a, p1, p2), a at the origin,
// other than p1 and p2 (local indices i1, i2), capped at kMaxCornerCount. All are tested and
// p1's and p2's own results taken back out, which keeps the loop free of branches.
inline std::uint32_t pointsInCircle(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                                    std::uint32_t i1, std::uint32_t i2,
                                    const std::vector<double>& px, const std::vector<double>& py) {
  const double d = 2 * cross(p1, p2);
  const double s1 = p1.squaredNorm(), s2 = p2.squaredNorm();
  const Eigen::Vector2d centre((p2.y() * s1 - p1.y() * s2) / d, (p1.x() * s2 - p2.x() * s1) / d);
  const double limit = centre.squaredNorm() * (1 - kCircleMargin);
  const double cx = centre.x(), cy = centre.y();
  // (q - centre).squaredNorm() < limit, written out.
  auto inside = [&](double qx, double qy) {
    const double dx = qx - cx, dy = qy - cy;
    return dx * dx + dy * dy < limit;
  };
  std::uint32_t count = 0;
  std::size_t k = 0;
#ifdef __SSE2__
  // Two points at a time, the same operations per point (no fused multiply-add).
  const __m128d vx = _mm_set1_pd(cx), vy = _mm_set1_pd(cy), vlimit = _mm_set1_pd(limit);
  __m128i inCount = _mm_setzero_si128();
  for (; k + 2 <= px.size(); k += 2) {
    const __m128d dx = _mm_sub_pd(_mm_loadu_pd(&px[k]), vx);
    const __m128d dy = _mm_sub_pd(_mm_loadu_pd(&py[k]), vy);
    const __m128d d2 = _mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy));
    inCount = _mm_sub_epi64(inCount, _mm_castpd_si128(_mm_cmplt_pd(d2, vlimit)));  // -1 each
  }
  std::uint64_t lanes[2];
  _mm_storeu_si128(reinterpret_cast<__m128i*>(lanes), inCount);
  count = std::uint32_t(lanes[0] + lanes[1]);
#endif
  for (; k < px.size(); ++k) count += inside(px[k], py[k]);
  // p1 and p2 lie on the circle, far outside the margin: these are 0 but for a wild centre
  // (and the same test either way, there being no fused multiply-add in the build).
  const std::uint32_t own = inside(px[i1], py[i1]) + inside(px[i2], py[i2]);
  count = count > own ? count - own : 0;
  return std::min(count, kMaxCornerCount);
}

// What the order "better" reads of a triangle: the float bits of its longest edge's squared
// length, which edge that is, and per corner the star points inside its circumcircle.
struct RankParts {
  std::uint32_t longestBits;
  std::uint8_t longest;
  std::uint8_t inCircle[3];
};

// The parts of the order "better" of every triangle, from one pass over the stars, in
// parallel: at each corner the star points strictly inside the triangle's circumcircle (in that
// corner's tangent plane), and at its first corner its longest edge (lengths taken from the
// smaller to the larger index, so that two triangles over one edge see the same float).
// `atCorner(star, corner, position)` is called for every triangle at every point, after the star
// is built (with squared norms and pseudo-angles when `full`), on the thread that built it;
// `position` is the corner's index into stars.slots.
template <class AtCorner>
std::vector<RankParts> rankParts(const std::vector<Eigen::Vector3d>& x,
                                 const std::vector<Triangle>& triangles, const Stars& stars,
                                 tbb::enumerable_thread_specific<Star>& starOfThread,
                                 tbb::task_arena& arena, bool full, AtCorner&& atCorner) {
  constexpr std::size_t kGrain = 1024;
  const std::size_t n = x.size();
  std::vector<RankParts> parts(triangles.size());
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
      Star& star = starOfThread.local();
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        star.build(std::uint32_t(a), full);
        for (std::size_t k = 0; k < star.corners.size(); ++k) {
          const Star::Slot& c = star.corners[k];
          atCorner(star, c, stars.offsets[a] + k);
          const std::uint32_t slot = c.slot;
          RankParts& r = parts[slot / 3];
          const Eigen::Vector2d& p1 = star.points[c.first].p;
          const Eigen::Vector2d& p2 = star.points[c.second].p;
          r.inCircle[slot % 3] =
              cross(p1, p2) > 0
                  ? std::uint8_t(pointsInCircle(p1, p2, c.first, c.second, star.px, star.py))
                  : 0;
          if (slot % 3 != 0) continue;
          const Triangle& t = triangles[slot / 3];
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
              r.longest = e;
            }
          }
          std::memcpy(&r.longestBits, &best, sizeof best);  // positive: sorts as its value
        }
      }
    });
  });
  return parts;
}

}  // namespace pf::pointcloud::fan_stars
