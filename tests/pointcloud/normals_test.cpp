// Tests of pointcloud/normals.h: plane normals oriented by a minimal spanning tree (Hoppe et
// al. 1992, as used in Linsen 2001, Section 3).

#include "pointcloud/normals.h"

#include "tests/support/test_data.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pf::pointcloud {
namespace {

// Share of normals whose dot product with `truth` is positive.
double shareAgreeing(const std::vector<Eigen::Vector3f>& normals,
                     const std::vector<Eigen::Vector3f>& truth) {
  std::size_t good = 0;
  for (std::size_t i = 0; i < normals.size(); ++i) good += normals[i].dot(truth[i]) > 0;
  return normals.empty() ? 1.0 : double(good) / double(normals.size());
}

// Every closed ring turns counter-clockwise about the oriented normal: the summed fan areas,
// projected on the normal, are positive.
void expectRingsCounterClockwise(const PointCloud& c, const NormalResult& r) {
  std::size_t wrong = 0, closed = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (r.neighbourhoods.isBoundary(i)) continue;
    ++closed;
    const auto ring = r.neighbourhoods.ring(i);
    Eigen::Vector3d area = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < ring.size(); ++j)
      area += (c.positions[ring[j]] - c.positions[i])
                  .cross(c.positions[ring[(j + 1) % ring.size()]] - c.positions[i]);
    wrong += area.dot(r.normals[i].cast<double>()) <= 0;
    EXPECT_GT(r.neighbourhoods.planeNormals[i].dot(r.normals[i]), 0.0f)
        << "plane normal takes the oriented side";
  }
  EXPECT_GT(closed, 0u);
  EXPECT_EQ(wrong, 0u);
}

TEST(Normals, PlaneGivesPlusOrMinusZAndMstMakesThemAllPlusZ) {
  const PointCloud c = test::planeGrid(20, 15);
  const NormalResult r = computeOrientedNormals(c);
  for (const auto& n : r.normals) EXPECT_EQ(n, Eigen::Vector3f(0, 0, 1));
  EXPECT_EQ(r.components, 1u);
}

TEST(Normals, RandomSphereAllOutward) {
  const PointCloud c = test::sphere(4000, 1.0, Eigen::Vector3d(0.3, -2, 5), 1, true);
  const NormalResult r = computeOrientedNormals(c);
  EXPECT_EQ(shareAgreeing(r.normals, c.normals), 1.0);
  EXPECT_EQ(r.components, 1u);
  expectRingsCounterClockwise(c, r);
}

TEST(Normals, FibonacciSphereAllOutward) {
  const PointCloud c = test::fibonacciSphere(5000, 2.0, Eigen::Vector3d::Zero(), true);
  NormalOptions o;
  o.neighbourhood.k = 6;
  const NormalResult r = computeOrientedNormals(c, o);
  EXPECT_EQ(shareAgreeing(r.normals, c.normals), 1.0);
}

TEST(Normals, TorusAllOutward) {
  const PointCloud c = test::torus(12000, 1.0, 0.35, 4, true);
  const NormalResult r = computeOrientedNormals(c);
  EXPECT_EQ(shareAgreeing(r.normals, c.normals), 1.0);
  expectRingsCounterClockwise(c, r);
}

TEST(Normals, TwoDisjointSpheresBothOutward) {
  PointCloud a = test::sphere(3000, 1.0, Eigen::Vector3d(-3, 0, 0), 1, true);
  const PointCloud b = test::sphere(2000, 0.5, Eigen::Vector3d(3, 0, 1), 2, true);
  a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
  a.normals.insert(a.normals.end(), b.normals.begin(), b.normals.end());
  const NormalResult r = computeOrientedNormals(a);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(shareAgreeing(r.normals, a.normals), 1.0);
}

// Points on the faces of the unit cube [0,1]^3, without the faces listed in `missing`
// (0..5 = -x, +x, -y, +y, -z, +z), with the outward face normals.
PointCloud openCube(std::size_t perFace, std::vector<int> missing, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PointCloud c;
  for (int f = 0; f < 6; ++f) {
    if (std::find(missing.begin(), missing.end(), f) != missing.end()) continue;
    const int axis = f / 2;
    const double side = f % 2 ? 1.0 : 0.0;
    for (std::size_t i = 0; i < perFace; ++i) {
      Eigen::Vector3d p(u(rng), u(rng), u(rng));
      p[axis] = side;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = f % 2 ? 1.0f : -1.0f;
      c.positions.push_back(p);
      c.normals.push_back(n);
    }
  }
  return c;
}

