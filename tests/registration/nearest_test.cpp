// Tests of registration/nearest.h: the bounded nearest-point query against brute force (far
// from the origin too), a point at exactly the bound found, queries beyond it not, the stride
// sample and the median spacing.

#include "registration/nearest.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace pf::registration {
namespace {

TEST(NearestNeighbours, BoundedQueryEqualsBruteForce) {
  for (const double offset : {0.0, 1e6}) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Eigen::Vector3d> points(2000);
    for (auto& p : points)
      p = Eigen::Vector3d(u(rng), u(rng), 0.2 * u(rng)) + Eigen::Vector3d::Constant(offset);
    const NearestNeighbours tree(points);
    for (int q = 0; q < 3000; ++q) {
      // Queries inside and well outside the points' box, bounds from tiny to large.
      const Eigen::Vector3d query =
          Eigen::Vector3d(3 * u(rng) - 1, 3 * u(rng) - 1, 3 * u(rng) - 1) +
          Eigen::Vector3d::Constant(offset);
      const double bound = std::pow(10.0, -3 + 3 * u(rng));
      double best = std::numeric_limits<double>::infinity();
      for (const auto& p : points) best = std::min(best, (p - query).norm());
      std::uint32_t index = 0;
      double d2 = 0;
      const bool found = tree.nearest(query, bound, index, d2);
      if (std::abs(best - bound) < 1e-9 * (1 + bound)) continue;  // a tie with the bound
      ASSERT_EQ(found, best <= bound) << "query " << q << " offset " << offset;
      if (found) {
        EXPECT_NEAR(std::sqrt(d2), best, 1e-9);
        EXPECT_NEAR((points[index] - query).norm(), best, 1e-9);
      }
    }
  }
}

TEST(NearestNeighbours, APointAtExactlyTheBoundIsFound) {
  std::vector<Eigen::Vector3d> grid;
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) grid.emplace_back(x, y, 0);
  const NearestNeighbours tree(grid);
  std::uint32_t index = 0;
  double d2 = 0;
  // The nearest grid point to (4, 4, 3) is (4, 4, 0), exactly 3 away.
  ASSERT_TRUE(tree.nearest(Eigen::Vector3d(4, 4, 3), 3.0, index, d2));
  EXPECT_EQ(grid[index], Eigen::Vector3d(4, 4, 0));
  EXPECT_EQ(d2, 9.0);
  EXPECT_FALSE(tree.nearest(Eigen::Vector3d(4, 4, 3), std::nextafter(3.0, 0.0), index, d2));
  EXPECT_FALSE(tree.nearest(Eigen::Vector3d(4, 4, 3), -1.0, index, d2));
  EXPECT_FALSE(tree.nearest(Eigen::Vector3d(NAN, 4, 3), 10.0, index, d2));
  const NearestNeighbours empty(std::vector<Eigen::Vector3d>{});
  EXPECT_FALSE(empty.nearest(Eigen::Vector3d(0, 0, 0), 10.0, index, d2));
}

TEST(NearestNeighbours, StrideSampleAndMedianSpacing) {
  const auto all = strideSample(5, 0);
  EXPECT_EQ(all, (std::vector<std::uint32_t>{0, 1, 2, 3, 4}));
  const auto some = strideSample(100, 4);
  EXPECT_EQ(some, (std::vector<std::uint32_t>{0, 25, 50, 75}));
  std::vector<Eigen::Vector3d> grid;
  for (int x = 0; x < 20; ++x)
    for (int y = 0; y < 20; ++y) grid.emplace_back(0.5 * x, 0.5 * y, 0);
  grid.push_back(grid.front());  // a duplicate does not make the spacing zero
  EXPECT_DOUBLE_EQ(medianSpacing(grid), 0.5);
}

}  // namespace
}  // namespace pf::registration
