// pointcloud/local_ring.h: rings sorted by angle around their point (Section 3), closed around
// an interior point and opened at the largest gap at a boundary.

#include "pointcloud/local_ring.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace pf::pointcloud {
namespace {

// A plane's normal from six exact points: rounding of a 3x3 eigenproblem.
constexpr double kNormal = 1e-12;

// Point 0 at the centre, points 1..6 on a regular hexagon (point 1 nearest: slightly closer).
std::vector<Eigen::Vector3d> hexagon() {
  std::vector<Eigen::Vector3d> p{{0, 0, 0}};
  for (int j = 0; j < 6; ++j) {
    const double r = j == 0 ? 0.9 : 1.0, a = M_PI / 3 * j;
    p.emplace_back(r * std::cos(a), r * std::sin(a), 0);
  }
  return p;
}

TEST(SortRing, InteriorPointGivesAClosedRingInAngularOrder) {
  const auto p = hexagon();
  // Given in a scrambled order (nearest first is what callers pass; the order is by angle).
  const LocalRing ring = sortRing(p, 0, {1, 4, 2, 6, 3, 5});
  EXPECT_TRUE(ring.closed);
  EXPECT_NEAR(std::abs(ring.normal.z()), 1.0, kNormal);
  ASSERT_EQ(ring.ids.size(), 6u);
  EXPECT_EQ(ring.ids[0], 1u);  // the angle is measured from the first-nearest neighbour
  // Successive members are hexagon neighbours, all in one sense of rotation.
  const int step = int(ring.ids[1]) - int(ring.ids[0]);
  ASSERT_TRUE(step == 1 || step == -5 || step == 5 || step == -1) << step;
  for (std::size_t j = 0; j + 1 < 6; ++j) {
    const int d = (int(ring.ids[j + 1]) - int(ring.ids[j]) + 6) % 6;
    EXPECT_EQ(d, (step + 6) % 6) << j;
  }
}

TEST(SortRing, BoundaryPointIsOpenAtItsLargestGap) {
  const auto p = hexagon();
  // Only the upper half (angles 0, 60, 120, 180 degrees): a gap of 180 degrees below.
  const LocalRing ring = sortRing(p, 0, {1, 2, 3, 4});
  EXPECT_FALSE(ring.closed);
  ASSERT_EQ(ring.ids.size(), 4u);
  // The gap lies between the last and the first member: the ends are 1 and 4.
  EXPECT_EQ(std::min(ring.ids.front(), ring.ids.back()), 1u);
  EXPECT_EQ(std::max(ring.ids.front(), ring.ids.back()), 4u);
  // With a limit above the gap the ring counts as closed.
  EXPECT_TRUE(sortRing(p, 0, {1, 2, 3, 4}, 1.1 * M_PI).closed);
}

TEST(SortRing, RingMembersAndTinyRings) {
  const auto p = hexagon();
  const LocalRing firstThree = sortRing(p, 0, {1, 2, 3, 4, 5, 6}, M_PI / 2, 3);
  std::vector<std::uint32_t> ids = firstThree.ids;
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_FALSE(sortRing(p, 0, {1, 2}).closed);  // fewer than three members: never closed
  EXPECT_TRUE(sortRing(p, 0, {}).ids.empty());
}

}  // namespace
}  // namespace pf::pointcloud
