// Tests of pointcloud/fan_cover.h: the fan triangles (Linsen 2001, Section 3) without those
// whose area better fan triangles cover.

#include "pointcloud/fan_cover.h"

#include "pointcloud/fans.h"
#include "pointcloud/io.h"
#include "pointcloud/normals.h"
#include "pointcloud/triangle_distance.h"

#include "tests/support/fan_support.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <initializer_list>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>

namespace pf::pointcloud {
namespace {

using Key = test::TriangleKey;

using test::Fans;
using test::fansOf;
using test::sortedKey;
using test::upNormals;
using test::usedPoints;

// A rhombus whose short diagonal b-d is the Delaunay one: the four fan triangles of both
// diagonals, counter-clockwise about +z.
TEST(FanCover, OfAQuadWithBothDiagonalsTheDelaunayPairIsKept) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, -0.3, 0}, {2, 0, 0}, {1, 0.3, 0}};
  const std::vector<Triangle> all{{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {1, 2, 3}};
  const FanCover c = fanCover(x, upNormals(4), all);
  const std::vector<Triangle> delaunay{{0, 1, 3}, {1, 2, 3}};
  EXPECT_EQ(c.triangles, delaunay);
  EXPECT_EQ(c.dropped, 2u);
  EXPECT_EQ(c.droppedByTwo, 2u) << "each dropped one lies over the kept pair's diagonal";
  // The mirror image, long diagonal now b-d: the other pair.
  const std::vector<Eigen::Vector3d> y{{0, 0, 0}, {0.3, -1, 0}, {0.6, 0, 0}, {0.3, 1, 0}};
  const std::vector<Triangle> shortAc{{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(fanCover(y, upNormals(4), all).triangles, shortAc);
}

// A square's four points are concyclic: either pair is a Delaunay triangulation, and one pair,
// never three triangles, is kept.
TEST(FanCover, OfASquareWithBothDiagonalsOnePairIsKept) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const std::vector<Triangle> all{{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {1, 2, 3}};
  const FanCover c = fanCover(x, upNormals(4), all);
  ASSERT_EQ(c.triangles.size(), 2u);
  const std::set<Key> kept{sortedKey(c.triangles[0]), sortedKey(c.triangles[1])};
  EXPECT_TRUE(kept == (std::set<Key>{{0, 1, 2}, {0, 2, 3}}) ||
              kept == (std::set<Key>{{0, 1, 3}, {1, 2, 3}}));
}

// Triangles that only overlap (neither inside the union of the others) all stay, and so does a
// triangle whose neighbours do not reach across its far edge.
TEST(FanCover, PartialOverlapsAreKept) {
  // Two triangles over the edge 0-1 on the same side, each sticking out of the other.
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {0.2, 1, 0}, {0.8, 1, 0}};
  const std::vector<Triangle> t{{0, 1, 2}, {0, 1, 3}};
  EXPECT_EQ(fanCover(x, upNormals(4), t).triangles, t);
  // A big triangle over a fan of two small ones that stop short of its far edge.
  const std::vector<Eigen::Vector3d> y{{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0.5, 0.5, 0}};
  const std::vector<Triangle> u{{0, 1, 3}, {0, 3, 2}, {0, 1, 2}};
  EXPECT_EQ(fanCover(y, upNormals(4), u).triangles, u);
}

// A triangle facing away from its corners' normals (a fold) neither covers nor is covered.
TEST(FanCover, FoldsAreNeitherCoversNorCovered) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, -0.3, 0}, {2, 0, 0}, {1, 0.3, 0}};
  const std::vector<Triangle> all{{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {1, 2, 3}};
  const std::vector<Eigen::Vector3f> down(4, -Eigen::Vector3f::UnitZ());
  EXPECT_EQ(fanCover(x, down, all).triangles, all);
}

TEST(FanCover, DegenerateAndBadInputs) {
  EXPECT_TRUE(fanCover({}, {}, {}).triangles.empty());
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<Triangle> one{{0, 1, 2}};
  EXPECT_EQ(fanCover(x, upNormals(3), one).triangles, one) << "a point's best triangle stays";
  // Collinear corners: no sector, no cover either way.
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_EQ(fanCover(line, upNormals(3), one).triangles, one);
  EXPECT_THROW(fanCover(x, upNormals(2), one), InputError);
  EXPECT_THROW(fanCover(x, upNormals(3), {{0, 1, 3}}), InputError);
}

