// Tests of pointcloud/fan_cover.h: the fan triangles (Linsen 2001, Section 3) without those
// whose area better fan triangles cover.

#include "pointcloud/fan_cover.h"

#include "pointcloud/fans.h"
#include "pointcloud/io.h"
#include "pointcloud/normals.h"
#include "pointcloud/triangle_distance.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <initializer_list>
#include <iostream>
#include <set>
#include <string>

namespace pf::pointcloud {
namespace {

using Key = test::TriangleKey;

using test::sortedKey;

std::set<std::uint32_t> usedPoints(const std::vector<Triangle>& triangles) {
  std::set<std::uint32_t> used;
  for (const Triangle& t : triangles) used.insert(t.begin(), t.end());
  return used;
}

std::vector<Eigen::Vector3f> upNormals(std::size_t n) {
  return std::vector<Eigen::Vector3f>(n, Eigen::Vector3f::UnitZ());
}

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

// The fans of a random sampling, in the caller's order.
struct Fans {
  NormalResult normals;
  FanTriangles all;
};

Fans fansOf(const PointCloud& c) {
  Fans f{computeOrientedNormals(c), {}};
  f.all = fanTriangles(f.normals.neighbourhoods, c.positions);
  return f;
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

// A closed triangulation of n points has 2 n - 4 triangles (Euler); the paper's fans have
// about 5 n at the default k = 8. The issue asks for at most 3 n, with no more boundary points
// (a property of the rings, which the cover does not change). Met on evenly sampled surfaces;
// on CAD and coarse meshes sampled unevenly (cow.off, cheese.off: long slivers, most points on
// a boundary) fans overlap in ways no better triangle at one corner covers, and more stay.
constexpr double kMaxTrianglesPerPoint = 3.0;

void expectCoverOf(const PointCloud& cloud, const std::string& name, bool atMostThreeN) {
  FanOptions coverOptions;
  coverOptions.cover = true;
  const FanResult paper = computeFans(cloud), near = computeFans(cloud, coverOptions);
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
