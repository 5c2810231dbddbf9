// pointcloud/fan_distance.h: the distance from points to the triangle fans of a cloud (the
// reduction error of Linsen 2001, Figure 7).

#include "pointcloud/fan_distance.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <vector>

namespace pf::pointcloud {
namespace {

// Distances here are differences of a few coordinates of size ~10: rounding stays far below.
constexpr double kExact = 1e-12;

TEST(DistanceToFans, ZeroOnTheCloudAndTheHeightAboveAPlane) {
  PointCloud grid = test::planeGrid(10, 10, 1.0);
  const auto onIt = distanceToFans(grid.positions, grid);
  EXPECT_LT(onIt.max, kExact);
  std::vector<Eigen::Vector3d> above;
  for (int i = 2; i < 7; ++i) above.emplace_back(i + 0.3, 4.6, 0.25);
  const auto d = distanceToFans(above, grid);
  EXPECT_NEAR(d.mean, 0.25, kExact);
  EXPECT_NEAR(d.p95, 0.25, kExact);
  EXPECT_NEAR(d.max, 0.25, kExact);
}

// Two points make no triangle (a ring of one member): the distance is to the nearest point.
TEST(DistanceToFans, WithoutTrianglesTheNearestPointCounts) {
  PointCloud two;
  two.positions = {{0, 0, 0}, {1, 0, 0}};
  const std::vector<Eigen::Vector3d> queries{{0, 2, 0}, {1, 0, 3}};
  const auto d = distanceToFans(queries, two);
  EXPECT_NEAR(d.mean, 2.5, kExact);
  EXPECT_NEAR(d.max, 3.0, kExact);
}

TEST(DistanceToFans, EmptyInputsGiveZero) {
  PointCloud grid = test::planeGrid(3, 3, 1.0);
  const auto none = distanceToFans({}, grid);
  EXPECT_EQ(none.mean, 0);
  EXPECT_EQ(none.max, 0);
  const auto noCloud = distanceToFans(grid.positions, PointCloud{});
  EXPECT_EQ(noCloud.mean, 0);
}

// The same figures whatever the thread count (each distance is computed alone).
TEST(DistanceToFans, ThreadCountDoesNotChangeTheFigures) {
  PointCloud grid = test::planeGrid(30, 30, 0.1);
  for (std::size_t i = 0; i < grid.size(); ++i) grid.positions[i].z() = 0.05 * double(i % 7);
  std::vector<Eigen::Vector3d> queries;
  for (std::size_t i = 0; i < grid.size(); i += 3)
    queries.push_back(grid.positions[i] + Eigen::Vector3d(0.03, 0.02, 0.1));
  const auto one = distanceToFans(queries, grid, 8, 8, 1);
  const auto two = distanceToFans(queries, grid, 8, 8, 2);
  EXPECT_EQ(one.mean, two.mean);
  EXPECT_EQ(one.p95, two.p95);
  EXPECT_EQ(one.max, two.max);
}

}  // namespace
}  // namespace pf::pointcloud