// Oracle for "no gap opens": points spread over every dropped triangle (centroid, edge
// midpoints, near each corner) lie on a kept triangle of its corners' 2-ring. A sample in a
// real gap is a sizeable part of an edge away from any kept triangle; the tolerance allows
// for the chord height between neighbouring triangles on a curved surface, e / (8 rho) of an
// edge e at curvature radius rho: up to 0.057 of an edge was measured on the torus's tube
// (rho = 0.4, the longest edges of a random sample).
constexpr double kCoveredWithin = 0.1;  // of the dropped triangle's longest edge

void expectDroppedAreaCovered(const std::vector<Eigen::Vector3d>& x,
                              const std::vector<Triangle>& all, const std::vector<Triangle>& kept,
                              const std::string& name) {
  std::vector<std::vector<std::uint32_t>> at(x.size());
  for (std::uint32_t i = 0; i < kept.size(); ++i)
    for (std::uint32_t c : kept[i]) at[c].push_back(i);
  const std::set<Triangle> keptSet(kept.begin(), kept.end());
  std::size_t uncovered = 0, dropped = 0;
  for (const Triangle& t : all) {
    if (keptSet.count(t)) continue;
    ++dropped;
    std::set<std::uint32_t> near(t.begin(), t.end());
    for (std::uint32_t c : t)
      for (std::uint32_t i : at[c]) near.insert(kept[i].begin(), kept[i].end());
    std::set<std::uint32_t> candidates;
    for (std::uint32_t p : near) candidates.insert(at[p].begin(), at[p].end());
    const Eigen::Vector3d &a = x[t[0]], &b = x[t[1]], &c = x[t[2]];
    const double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const std::array<Eigen::Vector3d, 7> samples{(a + b + c) / 3,
                                                 (a + b) / 2,
                                                 (b + c) / 2,
                                                 (c + a) / 2,
                                                 0.8 * a + 0.1 * (b + c),
                                                 0.8 * b + 0.1 * (c + a),
                                                 0.8 * c + 0.1 * (a + b)};
    for (const Eigen::Vector3d& s : samples) {
      double d = HUGE_VAL;
      for (std::uint32_t i : candidates)
        d = std::min(d, pointTriangleDistance(s, x[kept[i][0]], x[kept[i][1]], x[kept[i][2]]));
      if (d > kCoveredWithin * edge) {
        ++uncovered;
        std::cout << name << ": a sample " << d / edge << " edges from the kept triangles\n";
      }
    }
  }
  EXPECT_GT(dropped, 0u) << name;
  EXPECT_EQ(uncovered, 0u) << name << ": samples of " << dropped << " dropped triangles";
}

TEST(FanCover, DroppedTrianglesLieOnKeptOnesAndEveryPointKeepsOne) {
  for (const auto& [name, cloud] :
       {std::pair<std::string, PointCloud>{"torus", test::torus(5000, 1.0, 0.4, 3)},
        {"sphere", test::sphere(5000, 1.0, Eigen::Vector3d::Zero(), 4)},
        {"fibonacci", test::fibonacciSphere(4000)}}) {
    const Fans f = fansOf(cloud);
    const FanCover cover = fanCover(cloud.positions, f.normals.normals, f.all.triangles);
    EXPECT_EQ(cover.triangles.size() + cover.dropped, f.all.triangles.size()) << name;
    EXPECT_LE(cover.droppedByTwo, cover.dropped) << name;
    std::size_t j = 0;
    for (const Triangle& t : f.all.triangles)
      if (j < cover.triangles.size() && cover.triangles[j] == t) ++j;
    EXPECT_EQ(j, cover.triangles.size()) << name << ": kept ones are a subsequence of the input";
    EXPECT_EQ(usedPoints(cover.triangles), usedPoints(f.all.triangles)) << name;
    expectDroppedAreaCovered(cloud.positions, f.all.triangles, cover.triangles, name);
  }
}

