// registration/depth_image_io.h: round trips of 16-bit PNG and float EXR depth images with
// their sidecar, errors, and the scan a depth image gives.

#include "registration/depth_image_io.h"

#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

namespace pf::registration {
namespace {

namespace fs = std::filesystem;

DepthImageFile sample() {
  DepthImageFile d;
  d.image.intrinsics = pointcloud::pinholeFromFov(32, 24, 40.0);
  for (int v = 0; v < 24; ++v)
    for (int u = 0; u < 32; ++u)
      d.image.depth.push_back(u == 3 && v == 4 ? 0.f : float(0.5 + 0.01 * u + 0.02 * v));
  d.depthScale = 0.001;  // millimetre steps
  d.pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  d.pose.topRightCorner<3, 1>() = Eigen::Vector3d(0.1, -0.2, 0.3);
  return d;
}

std::string errorOf(const fs::path& p) {
  try {
    readDepthImage(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DepthImageIo, PngRoundTripWithinHalfAQuantum) {
  test::TempDir dir;
  const DepthImageFile d = sample();
  writeDepthImage(dir / "view0.png", d);
  ASSERT_TRUE(fs::exists(dir / "view0.json"));
  const DepthImageFile back = readDepthImage(dir / "view0.png");
  EXPECT_EQ(back.image.intrinsics.width, 32);
  EXPECT_EQ(back.image.intrinsics.height, 24);
  EXPECT_DOUBLE_EQ(back.image.intrinsics.fx, d.image.intrinsics.fx);
  EXPECT_DOUBLE_EQ(back.image.intrinsics.cy, d.image.intrinsics.cy);
  EXPECT_DOUBLE_EQ(back.depthScale, 0.001);
  EXPECT_EQ(back.pose, d.pose);
  // 16-bit integers of 1/1000 unit: rounding to the nearest step loses at most half of it
  // (plus float storage).
  const double kQuantum = 0.5 / 1000.0 + 1e-6;
  for (std::size_t i = 0; i < d.image.depth.size(); ++i)
    EXPECT_NEAR(back.image.depth[i], d.image.depth[i], kQuantum) << i;
  EXPECT_EQ(back.image.at(3, 4), 0.f);
}

TEST(DepthImageIo, ExrRoundTripIsExactInFloat) {
  test::TempDir dir;
  DepthImageFile d = sample();
  d.depthScale = 1.0;
  try {
    writeDepthImage(dir / "view.exr", d);
  } catch (const InputError& e) {
    // Debian's OpenCV may be built without OpenEXR; the error then says so.
    GTEST_SKIP() << "this OpenCV cannot write EXR: " << e.what();
  }
  DepthImageFile back;
  try {
    back = readDepthImage(dir / "view.exr");
  } catch (const InputError& e) {
    GTEST_SKIP() << "this OpenCV cannot read EXR: " << e.what();
  }
  EXPECT_EQ(back.image.depth, d.image.depth);  // float stored as float
  EXPECT_EQ(back.pose, d.pose);
}

TEST(DepthImageIo, BadFilesAreNamed) {
  test::TempDir dir;
  EXPECT_NE(errorOf(dir / "none.png").find("none.json: cannot open"), std::string::npos);
  EXPECT_NE(errorOf(dir / "x.jpg").find("x.jpg"), std::string::npos);
  writeDepthImage(dir / "v.png", sample());
  std::ofstream(dir / "v.json") << R"({"width": 32, "height": 24, "fx": 10, "fy": 10, "cx": 1, "cy": 1, "pose": []})";
  EXPECT_NE(errorOf(dir / "v.png").find("'depth_scale' is missing"), std::string::npos);
  std::ofstream(dir / "v.json") << R"({"width": 32, "height": 24, "fx": 10, "fy": 10, "cx": 1, "cy": 1, "depth_scale": 1000, "pose": [1, 2]})";
  EXPECT_NE(errorOf(dir / "v.png").find("'pose' must be 16 numbers"), std::string::npos);
  std::ofstream(dir / "v.json") << R"({"width": 30, "height": 24, "fx": 10, "fy": 10, "cx": 1, "cy": 1, "depth_scale": 1000,
      "pose": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})";
  EXPECT_NE(errorOf(dir / "v.png").find("32 x 24 pixels but the sidecar says 30 x 24"), std::string::npos)
      << errorOf(dir / "v.png");
  std::ofstream(dir / "v.json") << "not json";
  EXPECT_NE(errorOf(dir / "v.png").find("not JSON"), std::string::npos);
  // Depth beyond 16 bits at this scale.
  DepthImageFile deep = sample();
  deep.image.depth[5] = 70.0f;
  EXPECT_THROW(writeDepthImage(dir / "deep.png", deep), InputError);
  EXPECT_FALSE(fs::exists(dir / "deep.png"));
}

TEST(DepthImageIo, ReadsTheScannersLayoutThroughItsSidecar) {
  // The virtual scanner writes scan_000-depth.png and scan_000.json (intrinsics nested).
  test::TempDir dir;
  DepthImageFile d = sample();
  writeDepthImage(dir / "tmp.png", d);
  std::filesystem::rename(dir / "tmp.png", dir / "scan_000-depth.png");
  std::filesystem::remove(dir / "tmp.json");
  nlohmann::json j;
  j["depth_png"] = "scan_000-depth.png";
  j["depth_scale"] = d.depthScale;
  const auto& k = d.image.intrinsics;
  j["intrinsics"] = {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                     {"cx", k.cx}, {"cy", k.cy}};
  j["pose"] = nlohmann::json::array();
  for (int q = 0; q < 16; ++q) j["pose"].push_back(d.pose(q / 4, q % 4));
  std::ofstream(dir / "scan_000.json") << j.dump();
  EXPECT_EQ(depthSidecarPath(dir / "scan_000-depth.png"), dir / "scan_000.json");
  const DepthImageFile viaImage = readDepthImage(dir / "scan_000-depth.png");
  const DepthImageFile viaSidecar = readDepthImage(dir / "scan_000.json");
  EXPECT_EQ(viaImage.image.depth, viaSidecar.image.depth);
  EXPECT_EQ(viaSidecar.pose, d.pose);
  EXPECT_NEAR(viaSidecar.image.depth[40], d.image.depth[40], 0.5e-3 + 1e-6);
}

TEST(DepthImageIo, ScanOfADepthImage) {
  const DepthImageFile d = sample();
  const RangeScan s = depthImageToScan(d);
  ASSERT_EQ(s.cloud.size(), d.image.depth.size() - 1);  // one pixel saw nothing
  ASSERT_TRUE(s.cloud.rangeGrid.has_value());
  ASSERT_TRUE(s.cloud.hasNormals());
  EXPECT_EQ(s.pose, d.pose);
  // Every point is in front of the scanner (z < 0 in its frame) with a normal facing it.
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    EXPECT_LT(s.cloud.positions[i].z(), 0.0);
    EXPECT_GT(s.cloud.normals[i].cast<double>().dot(-s.cloud.positions[i]), 0.0);
  }
}

}  // namespace
}  // namespace pf::registration