// Points within a spacing of a cube edge get a plane fitted across the edge, tilted up to 45
// degrees from either face normal: still on the outward side, but a handful right at the
// corners may be fitted with a normal almost along the edge. One in a hundred is allowed.
constexpr double kCubeShare = 0.99;

TEST(Normals, CubeMissingItsBottomIsOrientedOutward) {
  const PointCloud c = openCube(1500, {4}, 5);
  const NormalResult r = computeOrientedNormals(c);
  EXPECT_EQ(r.components, 1u);
  EXPECT_GE(shareAgreeing(r.normals, c.normals), kCubeShare);
}

TEST(Normals, CubeMissingItsTopIsOrientedConsistently) {
  // The seed (largest z) lies on the open rim, where +z says little: the test asks for one
  // consistent side, whichever it is, and for the orientation to finish.
  const PointCloud c = openCube(1500, {5}, 6);
  const NormalResult r = computeOrientedNormals(c);
  const double share = shareAgreeing(r.normals, c.normals);
  EXPECT_TRUE(share >= kCubeShare || share <= 1.0 - kCubeShare) << share;
}

TEST(Normals, HemisphereIsOrientedOutward) {
  PointCloud s = test::sphere(6000, 1.0, Eigen::Vector3d::Zero(), 8, true);
  std::vector<bool> keep(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) keep[i] = s.positions[i].z() >= 0;
  const PointCloud h = selectPoints(s, keep);
  const NormalResult r = computeOrientedNormals(h);
  EXPECT_EQ(shareAgreeing(r.normals, h.normals), 1.0);
  std::size_t boundary = 0;
  for (auto b : r.neighbourhoods.boundary) boundary += b;
  EXPECT_GT(boundary, 0u) << "the rim is a boundary";
  expectRingsCounterClockwise(h, r);
}

TEST(Normals, TowardsScanner) {
  PointCloud c = test::planeGrid(10, 10);
  NormalOptions o;
  o.orientation = Orientation::TowardsScanner;
  EXPECT_THROW(computeOrientedNormals(c, o), InputError);
  c.scanners = {Eigen::Vector3d(4, 4, -10), Eigen::Vector3d(4, 4, 10)};
  NormalResult r = computeOrientedNormals(c, o);  // no scan ids: scanner 0 for all
  for (const auto& n : r.normals) EXPECT_EQ(n.z(), -1.0f);
  c.scanIds.assign(c.size(), 1);
  r = computeOrientedNormals(c, o);
  for (const auto& n : r.normals) EXPECT_EQ(n.z(), 1.0f);
  expectRingsCounterClockwise(c, r);
  c.scanIds[3] = 2;
  EXPECT_THROW(computeOrientedNormals(c, o), InputError);
}

TEST(Normals, NoneKeepsThePlaneNormals) {
  const PointCloud c = test::sphere(1000, 1.0, Eigen::Vector3d::Zero(), 3);
  NormalOptions o;
  o.orientation = Orientation::None;
  const NormalResult r = computeOrientedNormals(c, o);
  EXPECT_EQ(r.normals, r.neighbourhoods.planeNormals);
}

TEST(Normals, DegenerateCloudsGiveDefinedResults) {
  EXPECT_TRUE(computeOrientedNormals(PointCloud{}).normals.empty());
  PointCloud same;
  same.positions.assign(7, Eigen::Vector3d(1, 1, 1));
  const NormalResult r = computeOrientedNormals(same);
  ASSERT_EQ(r.normals.size(), 7u);
  for (const auto& n : r.normals) EXPECT_TRUE(n.allFinite());
  EXPECT_EQ(r.components, 7u) << "no ring edges: every point is its own component";
  PointCloud line;
  for (int i = 0; i < 30; ++i) line.positions.emplace_back(i, 2 * i, 0);
  for (const auto& n : computeOrientedNormals(line).normals) EXPECT_TRUE(n.allFinite());
}

}  // namespace
}  // namespace pf::pointcloud
