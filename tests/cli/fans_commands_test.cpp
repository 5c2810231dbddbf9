// End-to-end tests of `pointfan fans`, `pointfan normals` and `pointfan sample`.

#include "tests/cli/run_pointfan.h"

#include "pointcloud/io.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
using pointcloud::PointCloud;

nlohmann::json parseJson(const RunResult& r) {
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

TEST(FansCommand, WritesAMeshWithNormalsAndTheFigures) {
  TempDir dir;
  const PointCloud s = sphere(3000, 1.0, Eigen::Vector3d::Zero(), 2, true);
  pointcloud::writePly(dir / "in.ply", s);
  const auto r = runPointfan({"fans", (dir / "in.ply").string(), "--out",
                              (dir / "out.ply").string(), "--k", "6", "--json", "-"});
  const auto j = parseJson(r);
  EXPECT_EQ(j["points"], 3000);
  for (const char* key :
       {"triangles", "triangles_before_dedup", "boundary_points", "components", "peak_rss_bytes"})
    EXPECT_TRUE(j.contains(key)) << key;
  for (const char* key :
       {"neighbourhoods", "normals", "orientation", "fans", "total", "read", "write"})
    EXPECT_TRUE(j["seconds"].contains(key)) << key;
  EXPECT_LE(j["triangles"].get<std::size_t>(), j["triangles_before_dedup"].get<std::size_t>());
  const pointcloud::TriangleMesh m = pointcloud::readMesh(dir / "out.ply");
  EXPECT_EQ(m.faces.size(), j["triangles"].get<std::size_t>());
  ASSERT_TRUE(m.vertices.hasNormals());
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    EXPECT_GT(m.vertices.normals[i].dot(s.normals[i]), 0.0f) << "oriented outward";
}

// --cover leaves out the fan triangles that better ones cover (pointcloud/fan_cover.h); the
// default, and --all-fans, keep every distinct fan triangle, from the same rings.
TEST(FansCommand, TriangleSetsSelectByDefaultCoverAndAll) {
  TempDir dir;
  pointcloud::writePly(dir / "in.ply", fibonacciSphere(3000));
  auto run = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args{"fans",   (dir / "in.ply").string(),
                                  "--out",  (dir / (name + ".ply")).string(),
                                  "--json", "-"};
    args.insert(args.end(), extra.begin(), extra.end());
    return parseJson(runPointfan(args));
  };
  const auto plain = run("plain", {});
  const auto select = run("select", {"--triangles", "select"});
  const auto near = run("near", {"--cover"});
  const auto cover = run("cover", {"--triangles", "cover"});
  const auto all = run("all", {"--all-fans"});
  const auto allByName = run("all2", {"--triangles", "all"});
  EXPECT_EQ(plain["triangle_set"], "select");
  EXPECT_EQ(near["triangle_set"], "cover");
  EXPECT_EQ(all["triangle_set"], "all");
  EXPECT_EQ(near["cover"], true);
  EXPECT_EQ(all["cover"], false);
  EXPECT_EQ(plain["cover"], false);
  EXPECT_EQ(plain["triangles"], select["triangles"]) << "the selection is the default";
  EXPECT_EQ(near["triangles"], cover["triangles"]);
  EXPECT_EQ(all["triangles"], allByName["triangles"]);
  constexpr double kMaxTrianglesPerPoint = 3.0;  // the bound
  EXPECT_LE(plain["triangles_per_point"].get<double>(), kMaxTrianglesPerPoint);
  EXPECT_LE(near["triangles_per_point"].get<double>(), kMaxTrianglesPerPoint);
  // On this even sampling both reach a closed triangulation (2 n - 4).
  EXPECT_LE(plain["triangles"].get<std::size_t>(), near["triangles"].get<std::size_t>());
  for (const auto* j : {&plain, &near}) {
    EXPECT_EQ(all["triangles"], (*j)["triangles_before_cover"]);
    EXPECT_EQ(all["boundary_points"], (*j)["boundary_points"]);
    EXPECT_EQ(all["triangles_before_dedup"], (*j)["triangles_before_dedup"]);
  }
  EXPECT_EQ(all["triangles"], all["triangles_before_cover"]);
  EXPECT_EQ(near["cover_dropped"].get<std::size_t>() + near["triangles"].get<std::size_t>(),
            all["triangles"].get<std::size_t>());
  EXPECT_GT(near["cover_dropped"].get<std::size_t>(), 0u);
  EXPECT_FALSE(all.contains("cover_dropped"));
  EXPECT_FALSE(all.contains("selection_greedy"));
  EXPECT_TRUE(near["seconds"].contains("cover"));
  EXPECT_TRUE(plain["seconds"].contains("selection"));
  EXPECT_EQ(
      plain["selection_greedy"].get<std::size_t>() + plain["selection_filled"].get<std::size_t>(),
      plain["triangles"].get<std::size_t>());
  const auto plainMesh = pointcloud::readMesh(dir / "plain.ply");
  const auto nearMesh = pointcloud::readMesh(dir / "near.ply");
  const auto allMesh = pointcloud::readMesh(dir / "all.ply");
  EXPECT_EQ(allMesh.faces.size(), all["triangles"].get<std::size_t>());
  EXPECT_EQ(nearMesh.faces.size(), near["triangles"].get<std::size_t>());
  EXPECT_EQ(plainMesh.faces.size(), plain["triangles"].get<std::size_t>());
  EXPECT_EQ(nearMesh.vertices.normals, allMesh.vertices.normals) << "the same normals";
  EXPECT_EQ(plainMesh.vertices.normals, allMesh.vertices.normals) << "the same normals";
  // Two sets at once, or an unknown one, is a usage error that writes nothing.
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--cover", "--all-fans"},
        std::vector<std::string>{"--triangles", "select", "--all-fans"},
        std::vector<std::string>{"--triangles", "cover", "--cover"},
        std::vector<std::string>{"--triangles", "some"}}) {
    std::vector<std::string> args{"fans", (dir / "in.ply").string(), "--out",
                                  (dir / "bad.ply").string()};
    args.insert(args.end(), bad.begin(), bad.end());
    const RunResult r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << bad.back() << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir / "bad.ply"));
  }
}

