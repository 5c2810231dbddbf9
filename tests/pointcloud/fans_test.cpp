// Tests of pointcloud/fans.h: triangle fans over the neighbourhood rings, duplicates removed
// (Linsen 2001, Section 3).

#include "pointcloud/fans.h"

#include "pointcloud/io.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

namespace pf::pointcloud {
namespace {

using Key = test::TriangleKey;

using test::sortedKey;

// Oracle: every fan triangle of every point, as a set of sorted keys, and the total count.
std::pair<std::set<Key>, std::size_t> allFanTriangles(const Neighbourhoods& nb) {
  std::set<Key> keys;
  std::size_t total = 0;
  for (std::size_t p = 0; p < nb.size(); ++p) {
    const auto ring = nb.ring(p);
    const std::size_t m = ring.size();
    if (m < 2) continue;
    const std::size_t count = nb.isBoundary(p) ? m - 1 : m;
    for (std::size_t j = 0; j < count; ++j) {
      keys.insert(sortedKey({std::uint32_t(p), ring[j], ring[(j + 1) % m]}));
      ++total;
    }
  }
  return {keys, total};
}

TEST(Fans, DeduplicationIsExactAgainstASetOfSortedTriangles) {
  const PointCloud c = test::torus(5000, 1.0, 0.4, 3);
  for (int k : {4, 6, 8}) {
    NormalOptions o;
    o.neighbourhood.k = k;
    const NormalResult r = computeOrientedNormals(c, o);
    const FanTriangles fans = fanTriangles(r.neighbourhoods);
    const auto [keys, total] = allFanTriangles(r.neighbourhoods);
    EXPECT_EQ(fans.beforeDedup, total);
    ASSERT_EQ(fans.triangles.size(), keys.size()) << "k " << k;
    std::set<Key> got;
    for (const Triangle& t : fans.triangles) got.insert(sortedKey(t));
    EXPECT_EQ(got, keys) << "each distinct triangle exactly once";
  }
}

TEST(Fans, ResultDoesNotDependOnThreads) {
  const PointCloud c = test::sphere(8000, 1.0, Eigen::Vector3d::Zero(), 4);
  const Neighbourhoods nb = computeNeighbourhoods(c.positions);
  EXPECT_EQ(fanTriangles(nb, 1).triangles, fanTriangles(nb, 2).triangles);
}

// Section 3 of the paper: about 2.5 n triangles for k = 6 on a closed scan, where 2 n would
// be a manifold triangulation (the fans of neighbouring points overlap where their rings
// disagree). The issue asks for 1.8 n to 3.2 n on a closed surface. How often rings agree
// depends on the sampling: a near-hexagonal one (the Fibonacci sphere) gives close to 2 n, the
// scanned bunny close to 3 n, so "about 2.5 n" is taken as 2.5 n +- 0.5 n. Uniform random
// samples (Poisson, with many small and large gaps) agree far less often and are not covered
// by this figure: they give about 4.7 n at k = 6 (see the report of bench/fans).
constexpr double kLowRatio = 1.8, kHighRatio = 3.2;
constexpr double kPaperRatio = 2.5, kPaperRatioTolerance = 0.5;

TEST(Fans, TriangleCountOnAClosedSurface) {
  const PointCloud c = test::fibonacciSphere(20000);
  for (int k = 4; k <= 6; ++k) {
    FanOptions o;
    o.normals.neighbourhood.k = k;
    o.triangles = FanTriangleSet::kAll;  // the paper's fans
    const FanResult r = computeFans(c, o);
    const double ratio = double(r.mesh.faces.size()) / double(c.size());
    EXPECT_GE(ratio, kLowRatio) << "k " << k;
    EXPECT_LE(ratio, kHighRatio) << "k " << k;
    if (k == 6) {
      EXPECT_NEAR(ratio, kPaperRatio, kPaperRatioTolerance);
    }
    EXPECT_EQ(r.boundaryPoints, 0u) << "a closed, evenly sampled surface has no boundary";
    EXPECT_LE(r.mesh.faces.size(), r.trianglesBeforeDedup);
  }
}

TEST(Fans, RandomSamplesKeepAtMostEveryFanTriangle) {
  const PointCloud c = test::sphere(20000, 1.0, Eigen::Vector3d::Zero(), 9);
  FanOptions all;
  all.triangles = FanTriangleSet::kAll;  // the paper's fans
  const FanResult r = computeFans(c, all);
  EXPECT_LT(r.mesh.faces.size(), r.trianglesBeforeDedup) << "some fans agree";
  EXPECT_GE(double(r.mesh.faces.size()), 2.0 * double(c.size())) << "at least a triangulation";
}

TEST(Fans, TrianglesFaceTheirVertexNormalsOnASphere) {
  const PointCloud c = test::sphere(10000, 1.0, Eigen::Vector3d(1, 2, 3), 5, true);
  const FanResult r = computeFans(c);
  ASSERT_TRUE(r.mesh.vertices.hasNormals());
  std::size_t outward = 0;
  for (const Triangle& t : r.mesh.faces) {
    const auto& p = r.mesh.vertices.positions;
    const Eigen::Vector3d n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    EXPECT_GT(n.dot(r.mesh.vertices.normals[t[0]].cast<double>()), 0.0);
    outward += n.dot(p[t[0]] - Eigen::Vector3d(1, 2, 3)) > 0;
  }
  EXPECT_EQ(outward, r.mesh.faces.size()) << "counter-clockwise seen from outside";
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_GT(r.mesh.vertices.normals[i].dot(c.normals[i]), 0.0f);
    EXPECT_EQ(r.mesh.vertices.positions[i], c.positions[i]);
  }
}

TEST(Fans, BoundaryFansSkipTheirOpenGap) {
  // 3 x 3 grid, k = 4: the centre's ring is its four axis neighbours (one closed fan of four
  // triangles); every other point is a boundary point whose fan leaves out the open side.
  const PointCloud c = test::planeGrid(3, 3);
  FanOptions o;
  o.normals.neighbourhood.k = 4;
  o.triangles = FanTriangleSet::kAll;  // every fan triangle, compared with allFanTriangles below
  const FanResult r = computeFans(c, o);
  EXPECT_EQ(r.boundaryPoints, 8u);
  const auto [keys, total] = allFanTriangles(computeOrientedNormals(c, o.normals).neighbourhoods);
  EXPECT_EQ(r.mesh.faces.size(), keys.size());
  for (const Triangle& t : r.mesh.faces) {
    const auto& p = r.mesh.vertices.positions;
    const Eigen::Vector3d n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    EXPECT_GT(n.z(), 0.0) << "the plane's normals point +z and so do its triangles";
  }
}

TEST(Fans, ColoursAndScalarsAreKept) {
  PointCloud c = test::fibonacciSphere(500);
  c.colors.assign(c.size(), Eigen::Vector3f(0.25f, 0.5f, 1.0f));
  c.scalars.push_back({"confidence", "float", std::vector<double>(c.size(), 0.5)});
  const FanResult r = computeFans(c);
  EXPECT_EQ(r.mesh.vertices.colors, c.colors);
  ASSERT_NE(r.mesh.vertices.scalar("confidence"), nullptr);
  EXPECT_EQ(r.mesh.vertices.scalar("confidence")->values.size(), c.size());
}

TEST(Fans, DegenerateClouds) {
  EXPECT_TRUE(computeFans(PointCloud{}).mesh.faces.empty());
  PointCloud one;
  one.positions.emplace_back(1, 2, 3);
  EXPECT_TRUE(computeFans(one).mesh.faces.empty());
  PointCloud same;
  same.positions.assign(12, Eigen::Vector3d(5, 5, 5));
  const FanResult r = computeFans(same);
  EXPECT_TRUE(r.mesh.faces.empty()) << "all points equal: no directions, no triangles";
  EXPECT_EQ(r.boundaryPoints, 12u);
  PointCloud dup = test::planeGrid(8, 8);
  const auto orig = dup.positions;
  dup.positions.insert(dup.positions.end(), orig.begin(), orig.end());
  for (const Triangle& t : computeFans(dup).mesh.faces) {
    const auto& p = dup.positions;
    EXPECT_NE(p[t[0]], p[t[1]]);
    EXPECT_NE(p[t[1]], p[t[2]]);
    EXPECT_NE(p[t[0]], p[t[2]]);
  }
}

// Area-weighted face normals of the reference mesh at its vertices.
std::vector<Eigen::Vector3d> faceAveragedNormals(const TriangleMesh& m) {
  std::vector<Eigen::Vector3d> n(m.vertices.size(), Eigen::Vector3d::Zero());
  for (const Triangle& t : m.faces) {
    const auto& p = m.vertices.positions;
    const Eigen::Vector3d a = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    for (int c = 0; c < 3; ++c) n[t[c]] += a;
  }
  return n;
}

// The reference bunny is a scanned mesh with a few holes (the base) and thin, creased parts
// (ears): a plane fitted to 24 candidates there disagrees with the face normals by more than
// a small angle at a few percent of the vertices. Agreement within 30 degrees at 95 % of the
// vertices separates a correct result from a wrongly oriented region (those disagree by ~180).
constexpr double kBunnyAngleDeg = 30.0;
constexpr double kBunnyAgreeShare = 0.95;

TEST(Fans, StanfordBunnyAgreesWithTheReferenceMeshNormals) {
  PF_REQUIRE_DATA(path, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  const TriangleMesh reference = readMesh(path);
  ASSERT_GT(reference.faces.size(), 0u);
  const auto truth = faceAveragedNormals(reference);
  PointCloud cloud = reference.vertices;
  const FanResult r = computeFans(cloud);
  std::size_t agree = 0, used = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i].norm() == 0) continue;  // an unreferenced vertex
    ++used;
    const double cosine = truth[i].normalized().dot(r.mesh.vertices.normals[i].cast<double>());
    agree += cosine > std::cos(kBunnyAngleDeg * M_PI / 180.0);
  }
  EXPECT_GE(double(agree) / double(used), kBunnyAgreeShare);
  FanOptions six;
  six.normals.neighbourhood.k = 6;
  six.triangles = FanTriangleSet::kAll;  // the paper's fans
  const double ratio = double(computeFans(cloud, six).mesh.faces.size()) / double(cloud.size());
  EXPECT_NEAR(ratio, kPaperRatio, kPaperRatioTolerance) << "k = 6 on a scan, as in the paper";
}

