// Tests of pointcloud/off_io.h: round trips, the header variants, polygons, bad files, and
// CGAL's bunny00.off.

#include "pointcloud/off_io.h"

#include "tests/support/bad_files.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <random>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::errorOf;
using test::TempDir;
using test::writeBytes;

float channel(int v) {
  return static_cast<float>(v / 255.0);
}

TEST(OffRoundTrip, PositionsNormalsColoursFacesExactly) {
  TempDir dir;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int variant = 0; variant < 4; ++variant) {
    SCOPED_TRACE(variant);
    TriangleMesh m;
    for (int i = 0; i < 40; ++i) {
      // Far from the origin and with all 17 digits: the text form must read back exactly.
      m.vertices.positions.emplace_back(1e6 + unit(rng), -2e6 + unit(rng), unit(rng) * 1e-7);
      if (variant & 1)
        m.vertices.normals.emplace_back(Eigen::Vector3f(unit(rng), unit(rng), 1).normalized());
      if (variant & 2)
        m.vertices.colors.emplace_back(channel(byte(rng)), channel(byte(rng)), channel(byte(rng)));
    }
    for (std::uint32_t i = 0; i + 2 < 40; i += 2) m.faces.push_back({i, i + 1, i + 2});
    writeOff(dir / "m.off", m);
    const ReadResult r = readOff(dir / "m.off");
    EXPECT_EQ(r.format, "off");
    EXPECT_EQ(r.mesh.vertices.positions, m.vertices.positions);
    EXPECT_EQ(r.mesh.vertices.normals, m.vertices.normals);
    EXPECT_EQ(r.mesh.vertices.colors, m.vertices.colors);
    EXPECT_EQ(r.mesh.faces, m.faces);
  }
}

TEST(OffRoundTrip, EmptyAndOnePoint) {
  TempDir dir;
  TriangleMesh empty;
  writeOff(dir / "e.off", empty);
  EXPECT_TRUE(readOff(dir / "e.off").mesh.vertices.empty());
  TriangleMesh one;
  one.vertices.positions = {{1, 1, 1}};
  writeOff(dir / "o.off", one);
  EXPECT_EQ(readOff(dir / "o.off").mesh.vertices.positions, one.vertices.positions);
}

TEST(OffRead, CommentsCountsOnHeaderLinePolygonsAndFloatColours) {
  TempDir dir;
  writeBytes(dir / "q.off",
             "# leading comment\nCOFF 5 2 0 # counts on the keyword line\n\n"
             "0 0 0 1.0 0.5 0.0 1.0\n1 0 0 255 0 0 255\n1 1 0 0 0 255\n0 1 0 0 255 0\n2 2 2 0 0 0\n"
             "4 0 1 2 3 255 0 0\n3 2 3 4\n");
  const ReadResult r = readOff(dir / "q.off");
  ASSERT_EQ(r.mesh.vertices.size(), 5u);
  EXPECT_EQ(r.mesh.vertices.colors[0], Eigen::Vector3f(1.0f, 0.5f, 0.0f));  // floats as they are
  EXPECT_EQ(r.mesh.vertices.colors[1], Eigen::Vector3f(1.0f, 0.0f, 0.0f));  // integers / 255
  EXPECT_EQ(r.mesh.faces, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}, {2, 3, 4}}));
}

TEST(OffRead, BadFiles) {
  const std::vector<test::BadFile> cases = {
      {"empty", "", "empty file"},
      {"notoff", "PLY\n1 2 3\n", "not an OFF file"},
      {"nocounts", "OFF\n", "no counts line"},
      {"badcounts", "OFF\n3 x 0\n", "expected the counts"},
      {"toomany", "OFF\n1000 0 0\n0 0 0\n",
       "header declares 1000 vertices but the file holds at most 1"},
      {"huge", "OFF\n1000000000000000 0 0\n0 0 0\n", "header declares 1000000000000000 vertices"},
      {"truncated", "OFF\n3 0 0\n0 0 0\n1 1 1       \n", "truncated in vertex 2"},
      {"short", "OFF\n2 0 0\n0 0 0\n1 1    \n", "vertex 1: expected 3 values, found 2"},
      {"nan", "OFF\n2 0 0\n0 0 0\n1 nan 1\n", "vertex 1: coordinate is not finite (nan)"},
      {"notnumber", "OFF\n2 0 0\n0 0 0\n1 a 1\n", "'a' is not a number"},
      {"index", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
       "face 0: vertex index 7 out of range (3 vertices)"},
      {"twoverts", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1    \n", "face 0: has 2 vertices"},
      {"shortface", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1    \n",
       "declares 3 vertices but lists 2"},
      {"variant", "4OFF\n0 0 0\n", "not supported"},
  };
  TempDir dir;
  test::expectRefused(dir, ".off", cases, [](const fs::path& p) { readOff(p); });
}

TEST(OffRead, DropInvalidDropsFacesToo) {
  TempDir dir;
  writeBytes(dir / "n.off", "OFF\n4 2 0\n0 0 0\n1 0 0\ninf 1 0\n0 1 0\n3 0 1 3\n3 1 2 3\n");
  ReadOptions ro;
  ro.dropInvalid = true;
  const ReadResult r = readOff(dir / "n.off", ro);
  EXPECT_EQ(r.dropped, 1u);
  EXPECT_EQ(r.droppedFaces, 1u);
  EXPECT_EQ(r.mesh.faces, (std::vector<Triangle>{{0, 1, 2}}));
}

TEST(OffCgal, Bunny00) {
  PF_REQUIRE_DATA(bunny, test::defaultData("meshes/bunny00.off"));
  const ReadResult r = readOff(bunny);
  EXPECT_EQ(r.mesh.vertices.size(), 37706u);
  EXPECT_EQ(r.mesh.faces.size(), 75408u);
  for (const auto& p : r.mesh.vertices.positions) ASSERT_TRUE(p.allFinite());
}

}  // namespace
}  // namespace pf::pointcloud
