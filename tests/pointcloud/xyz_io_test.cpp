// Tests of pointcloud/xyz_io.h: round trips, separators and comments, bad files.

#include "pointcloud/xyz_io.h"

#include "tests/support/bad_files.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::errorOf;
using test::TempDir;
using test::writeBytes;

TEST(XyzRoundTrip, WithAndWithoutNormalsExactly) {
  TempDir dir;
  for (bool normals : {false, true}) {
    const PointCloud cloud = test::sphere(200, 3.0, Eigen::Vector3d(1e6, 1e6, 0), 5, normals);
    writeXyz(dir / "s.xyz", cloud);
    const ReadResult r = readXyz(dir / "s.xyz");
    EXPECT_EQ(r.format, "xyz");
    EXPECT_EQ(r.mesh.vertices.positions, cloud.positions);
    EXPECT_EQ(r.mesh.vertices.normals, cloud.normals);
  }
}

TEST(XyzRoundTrip, OnePointAndDuplicates) {
  TempDir dir;
  PointCloud c;
  c.positions = {{0.1, 0.2, 0.3}, {0.1, 0.2, 0.3}};
  writeXyz(dir / "d.xyz", c);
  EXPECT_EQ(readXyz(dir / "d.xyz").mesh.vertices.positions, c.positions);
}

TEST(XyzRead, CommasTabsCommentsBlankLinesCrlf) {
  TempDir dir;
  writeBytes(dir / "a.xyz", "# header\r\n1,2,3\r\n\r\n4\t5  6 # trailing\r\n  +7, -8e0 ,9\r\n");
  const ReadResult r = readXyz(dir / "a.xyz");
  EXPECT_EQ(r.mesh.vertices.positions,
            (std::vector<Eigen::Vector3d>{{1, 2, 3}, {4, 5, 6}, {7, -8, 9}}));
  writeBytes(dir / "c.xyz", "# only comments\n");
  EXPECT_TRUE(readXyz(dir / "c.xyz").mesh.vertices.empty());
}

TEST(XyzRead, BadFiles) {
  const std::vector<test::BadFile> cases = {
      {"empty", "", "empty file"},
      {"mixed", "1 2 3\n1 2 3 0 0 1\n", "line 2: 6 columns, but earlier lines have 3"},
      {"four", "1 2 3 4\n", "line 1: 4 columns"},
      {"word", "1 2 3\n1 two 3\n", "line 2: 'two' is not a number"},
      {"nan", "1 2 3\nnan 2 3\n", "vertex 1: coordinate is not finite (nan)"},
  };
  TempDir dir;
  test::expectRefused(dir, ".xyz", cases, [](const fs::path& p) { readXyz(p); });
}

TEST(XyzRead, DropInvalid) {
  TempDir dir;
  writeBytes(dir / "n.xyz", "1 2 3\nnan 2 3\n4 5 6\n");
  ReadOptions ro;
  ro.dropInvalid = true;
  const ReadResult r = readXyz(dir / "n.xyz", ro);
  EXPECT_EQ(r.dropped, 1u);
  EXPECT_EQ(r.mesh.vertices.positions, (std::vector<Eigen::Vector3d>{{1, 2, 3}, {4, 5, 6}}));
}

TEST(XyzCgal, SphereWithNormals) {
  PF_REQUIRE_DATA(file, test::defaultData("points_3/sphere_20k_normal.xyz"));
  const ReadResult r = readXyz(file);
  std::ifstream in(file);
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line);)
    lines += line.find_first_not_of(" \t\r") != std::string::npos;
  EXPECT_EQ(r.mesh.vertices.size(), lines);  // one point per non-blank line
  EXPECT_TRUE(r.mesh.vertices.hasNormals());
}

}  // namespace
}  // namespace pf::pointcloud