TEST(NormalsCommand, OrientsByMstOrTowardsAGivenScanner) {
  TempDir dir;
  pointcloud::writePly(dir / "grid.ply", planeGrid(12, 12));
  const auto mst = runPointfan(
      {"normals", (dir / "grid.ply").string(), "--out", (dir / "mst.ply").string(), "--json", "-"});
  const auto j = parseJson(mst);
  EXPECT_EQ(j["points"], 144);
  EXPECT_EQ(j["components"], 1);
  for (const auto& n : pointcloud::readPointCloud(dir / "mst.ply").normals) EXPECT_EQ(n.z(), 1.0f);

  const auto below =
      runPointfan({"normals", (dir / "grid.ply").string(), "--out", (dir / "below.ply").string(),
                   "--orient", "scanner", "--scanner", "5", "5", "-3"});
  ASSERT_EQ(below.exitCode, 0) << below.err;
  for (const auto& n : pointcloud::readPointCloud(dir / "below.ply").normals)
    EXPECT_EQ(n.z(), -1.0f);

  const auto none = runPointfan({"normals", (dir / "grid.ply").string(), "--out",
                                 (dir / "x.ply").string(), "--orient", "scanner"});
  EXPECT_EQ(none.exitCode, 2) << "no scanner position";
  EXPECT_EQ(none.err.rfind("pointfan: error: ", 0), 0u) << none.err;
  EXPECT_FALSE(fs::exists(dir / "x.ply"));
}

TEST(SampleCommand, SamplesTheRequestedPointsRepeatably) {
  TempDir dir;
  pointcloud::TriangleMesh m;
  m.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  pointcloud::writePly(dir / "tri.ply", m);
  const auto a = runPointfan({"sample", (dir / "tri.ply").string(), "--points", "500", "--out",
                              (dir / "a.ply").string(), "--seed", "7", "--json", "-"});
  const auto j = parseJson(a);
  EXPECT_EQ(j["points"], 500);
  EXPECT_TRUE(j["seconds"].contains("total"));
  const auto b = runPointfan({"sample", (dir / "tri.ply").string(), "--points", "500", "--out",
                              (dir / "b.ply").string(), "--seed", "7"});
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const PointCloud pa = pointcloud::readPointCloud(dir / "a.ply");
  EXPECT_EQ(pa.positions, pointcloud::readPointCloud(dir / "b.ply").positions);
  ASSERT_TRUE(pa.hasNormals());
  for (const auto& n : pa.normals) EXPECT_EQ(n, Eigen::Vector3f(0, 0, 1));

  pointcloud::writePly(dir / "cloud.ply", planeGrid(3, 3));
  const auto noFaces = runPointfan({"sample", (dir / "cloud.ply").string(), "--points", "10",
                                    "--out", (dir / "c.ply").string()});
  EXPECT_EQ(noFaces.exitCode, 2);
  EXPECT_FALSE(fs::exists(dir / "c.ply"));
}

