// pointcloud/point_cloud.h: the data types' invariants and selectPoints.

#include "pointcloud/point_cloud.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace pf::pointcloud {
namespace {

PointCloud threePoints() {
  PointCloud c;
  c.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  c.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, -1}};
  c.scalars.push_back({"confidence", "float", {0.5, 0.25, 1.0}});
  c.rangeGrid = RangeGrid{2, 2, {0, -1, 1, 2}};
  return c;
}

TEST(PointCloud, AttributesArePresentOnlyWithOneEntryPerPoint) {
  PointCloud c = threePoints();
  EXPECT_TRUE(c.hasNormals());
  EXPECT_FALSE(c.hasColors());
  c.normals.pop_back();
  EXPECT_FALSE(c.hasNormals());
  EXPECT_THROW(checkConsistent(c), std::invalid_argument);
}

TEST(PointCloud, EmptyCloudHasNoAttributesAndAnEmptyBox) {
  PointCloud c;
  EXPECT_FALSE(c.hasNormals());
  EXPECT_TRUE(boundingBox(c.positions).empty());
  EXPECT_NO_THROW(checkConsistent(c));
}

TEST(PointCloud, SelectKeepsAttributesAndRemapsTheRangeGrid) {
  const PointCloud c = threePoints();
  const PointCloud s = selectPoints(c, {true, false, true});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.positions[1], c.positions[2]);
  EXPECT_EQ(s.normals[1], c.normals[2]);
  EXPECT_EQ(s.scalar("confidence")->values, (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(s.rangeGrid->pixelToPoint, (std::vector<std::int64_t>{0, -1, -1, 1}));
  EXPECT_NO_THROW(checkConsistent(s));
}

TEST(PointCloud, RangeGridReferringPastTheEndIsInconsistent) {
  PointCloud c = threePoints();
  c.rangeGrid->pixelToPoint[1] = 3;
  EXPECT_THROW(checkConsistent(c), std::invalid_argument);
}

TEST(PointCloud, BoundingBoxOfPointsFarFromTheOrigin) {
  PointCloud c;
  c.positions = {{1e6 + 0.25, -2e6, 3}, {1e6 + 0.5, -2e6 + 1, 4}};
  const auto box = boundingBox(c.positions);
  EXPECT_EQ(box.min, Eigen::Vector3d(1e6 + 0.25, -2e6, 3));
  EXPECT_EQ(box.diagonal(), Eigen::Vector3d(0.25, 1, 1));
}

}  // namespace
}  // namespace pf::pointcloud
