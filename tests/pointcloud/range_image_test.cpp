#include "pointcloud/range_image.h"

#include "pointcloud/io.h"
#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pf::pointcloud {
namespace {

// Double-precision round trips of unit-sized values.
constexpr double kExact = 1e-12;
// Depths are stored as float.
constexpr double kFloat = 1e-6;

PinholeIntrinsics small() {
  return pinholeFromFov(8, 6, 60.0);
}

TEST(RangeImage, PinholeFromFovIsAnalytic) {
  const auto k = pinholeFromFov(640, 480, 90.0);
  EXPECT_NEAR(k.fy, 240.0, kExact);  // tan(45 deg) = 1
  EXPECT_EQ(k.fx, k.fy);
  EXPECT_EQ(k.cx, 319.5);
  EXPECT_EQ(k.cy, 239.5);
  EXPECT_THROW(pinholeFromFov(0, 10, 40.0), InputError);
  EXPECT_THROW(pinholeFromFov(10, 10, 180.0), InputError);
  EXPECT_THROW(pinholeFromFov(10, 10, std::numeric_limits<double>::quiet_NaN()), InputError);
}

TEST(RangeImage, PixelAndScannerAreInverse) {
  const auto k = small();
  for (double u : {0.0, 3.5, 7.0}) {
    for (double v : {0.0, 2.25, 5.0}) {
      const Eigen::Vector3d p = pixelToScanner(k, u, v, 2.5);
      EXPECT_NEAR(p.z(), -2.5, kExact);
      const Eigen::Vector3d back = scannerToPixel(k, p);
      EXPECT_NEAR(back.x(), u, kExact);
      EXPECT_NEAR(back.y(), v, kExact);
      EXPECT_NEAR(back.z(), 2.5, kExact);
    }
  }
  // Image rows grow downwards, scanner y upwards.
  EXPECT_GT(pixelToScanner(k, k.cx, 0.0, 1.0).y(), 0.0);
  EXPECT_GT(pixelToScanner(k, k.width - 1.0, k.cy, 1.0).x(), 0.0);
}

DepthImage sample() {
  DepthImage image;
  image.intrinsics = small();
  image.depth.assign(48, 0.0f);
  for (int i = 0; i < 48; ++i) {
    if (i % 5 != 0) image.depth[i] = 1.0f + 0.01f * i;
  }
  image.depth[7] = std::numeric_limits<float>::quiet_NaN();  // not a return
  image.depth[9] = -1.0f;                                    // behind: not a return
  return image;
}

TEST(RangeImage, DepthToCloudToDepthRoundTrips) {
  const DepthImage image = sample();
  const PointCloud cloud = depthToPointCloud(image);
  ASSERT_TRUE(cloud.rangeGrid);
  EXPECT_EQ(cloud.rangeGrid->rows, 6);
  EXPECT_EQ(cloud.rangeGrid->cols, 8);
  std::size_t returns = 0;
  for (float d : image.depth) returns += std::isfinite(d) && d > 0.0f;
  EXPECT_EQ(cloud.size(), returns);
  ASSERT_EQ(cloud.scanners.size(), 1u);
  const DepthImage back = pointCloudToDepth(cloud, image.intrinsics);
  for (std::size_t i = 0; i < image.depth.size(); ++i) {
    const float d = image.depth[i];
    if (std::isfinite(d) && d > 0.0f) {
      EXPECT_NEAR(back.depth[i], d, kFloat);
    } else {
      EXPECT_EQ(back.depth[i], 0.0f);
    }
  }
}

TEST(RangeImage, GridRowZeroIsTheBottomAndPointsAreInPixelOrder) {
  DepthImage image;
  image.intrinsics = small();
  image.depth.assign(48, 0.0f);
  image.depth[0 * 8 + 2] = 1.0f;  // top image row
  image.depth[5 * 8 + 3] = 2.0f;  // bottom image row
  const PointCloud cloud = depthToPointCloud(image);
  ASSERT_EQ(cloud.size(), 2u);
  const auto& grid = *cloud.rangeGrid;
  // The bottom image row is grid row 0 and comes first.
  EXPECT_EQ(grid.pixelToPoint[0 * 8 + 3], 0);
  EXPECT_EQ(grid.pixelToPoint[5 * 8 + 2], 1);
  // Row grows with +y.
  EXPECT_LT(cloud.positions[0].y(), 0.0);
  EXPECT_GT(cloud.positions[1].y(), 0.0);
}

TEST(RangeImage, EmptyImageAndBadSizes) {
  DepthImage image;
  image.intrinsics = small();
  image.depth.assign(48, 0.0f);
  const PointCloud cloud = depthToPointCloud(image);
  EXPECT_TRUE(cloud.empty());
  EXPECT_EQ(cloud.rangeGrid->pixelToPoint.size(), 48u);
  image.depth.resize(47);
  EXPECT_THROW(depthToPointCloud(image), InputError);
  PointCloud noGrid;
  noGrid.positions = {{0, 0, -1}};
  EXPECT_THROW(pointCloudToDepth(noGrid, small()), InputError);
  PointCloud wrong = depthToPointCloud(sample());
  EXPECT_THROW(pointCloudToDepth(wrong, pinholeFromFov(9, 6, 60.0)), InputError);
  wrong.rangeGrid->pixelToPoint[1] = 1000;
  EXPECT_THROW(pointCloudToDepth(wrong, small()), InputError);
}

TEST(RangeImage, PinholeCommentRoundTripsExactly) {
  PinholeIntrinsics k = small();
  k.fx = 1.0 / 3.0;
  k.cy = 1e-17;
  const std::string text = formatPinholeComment(k);
  EXPECT_EQ(text.rfind("pointfan_pinhole ", 0), 0u);
  for (const std::string& line : {text, "comment " + text}) {
    const auto back = parsePinholeComment(line, 8, 6);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->fx, k.fx);
    EXPECT_EQ(back->fy, k.fy);
    EXPECT_EQ(back->cx, k.cx);
    EXPECT_EQ(back->cy, k.cy);
    EXPECT_EQ(back->width, 8);
    EXPECT_EQ(back->height, 6);
  }
  EXPECT_FALSE(parsePinholeComment("comment made by hand", 8, 6));
  EXPECT_FALSE(parsePinholeComment("obj_info num_cols 8", 8, 6));
  EXPECT_THROW(parsePinholeComment("comment pointfan_pinhole 1 2 3", 8, 6), InputError);
  EXPECT_THROW(parsePinholeComment("pointfan_pinhole 1 2 3 4 5", 8, 6), InputError);
  EXPECT_THROW(parsePinholeComment("pointfan_pinhole -1 2 3 4", 8, 6), InputError);
  EXPECT_THROW(parsePinholeComment("pointfan_pinhole nan 2 3 4", 8, 6), InputError);
}