TEST(FansCommand, BadInputExitsTwoAndLeavesNoOutput) {
  TempDir dir;
  pointcloud::writePly(dir / "in.ply", planeGrid(5, 5));
  const std::string in = (dir / "in.ply").string(), out = (dir / "out.ply").string();
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"fans", in, "--out", out, "--k", "2"},
        {"fans", in, "--out", out, "--max-angle-deg", "180"},
        {"fans", in, "--out", out, "--candidates", "4"},
        {"fans", (dir / "missing.ply").string(), "--out", out},
        {"fans", in, "--out", (dir / "no-such-folder" / "out.ply").string()},
        {"fans", in, "--out", in}}) {
    const auto r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << args.back() << ": " << r.err;
    EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_EQ(pointcloud::readPointCloud(in).size(), 25u) << "the input is untouched";
}

// fans, normals and smooth share one definition of the neighbourhood options: the same
// values are refused with the core's words (pointcloud::validate), which the Python module
// shows too (tests/python/test_module.py), before the input is read.
TEST(FansCommand, NeighbourhoodOptionsAreRefusedWithTheCoresWords) {
  TempDir dir;
  pointcloud::writePly(dir / "in.ply", planeGrid(5, 5));
  const std::string in = (dir / "in.ply").string(), out = (dir / "out.ply").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--k", "300"}, "k = 300: must be 3 to 255"},
      {{"--k", "2"}, "k = 2: must be 3 to 255"},
      {{"--candidates", "8"},
       "candidates = 8: must exceed k = 8 and be at most 1024 (or 0 for 3k)"},
      {{"--k", "6", "--candidates", "2000"},
       "candidates = 2000: must exceed k = 6 and be at most 1024 (or 0 for 3k)"},
      {{"--max-angle-deg", "180"}, "max angle = 180 degrees: must lie strictly between 0 and 180"},
      {{"--max-angle-deg", "-5"}, "max angle = -5 degrees: must lie strictly between 0 and 180"},
  };
  for (const std::string command : {"fans", "normals", "smooth"}) {
    for (const auto& [options, message] : cases) {
      std::vector<std::string> args = {command, in, "--out", out};
      args.insert(args.end(), options.begin(), options.end());
      const auto r = runPointfan(args);
      EXPECT_EQ(r.exitCode, 2) << command << " " << options.front() << ": " << r.err;
      EXPECT_EQ(r.err, "pointfan: error: " + message + "\n") << command;
      EXPECT_FALSE(fs::exists(out));
    }
    // The limits themselves are accepted.
    const auto r = runPointfan({command, in, "--out", out, "--k", "3", "--candidates", "1024",
                                "--max-angle-deg", "179", "--quiet"});
    EXPECT_EQ(r.exitCode, 0) << command << ": " << r.err;
    fs::remove(out);
  }
  // The options are checked first, before the input and output paths, by all three.
  for (const std::string command : {"fans", "normals", "smooth"}) {
    const auto r =
        runPointfan({command, (dir / "missing.ply").string(), "--out", out, "--k", "300"});
    EXPECT_EQ(r.err, "pointfan: error: k = 300: must be 3 to 255\n") << command;
  }
}

TEST(FansCommand, DegenerateInputsGiveDefinedResults) {
  TempDir dir;
  PointCloud same;
  same.positions.assign(5, Eigen::Vector3d(1, 1, 1));
  pointcloud::writePly(dir / "same.ply", same);
  const auto r = runPointfan(
      {"fans", (dir / "same.ply").string(), "--out", (dir / "out.ply").string(), "--json", "-"});
  const auto j = parseJson(r);
  EXPECT_EQ(j["triangles"], 0);
  EXPECT_EQ(j["boundary_points"], 5);
}

}  // namespace
}  // namespace pf::test
