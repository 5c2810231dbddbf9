// pointcloud/refinement.h: refinement without detail information (Section 5.3).

#include "pointcloud/refinement.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pf::pointcloud {
namespace {

TEST(Refinement, TenfoldOnASphereStaysOnTheSphere) {
  const double radius = 1.0;
  const PointCloud c = test::fibonacciSphere(500, radius, Eigen::Vector3d::Zero(), true);
  RefinementOptions opt;
  opt.factor = 10;
  const auto r = refinePointCloud(c, opt);
  ASSERT_EQ(r.cloud.size(), 5000u);
  EXPECT_EQ(r.inserted, 4500u);
  // Original spacing h ~ sqrt(4 pi / 500) = 0.16: a point inside a chord triangle of that size
  // lies at most h^2 / (2 R) = 0.013 below the sphere before the normal move. The move brings
  // it closer; every point must be within that depth, and on average far closer.
  constexpr double kChordDepth = 0.013;
  constexpr double kMeanDepth = 0.004;
  double worst = 0, mean = 0;
  for (std::size_t i = 500; i < r.cloud.size(); ++i) {
    const double e = std::abs(r.cloud.positions[i].norm() - radius);
    worst = std::max(worst, e);
    mean += e;
  }
  mean /= 4500.0;
  EXPECT_LT(worst, kChordDepth * radius);
  EXPECT_LT(mean, kMeanDepth * radius);
  // Spread out, not piled up: no two points closer than 1/25 of the new spacing h / sqrt(10) ~
  // 0.05 (refinement refuses candidates within a tenth of a spacing of an existing point).
  constexpr double kMinSeparation = 0.002;
  for (std::size_t i = 500; i < r.cloud.size(); i += 37)
    for (std::size_t j = 0; j < r.cloud.size(); ++j)
      if (j != i) {
        EXPECT_GT((r.cloud.positions[i] - r.cloud.positions[j]).norm(), kMinSeparation);
      }
  // Inserted normals are the sphere's, outward.
  for (std::size_t i = 500; i < r.cloud.size(); ++i)
    EXPECT_GT(r.cloud.normals[i].cast<double>().dot(r.cloud.positions[i].normalized()), 0.95);
}

TEST(Refinement, InputPointsAndAttributesAreKept) {
  PointCloud c = test::sphere(300, 2.0, Eigen::Vector3d(1, 2, 3), 4, true);
  for (std::size_t i = 0; i < c.size(); ++i) c.colors.emplace_back(0.5f, float(i % 2), 0.0f);
  RefinementOptions opt;
  opt.factor = 1.5;
  const auto r = refinePointCloud(c, opt);
  ASSERT_EQ(r.cloud.size(), 450u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(r.cloud.positions[i], c.positions[i]);
    EXPECT_EQ(r.cloud.normals[i], c.normals[i]);
    EXPECT_EQ(r.cloud.colors[i], c.colors[i]);
  }
  EXPECT_TRUE(r.cloud.hasColors());
  EXPECT_TRUE(r.cloud.hasNormals());
  for (std::size_t i = c.size(); i < r.cloud.size(); ++i) {
    EXPECT_GE(r.cloud.colors[i].minCoeff(), 0.0f);
    EXPECT_LE(r.cloud.colors[i].maxCoeff(), 1.0f);
  }
}

TEST(Refinement, PlaneStaysPlanarAndFactorOneIsIdentity) {
  PointCloud grid = test::planeGrid(12, 12, 0.5);
  RefinementOptions opt;
  opt.factor = 3;
  const auto r = refinePointCloud(grid, opt);
  ASSERT_EQ(r.cloud.size(), 432u);
  constexpr double kPlanar = 1e-12;
  for (const auto& p : r.cloud.positions) {
    EXPECT_NEAR(p.z(), 0.0, kPlanar);
    EXPECT_GE(p.x(), -kPlanar);  // inserted inside the hull of the grid
    EXPECT_LE(p.x(), 5.5 + kPlanar);
  }
  opt.factor = 1;
  EXPECT_EQ(refinePointCloud(grid, opt).cloud.positions, grid.positions);
}

TEST(Refinement, DegenerateAndBadInput) {
  PointCloud two;
  two.positions = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(refinePointCloud(two), InputError);
  EXPECT_THROW(refinePointCloud(PointCloud{}), InputError);
  PointCloud grid = test::planeGrid(5, 5);
  RefinementOptions opt;
  opt.factor = 11;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  opt.factor = 0.5;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  opt = {};
  opt.k = 1;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  grid.positions[3].x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(refinePointCloud(grid), InputError);
  // Duplicates and collinear points: defined, finite, no crash.
  PointCloud dup = test::planeGrid(6, 6);
  for (int i = 0; i < 6; ++i) dup.positions.push_back(dup.positions[i]);
  opt = {};
  opt.factor = 2;
  const auto d = refinePointCloud(dup, opt);
  EXPECT_LE(d.cloud.size(), 84u);
  for (const auto& p : d.cloud.positions) EXPECT_TRUE(p.allFinite());
  PointCloud line;
  for (int i = 0; i < 20; ++i) line.positions.emplace_back(i, 2.0 * i, 0);
  const auto l = refinePointCloud(line, opt);
  for (const auto& p : l.cloud.positions) {
    EXPECT_TRUE(p.allFinite());
    EXPECT_NEAR(p.y(), 2 * p.x(), 1e-9);  // stays on the line
  }
}

}  // namespace
}  // namespace pf::pointcloud