TEST(RangeImage, ScanPlyRoundTripKeepsGridAndIntrinsics) {
  test::TempDir dir;
  const DepthImage image = sample();
  const PointCloud cloud = depthToPointCloud(image);
  WriteOptions options;
  options.comments.push_back(formatPinholeComment(image.intrinsics));
  for (bool ascii : {false, true}) {
    options.ascii = ascii;
    writePly(dir / "scan.ply", cloud, options);
    const ReadResult read = readFile(dir / "scan.ply");
    const PointCloud& back = read.mesh.vertices;
    ASSERT_TRUE(back.rangeGrid);
    EXPECT_EQ(back.rangeGrid->pixelToPoint, cloud.rangeGrid->pixelToPoint);
    const auto k = findPinhole(read.comments, *back.rangeGrid);
    ASSERT_TRUE(k);
    EXPECT_EQ(k->fx, image.intrinsics.fx);
    EXPECT_EQ(k->width, 8);
    const DepthImage depth = pointCloudToDepth(back, *k);
    for (std::size_t i = 0; i < depth.depth.size(); ++i) {
      const float d = image.depth[i];
      EXPECT_NEAR(depth.depth[i], std::isfinite(d) && d > 0.0f ? d : 0.0f, kFloat);
    }
  }
}

}  // namespace
}  // namespace pf::pointcloud
