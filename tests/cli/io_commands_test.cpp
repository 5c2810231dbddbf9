// `pointfan info` and `pointfan convert` end to end: JSON keys, what the human text says,
// conversions that keep every attribute, the Stanford scans.

#include "pointcloud/io.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using pointcloud::TriangleMesh;

/// A small mesh with normals, colours, a scalar, faces and a range grid.
TriangleMesh sampleMesh() {
  TriangleMesh m;
  m.vertices = planeGrid(4, 3, 0.5);
  auto& c = m.vertices;
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.positions[i].z() = 1e6 + 0.125 * static_cast<double>(i);  // needs doubles
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.colors.emplace_back(static_cast<float>(i * 20 / 255.0), 0.0f, 1.0f);
  }
  c.scalars.push_back({"confidence", "float", std::vector<double>(c.size(), 0.5)});
  c.rangeGrid = pointcloud::RangeGrid{3, 4, {}};
  for (std::int64_t i = 0; i < 12; ++i) c.rangeGrid->pixelToPoint.push_back(i);
  m.faces = {{0, 1, 5}, {0, 5, 4}};
  return m;
}

TEST(InfoCommand, JsonToStdoutHasTheKeys) {
  TempDir dir;
  const TriangleMesh m = sampleMesh();
  pointcloud::WriteOptions wo;
  wo.comments = {"hello"};
  pointcloud::writePly(dir / "m.ply", m, wo);
  const auto r = runPointfan({"info", "--json", "-", (dir / "m.ply").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);  // stdout holds the JSON only
  EXPECT_EQ(j.at("points"), 12);
  EXPECT_EQ(j.at("faces"), 2);
  EXPECT_EQ(j.at("has_normals"), true);
  EXPECT_EQ(j.at("has_colors"), true);
  EXPECT_EQ(j.at("format"), "ply-binary-le");
  EXPECT_EQ(j.at("scalars"), json::array({"confidence"}));
  EXPECT_EQ(j.at("range_grid").at("rows"), 3);
  EXPECT_EQ(j.at("range_grid").at("cols"), 4);
  EXPECT_EQ(j.at("comments"), 3);  // "comment hello" and the two grid-size lines
  EXPECT_EQ(j.at("bbox_min"), json::array({0.0, 0.0, 1e6}));
  EXPECT_EQ(j.at("bbox_max"), json::array({1.5, 1.0, 1e6 + 0.125 * 11}));
  EXPECT_TRUE(j.at("seconds").contains("total"));
  EXPECT_NE(r.err.find("points      12"), std::string::npos) << "human text on stderr: " << r.err;
  EXPECT_FALSE(j.contains("dropped"));  // --drop-invalid not given: the figure does not apply
}

TEST(InfoCommand, HumanTextOnStdoutWithoutJson) {
  TempDir dir;
  pointcloud::writePly(dir / "m.ply", sampleMesh());
  const auto r = runPointfan({"info", (dir / "m.ply").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("range grid  4 x 3 (12 pixels hold a point)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("confidence (float)"), std::string::npos) << r.out;
}

TEST(InfoCommand, EmptyCloudLeavesTheBoxOut) {
  TempDir dir;
  pointcloud::writePly(dir / "e.ply", pointcloud::PointCloud{});
  const auto r = runPointfan({"info", "--json", "-", (dir / "e.ply").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("points"), 0);
  EXPECT_FALSE(j.contains("bbox_min"));
  EXPECT_FALSE(j.contains("range_grid"));
}

TEST(ConvertCommand, JsonFileKeysAndEveryAttributeKept) {
  TempDir dir;
  const TriangleMesh m = sampleMesh();
  pointcloud::writePly(dir / "m.ply", m);
  for (const char* ascii : {"", "--ascii"}) {
    SCOPED_TRACE(ascii);
    std::vector<std::string> args = {"convert", "--json", (dir / "c.json").string(),
                                     (dir / "m.ply").string(), (dir / "out.ply").string()};
    if (*ascii) args.push_back(ascii);
    const auto r = runPointfan(args);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::ifstream in(dir / "c.json");
    const json j = json::parse(in);
    EXPECT_EQ(j.at("points"), 12);
    EXPECT_EQ(j.at("faces"), 2);
    for (const char* step : {"total", "read", "write"}) EXPECT_TRUE(j.at("seconds").contains(step)) << step;
    const auto back = pointcloud::readFile(dir / "out.ply");
    EXPECT_EQ(back.format, *ascii ? "ply-ascii" : "ply-binary-le");
    EXPECT_EQ(back.mesh.vertices.positions, m.vertices.positions);
    EXPECT_EQ(back.mesh.vertices.normals, m.vertices.normals);
    EXPECT_EQ(back.mesh.vertices.colors, m.vertices.colors);
    EXPECT_EQ(back.mesh.vertices.scalars.at(0).values, m.vertices.scalars.at(0).values);
    EXPECT_EQ(back.mesh.vertices.rangeGrid->pixelToPoint, m.vertices.rangeGrid->pixelToPoint);
    EXPECT_EQ(back.mesh.faces, m.faces);
  }
}

TEST(ConvertCommand, BetweenFormats) {
  TempDir dir;
  const TriangleMesh m = sampleMesh();
  pointcloud::writePly(dir / "m.ply", m);
  ASSERT_EQ(runPointfan({"convert", (dir / "m.ply").string(), (dir / "m.off").string()}).exitCode, 0);
  ASSERT_EQ(runPointfan({"convert", (dir / "m.off").string(), (dir / "back.ply").string()}).exitCode, 0);
  const auto viaOff = pointcloud::readFile(dir / "back.ply").mesh;
  EXPECT_EQ(viaOff.vertices.positions, m.vertices.positions);
  EXPECT_EQ(viaOff.vertices.normals, m.vertices.normals);
  EXPECT_EQ(viaOff.vertices.colors, m.vertices.colors);
  EXPECT_EQ(viaOff.faces, m.faces);
  ASSERT_EQ(runPointfan({"convert", (dir / "m.ply").string(), (dir / "m.xyz").string()}).exitCode, 0);
  const auto r = runPointfan({"info", "--json", "-", (dir / "m.xyz").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("points"), 12);
  EXPECT_EQ(j.at("faces"), 0);
  EXPECT_EQ(j.at("has_normals"), true);
  EXPECT_EQ(j.at("format"), "xyz");
}

TEST(IoCommandsStanford, InfoOnAScanShowsItsRangeGrid) {
  PF_REQUIRE_DATA(scan, sharedData("stanford-bunny/data/bun000.ply"));
  const auto r = runPointfan({"info", "--json", "-", scan.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("points"), 40256);  // stanford-bunny/PROVENANCE.md
  EXPECT_EQ(j.at("range_grid").at("cols"), 512);
  EXPECT_EQ(j.at("range_grid").at("rows"), 400);
  EXPECT_EQ(j.at("format"), "ply-ascii");
}

TEST(IoCommandsCgal, ConvertBunny00OffToPly) {
  PF_REQUIRE_DATA(bunny, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const auto r = runPointfan({"convert", "--json", "-", bunny.string(), (dir / "b.ply").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("points"), 37706);
  EXPECT_EQ(j.at("faces"), 75408);
  const auto back = pointcloud::readFile(dir / "b.ply");
  EXPECT_EQ(back.mesh.faces.size(), 75408u);
  EXPECT_EQ(back.mesh.vertices.positions, pointcloud::readFile(bunny).mesh.vertices.positions);
}

}  // namespace
}  // namespace pf::test
