// registration/range_scan.h: normals from the range grid and from PCA, scanner positions.

#include "registration/range_scan.h"

#include "pointcloud/range_image.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace pf::registration {
namespace {

using pointcloud::PointCloud;

constexpr double kFloatNormal = 1e-5;  // normals are stored in single precision

// A planar grid in z = 0 with its range grid, row-major, seen from above.
PointCloud gridPlane(int cols, int rows, double spacing) {
  PointCloud c = test::planeGrid(cols, rows, spacing);
  pointcloud::RangeGrid g;
  g.rows = rows;
  g.cols = cols;
  for (int r = 0; r < rows; ++r)
    for (int col = 0; col < cols; ++col) g.pixelToPoint.push_back(r * cols + col);
  c.rangeGrid = g;
  return c;
}

TEST(ScanNormals, GridPlaneGivesPlusZTowardsTheViewer) {
  const PointCloud c = gridPlane(20, 15, 0.01);
  const auto n = scanNormals(c, Eigen::Vector3d(0.1, 0.05, 2.0));
  ASSERT_EQ(n.size(), c.size());
  for (const auto& v : n) EXPECT_LT((v - Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);
  // From below, every normal flips.
  const auto below = scanNormals(c, Eigen::Vector3d(0.1, 0.05, -2.0));
  for (const auto& v : below) EXPECT_LT((v + Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);
}

TEST(ScanNormals, GridSphereNormalsAreRadial) {
  // A range image of a sphere of radius 1 at distance 3, through the core's pinhole model.
  pointcloud::DepthImage image;
  image.intrinsics = pointcloud::pinholeFromFov(64, 48, 30.0);
  const Eigen::Vector3d centre(0, 0, -3);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const Eigen::Vector3d dir =
          pointcloud::pixelToScanner(image.intrinsics, u, v, 1.0).normalized();
      const double b = dir.dot(centre), disc = b * b - (centre.squaredNorm() - 1.0);
      float depth = 0.f;
      if (disc > 0) depth = float((b - std::sqrt(disc)) * -dir.z());
      image.depth.push_back(depth);
    }
  const PointCloud c = pointcloud::depthToPointCloud(image);
  ASSERT_GT(c.size(), 100u);
  const auto n = scanNormals(c);
  // The cross products of grid neighbours are central differences: error O(h^2) with h the
  // footprint of a pixel on the surface (~0.03 facing the scanner), which grows as 1/cos of
  // the viewing angle; up to 60 degrees from the view direction 2 degrees bound it.
  constexpr double kMaxAngle = 2.0 * M_PI / 180.0;
  constexpr double kMinViewCos = 0.5;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d radial = (c.positions[i] - centre).normalized();
    if (radial.dot(-c.positions[i].normalized()) < kMinViewCos) continue;
    EXPECT_LT(std::acos(std::min(1.0, radial.dot(n[i].cast<double>()))), kMaxAngle) << i;
  }
}

TEST(ScanNormals, DepthJumpsAreNotSurfaceEdges) {
  // Two planes at z = 0 and z = 1 side by side: the grid edges across the jump are skipped,
  // so the normals stay +z right at the step.
  PointCloud c = gridPlane(20, 10, 0.01);
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.positions[i].x() > 0.095) c.positions[i].z() = 1.0;
  const auto n = scanNormals(c, Eigen::Vector3d(0, 0, 5));
  for (const auto& v : n) EXPECT_LT((v - Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);
}

TEST(ScanNormals, WithoutGridPcaOnASphere) {
  const PointCloud c = test::fibonacciSphere(2000, 1.0);
  const auto n = scanNormals(c, Eigen::Vector3d::Zero());
  // Oriented towards the centre (the viewpoint); PCA of 10 neighbours on a sphere of 2000
  // points is off the radial by the curvature term, well under 3 degrees.
  constexpr double kMaxAngle = 3.0 * M_PI / 180.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    EXPECT_LT(std::acos(std::min(1.0, (-c.positions[i]).normalized().dot(n[i].cast<double>()))),
              kMaxAngle);
}

TEST(ScanNormals, DegenerateInputs) {
  EXPECT_TRUE(scanNormals(PointCloud{}).empty());
  PointCloud one;
  one.positions = {Eigen::Vector3d(0, 0, -1)};
  const auto n1 = scanNormals(one);
  ASSERT_EQ(n1.size(), 1u);
  EXPECT_LT((n1[0] - Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);  // +z faces the origin
  // Collinear points have no plane: the fallback still gives a unit vector towards the viewer.
  PointCloud line;
  for (int i = 0; i < 20; ++i) line.positions.emplace_back(0.1 * i, 0, 0);
  for (const auto& v : scanNormals(line, Eigen::Vector3d(0, 0, 1)))
    EXPECT_LT((v - Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);
  // Duplicates in a plane: PCA ignores the repetition.
  PointCloud dup = test::planeGrid(8, 8, 0.1);
  dup.positions.insert(dup.positions.end(), dup.positions.begin(), dup.positions.end());
  for (const auto& v : scanNormals(dup, Eigen::Vector3d(0, 0, 1)))
    EXPECT_LT((v - Eigen::Vector3f::UnitZ()).norm(), kFloatNormal);
}

TEST(RangeScan, ScannerPositionIsThePoseOfTheOrigin) {
  RangeScan s;
  s.pose.topRightCorner<3, 1>() = Eigen::Vector3d(1, -2, 3);
  s.pose.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_EQ(scannerPosition(s), Eigen::Vector3d(1, -2, 3));
}

TEST(RangeScan, TransformCloudMovesPointsAndRotatesNormals) {
  PointCloud c;
  c.positions = {Eigen::Vector3d(1, 0, 0)};
  c.normals = {Eigen::Vector3f(1, 0, 0)};
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.topRightCorner<3, 1>() = Eigen::Vector3d(0, 0, 5);
  transformCloud(c, t);
  EXPECT_LT((c.positions[0] - Eigen::Vector3d(0, 1, 5)).norm(), 1e-12);
  EXPECT_LT((c.normals[0] - Eigen::Vector3f(0, 1, 0)).norm(), kFloatNormal);
}

TEST(RangeScan, LoadsABunnyScanWithGridNormals) {
  PF_REQUIRE_DATA(file, test::sharedData("stanford-bunny/data/bun045.ply"));
  const RangeScan s = loadScan(file);
  ASSERT_TRUE(s.cloud.rangeGrid.has_value());
  ASSERT_TRUE(s.cloud.hasNormals());
  for (const auto& n : s.cloud.normals) EXPECT_NEAR(n.norm(), 1.0, kFloatNormal);
}

TEST(ScanBoundary, ImageBorderHolesAndDepthJumps) {
  PointCloud c = gridPlane(20, 15, 0.01);
  // An empty pixel at (row 7, col 9), and a depth jump: column 15 onwards lifted by 1.
  c.rangeGrid->pixelToPoint[7 * 20 + 9] = -1;
  for (int r = 0; r < 15; ++r)
    for (int col = 15; col < 20; ++col) c.positions[std::size_t(r * 20 + col)].z() += 1.0;
  const auto border = scanBoundary(c);
  ASSERT_EQ(border.size(), c.size());
  for (int r = 0; r < 15; ++r)
    for (int col = 0; col < 20; ++col) {
      const std::size_t i = std::size_t(r * 20 + col);
      const bool imageEdge = r == 0 || r == 14 || col == 0 || col == 19;
      const bool nextToHole =
          (r == 7 && (col == 8 || col == 10)) || (col == 9 && (r == 6 || r == 8));
      const bool atJump = col == 14 || col == 15;
      const bool hole = r == 7 && col == 9;  // not reached by the grid: border
      EXPECT_EQ(border[i] != 0, imageEdge || nextToHole || atJump || hole) << r << " " << col;
    }
  // No grid, no border information.
  PointCloud plain = c;
  plain.rangeGrid.reset();
  EXPECT_TRUE(scanBoundary(plain).empty());
  EXPECT_TRUE(scanBoundary(PointCloud{}).empty());
}

}  // namespace
}  // namespace pf::registration