TEST(FanCover, ResultDoesNotDependOnThreads) {
  const PointCloud c = test::sphere(8000, 1.0, Eigen::Vector3d::Zero(), 4);
  const Fans f = fansOf(c);
  FanCoverOptions one, two;
  one.threads = 1;
  two.threads = 2;
  EXPECT_EQ(fanCover(c.positions, f.normals.normals, f.all.triangles, one).triangles,
            fanCover(c.positions, f.normals.normals, f.all.triangles, two).triangles);
}

// The definition in fan_cover.h computed plainly, as the first implementation did (every
// better usable triangle at a corner tried as a cover, no arcs, no skipping of triangles
// already decided): the oracle of the fast path.
namespace plain {

double cross(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}
double orient(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
  return cross(q - p, r - p);
}
double pseudoAngle(const Eigen::Vector2d& p) {
  const double s = std::abs(p.x()) + std::abs(p.y());
  if (s == 0) return 0;
  const double c = p.x() / s;
  return p.y() >= 0 ? 1 - c : 3 + c;
}
double offset(double angle, double base) {
  const double d = angle - base;
  return d < 0 ? d + 4 : d;
}

struct Corner {
  std::uint32_t triangle, first, second;
  Eigen::Vector2d p1, p2;
  double from, to, tol;
  bool usable;
};

// The triangles at a, projected along a's normal (the constants are fan_cover.cpp's).
std::vector<Corner> star(std::uint32_t a, const std::vector<Eigen::Vector3d>& x,
                         const std::vector<Eigen::Vector3f>& normals,
                         const std::vector<Triangle>& triangles) {
  const Eigen::Vector3d n = normals[a].cast<double>().normalized();
  const Eigen::Vector3d e1 =
      (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
          .cross(n)
          .normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  std::vector<Corner> out;
  for (std::uint32_t t = 0; t < triangles.size(); ++t)
    for (int j = 0; j < 3; ++j) {
      if (triangles[t][j] != a) continue;
      Corner c;
      c.triangle = t;
      c.first = triangles[t][(j + 1) % 3];
      c.second = triangles[t][(j + 2) % 3];
      const Eigen::Vector3d du = x[c.first] - x[a], dv = x[c.second] - x[a];
      c.p1 = {du.dot(e1), du.dot(e2)};
      c.p2 = {dv.dot(e1), dv.dot(e2)};
      const Eigen::Vector3d facing = du.cross(dv);
      const double along = facing.dot(n);
      c.usable = cross(c.p1, c.p2) > 0 && along > 0 && along * along > 0.25 * facing.squaredNorm();
      c.tol = 1e-9 * (c.p1.squaredNorm() + c.p2.squaredNorm());
      c.from = pseudoAngle(c.p1);
      c.to = pseudoAngle(c.p2);
      out.push_back(c);
    }
  return out;
}

bool coveredAt(const Corner& t, const std::vector<Corner>& better, int& used) {
  const double length = offset(t.to, t.from);
  auto beyondT = [&](const Eigen::Vector2d& w) { return orient(t.p1, t.p2, w) <= t.tol; };
  std::vector<std::pair<double, double>> pieces;
  for (const Corner& s : better) {
    if (!s.usable) continue;
    const double s0 = offset(s.from, t.from), s1 = offset(s.to, t.from);
    if (s0 == s1) continue;
    auto insideS = [&](const Eigen::Vector2d& w) { return orient(s.p1, s.p2, w) >= -s.tol; };
    const bool endsInside = s1 < length;
    if (s0 < s1) {
      if (s0 >= length) continue;
      if (beyondT(s.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({s0, endsInside ? s1 : length});
    } else {
      if (s1 > 0 && insideS(t.p1) && (endsInside ? beyondT(s.p2) : insideS(t.p2)))
        pieces.push_back({0.0, endsInside ? s1 : length});
      if (s0 < length && beyondT(s.p1) && insideS(t.p2)) pieces.push_back({s0, length});
    }
  }
  std::stable_sort(pieces.begin(), pieces.end(),
                   [](const auto& p, const auto& q) { return p.first < q.first; });
  double reach = 0;
  used = 0;
  for (const auto& [lo, hi] : pieces) {
    if (lo > reach) return false;
    if (hi > reach) {
      reach = hi;
      ++used;
      if (reach >= length) return true;
    }
  }
  return false;
}

FanCover fanCover(const std::vector<Eigen::Vector3d>& x,
                  const std::vector<Eigen::Vector3f>& normals,
                  const std::vector<Triangle>& triangles) {
  const std::size_t count = triangles.size();
  std::vector<std::vector<Corner>> stars(x.size());
  for (std::uint32_t a = 0; a < x.size(); ++a) stars[a] = star(a, x, normals, triangles);
  // Star points inside each corner's circumcircle (1 % margin, at most 63), summed per triangle.
  std::vector<std::uint64_t> circles(count, 0);
  for (const auto& s : stars)
    for (const Corner& c : s) {
      if (cross(c.p1, c.p2) <= 0) continue;
      const double d = 2 * cross(c.p1, c.p2);
      const double s1 = c.p1.squaredNorm(), s2 = c.p2.squaredNorm();
      const Eigen::Vector2d centre((c.p2.y() * s1 - c.p1.y() * s2) / d,
                                   (c.p1.x() * s2 - c.p2.x() * s1) / d);
      std::map<std::uint32_t, Eigen::Vector2d> points;
      for (const Corner& q : s) points.emplace(q.first, q.p1), points.emplace(q.second, q.p2);
      std::uint64_t inside = 0;
      for (const auto& [id, p] : points)
        if (id != c.first && id != c.second &&
            (p - centre).squaredNorm() < centre.squaredNorm() * (1 - (1.0 - 0.99 * 0.99)))
          ++inside;
      circles[c.triangle] += std::min<std::uint64_t>(inside, 63);
    }
  // Better: fewer points in circumcircles, shorter longest edge (float, smaller index first),
  // that edge's vertices, the index.
  using Key = std::tuple<std::uint64_t, float, std::uint64_t, std::uint32_t>;
  std::vector<Key> key(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    const Triangle& t = triangles[i];
    float best = -1;
    std::uint64_t edge = 0;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t lo = std::min(t[e], t[(e + 1) % 3]), hi = std::max(t[e], t[(e + 1) % 3]);
      const float l2 = float((x[hi] - x[lo]).squaredNorm());
      const std::uint64_t k = (std::uint64_t(lo) << 32) | hi;
      if (l2 > best || (l2 == best && k < edge)) best = l2, edge = k;
    }
    key[i] = {circles[i], best, edge, i};
  }
  std::vector<bool> best(count, false), covered(count, false), byTwo(count, false);
  for (auto& s : stars) {
    if (s.empty()) continue;
    std::sort(s.begin(), s.end(),
              [&](const Corner& p, const Corner& q) { return key[p.triangle] < key[q.triangle]; });
    best[s[0].triangle] = true;
    for (std::size_t i = 1; i < s.size(); ++i) {
      int used = 0;
      if (s[i].usable && coveredAt(s[i], std::vector<Corner>(s.begin(), s.begin() + i), used)) {
        covered[s[i].triangle] = true;
        if (used == 2) byTwo[s[i].triangle] = true;
      }
    }
  }
  FanCover result;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (best[i] || !covered[i]) {
      result.triangles.push_back(triangles[i]);
      continue;
    }
    ++result.dropped;
    result.droppedByTwo += byTwo[i];
  }
  return result;
}

}  // namespace plain

// The fast path (arcs that rule covers out, only triangles that share an arc tried, triangles
// already decided not tried again) against the plain definition: the same triangles and the
// same counts, on random samplings, on a grid (star points in exactly the same directions),
// on that grid moved by 1e-13 of its spacing (directions a rounding apart), and on CGAL meshes
// whose vertices lie on lines and circles (prim.off: a sector overlapping another by 1.6e-14
// of a turn fills a gap there, which a first version of the arcs missed).
TEST(FanCover, EqualsThePlainDefinition) {
  std::vector<std::pair<std::string, PointCloud>> clouds{
      {"torus", test::torus(1500, 1.0, 0.4, 5)},
      {"sphere", test::sphere(1500, 1.0, Eigen::Vector3d::Zero(), 6)},
      {"grid", test::planeGrid(20, 20)}};
  PointCloud jittered = test::planeGrid(20, 20);
  std::mt19937 random(7);
  std::uniform_real_distribution<double> tiny(-1e-13, 1e-13);
  for (auto& p : jittered.positions) p += Eigen::Vector3d(tiny(random), tiny(random), 0);
  clouds.emplace_back("jittered grid", jittered);
  for (const char* name : {"prim.off", "torus_quad.off", "mask_cone.off"}) {
    if (const auto path = test::defaultData(std::string("meshes/") + name))
      clouds.emplace_back(name, readMesh(*path).vertices);
    else
      std::cout << "[ SKIPPED  ] " << name << " not in the default data\n";
  }
  for (const auto& [name, cloud] : clouds) {
    const Fans f = fansOf(cloud);
    const FanCover fast = fanCover(cloud.positions, f.normals.normals, f.all.triangles);
    const FanCover oracle = plain::fanCover(cloud.positions, f.normals.normals, f.all.triangles);
    EXPECT_GT(oracle.dropped, 0u) << name;
    EXPECT_EQ(fast.triangles, oracle.triangles) << name;
    EXPECT_EQ(fast.dropped, oracle.dropped) << name;
    EXPECT_EQ(fast.droppedByTwo, oracle.droppedByTwo) << name;
  }
}

// A closed triangulation of n points has 2 n - 4 triangles (Euler); the paper's fans have
// about 5 n at the default k = 8. The issue asks for at most 3 n, with no more boundary points
// (a property of the rings, which the cover does not change). Met on evenly sampled surfaces;
// on CAD and coarse meshes sampled unevenly (cow.off, cheese.off: long slivers, most points on
// a boundary) fans overlap in ways no better triangle at one corner covers, and more stay.
constexpr double kMaxTrianglesPerPoint = 3.0;

void expectCoverOf(const PointCloud& cloud, const std::string& name, bool atMostThreeN) {
  FanOptions coverOptions, paperOptions;
  coverOptions.triangles = FanTriangleSet::kCovered;
  paperOptions.triangles = FanTriangleSet::kAll;
  const FanResult paper = computeFans(cloud, paperOptions), near = computeFans(cloud, coverOptions);
  const double n = double(cloud.size());
  if (atMostThreeN) {
    EXPECT_LE(double(near.mesh.faces.size()), kMaxTrianglesPerPoint * n) << name;
  }
  EXPECT_LT(near.mesh.faces.size(), paper.mesh.faces.size()) << name;
  EXPECT_EQ(near.trianglesBeforeCover, paper.mesh.faces.size()) << name;
  EXPECT_EQ(paper.trianglesBeforeCover, paper.mesh.faces.size()) << name;
  EXPECT_EQ(near.boundaryPoints, paper.boundaryPoints) << name;
  EXPECT_EQ(near.trianglesBeforeDedup, paper.trianglesBeforeDedup) << name;
  EXPECT_EQ(near.mesh.vertices.normals, paper.mesh.vertices.normals) << name;
  EXPECT_EQ(usedPoints(near.mesh.faces), usedPoints(paper.mesh.faces)) << name;
  const std::set<Triangle> all(paper.mesh.faces.begin(), paper.mesh.faces.end());
  for (const Triangle& t : near.mesh.faces) ASSERT_TRUE(all.count(t)) << name;
}

void forEachCgalMesh(std::initializer_list<const char*> names, bool atMostThreeN) {
  for (const char* name : names) {
    const auto path = test::defaultData(std::string("meshes/") + name);
    if (!path) {
      std::cout << "[ SKIPPED  ] " << name << " not in the default data\n";
      continue;
    }
    expectCoverOf(readMesh(*path).vertices, name, atMostThreeN);
  }
}

TEST(FanCover, AtMostThreeTrianglesPerPointOnEvenlySampledCgalMeshes) {
  forEachCgalMesh({"bunny00.off", "larger_sphere.off", "fandisk.off", "armadillo.off",
                   "refined_elephant.off", "mushroom.off"},
                  true);
}

TEST(FanCover, FewerTrianglesOnUnevenlySampledCgalMeshes) {
  forEachCgalMesh({"elephant.off", "cow.off", "ChineseDragon-10kv.off", "cheese.off"}, false);
}

TEST(FanCover, AtMostThreeTrianglesPerPointOnAStanfordScan) {
  PF_REQUIRE_DATA(path, test::sharedData("stanford-bunny/data/bun000.ply"));
  expectCoverOf(readPointCloud(path), "bun000.ply", true);
}

}  // namespace
}  // namespace pf::pointcloud