TEST(Fans, StanfordBunnyFarFromTheOriginGivesTheSameFans) {
  PF_REQUIRE_DATA(path, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  const PointCloud cloud = readPointCloud(path);
  PointCloud far = cloud;
  for (auto& p : far.positions) p += Eigen::Vector3d(1e6, 1e6, 1e6);
  const FanResult a = computeFans(cloud), b = computeFans(far);
  // The translation rounds coordinates by up to 1.2e-10 (the bunny's spacing is ~1e-3), so
  // only near-ties among candidates can change: normals agree to single precision rounding
  // of a plane fit, and all but a handful of triangles are the same.
  constexpr float kNormalDot = 1.0f - 1e-5f;
  constexpr double kSameTriangleShare = 0.999;
  ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    EXPECT_GT(a.mesh.vertices.normals[i].dot(b.mesh.vertices.normals[i]), kNormalDot) << i;
  std::set<Key> ka, kb;
  for (const Triangle& t : a.mesh.faces) ka.insert(sortedKey(t));
  for (const Triangle& t : b.mesh.faces) kb.insert(sortedKey(t));
  std::size_t common = 0;
  for (const Key& k : ka) common += kb.count(k);
  EXPECT_GE(double(common) / double(std::max(ka.size(), kb.size())), kSameTriangleShare);
}

}  // namespace
}  // namespace pf::pointcloud
