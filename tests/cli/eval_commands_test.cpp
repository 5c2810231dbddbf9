// End-to-end tests of `pointfan scan`, `pointfan render` and `pointfan evaluate`.

#include "pointcloud/io.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

// A UV sphere (rings x segments), counter-clockwise from outside, with vertex normals.
pointcloud::TriangleMesh sphereMesh(double radius, int rings, int segments) {
  pointcloud::TriangleMesh mesh;
  auto& v = mesh.vertices;
  auto add = [&](const Eigen::Vector3d& n) {
    v.positions.push_back(radius * n);
    v.normals.push_back(n.cast<float>());
  };
  add({0, 0, 1});
  for (int r = 1; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double t = kPi * r / rings, p = 2 * kPi * s / segments;
      add({std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)});
    }
  }
  add({0, 0, -1});
  const auto south = std::uint32_t(v.positions.size() - 1);
  auto at = [&](int r, int s) { return std::uint32_t(1 + (r - 1) * segments + s % segments); };
  for (int s = 0; s < segments; ++s) mesh.faces.push_back({0, at(1, s), at(1, s + 1)});
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      mesh.faces.push_back({at(r, s), at(r + 1, s), at(r + 1, s + 1)});
      mesh.faces.push_back({at(r, s), at(r + 1, s + 1), at(r, s + 1)});
    }
  }
  for (int s = 0; s < segments; ++s)
    mesh.faces.push_back({at(rings - 1, s), south, at(rings - 1, s + 1)});
  return mesh;
}

nlohmann::json runJson(const std::vector<std::string>& args, int expectedCode = 0) {
  std::vector<std::string> all = args;
  all.push_back("--json");
  all.push_back("-");
  const RunResult r = runPointfan(all);
  EXPECT_EQ(r.exitCode, expectedCode) << r.err;
  if (r.exitCode != 0) return nlohmann::json::object();
  return nlohmann::json::parse(r.out);
}

class EvalCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    sphere = dir / "sphere.ply";
    pointcloud::writePly(sphere, sphereMesh(1.0, 24, 48));
  }
  TempDir dir;
  fs::path sphere;
};

TEST_F(EvalCommands, ScanWritesRangeGridScansAndConfs) {
  const fs::path out = dir / "scans";
  const auto j = runJson({"scan", sphere.string(), "--out", out.string(), "--views", "3", "--width",
                          "64", "--height", "48", "--noise", "0.001", "--pose-error-deg", "2",
                          "--pose-error-mm", "3", "--up", "z"});
  EXPECT_EQ(j.at("views"), 3);
  EXPECT_GT(j.at("points").get<int>(), 100);
  EXPECT_TRUE(j.at("seconds").contains("total"));
  for (const char* name : {"truth.conf", "scans.conf", "scan_000.ply", "scan_002.ply",
                           "scan_001-depth.png", "scan_001.json"}) {
    EXPECT_TRUE(fs::exists(out / name)) << name;
  }
  const auto scan = pointcloud::readFile(out / "scan_000.ply");
  ASSERT_TRUE(scan.mesh.vertices.rangeGrid);
  EXPECT_EQ(scan.mesh.vertices.rangeGrid->cols, 64);
  EXPECT_EQ(scan.mesh.vertices.rangeGrid->rows, 48);
  bool pinhole = false;
  for (const auto& c : scan.comments) pinhole |= c.find("pointfan_pinhole") != std::string::npos;
  EXPECT_TRUE(pinhole);
}

TEST_F(EvalCommands, RenderWritesEveryImageOfMeshesAndSplats) {
  const fs::path cloud = dir / "cloud.ply";
  pointcloud::writePly(cloud, sphereMesh(1.0, 24, 48).vertices);  // points with normals
  const fs::path out = dir / "images";
  const auto j = runJson({"render", sphere.string(), cloud.string(), "--out", out.string(),
                          "--views", "2", "--size", "32"});
  EXPECT_EQ(j.at("views"), 2);  // as asked: the ring
  EXPECT_EQ(j.at("extra_views"), nlohmann::json::array({"top", "bottom"}));
  // Every camera's images: 2 inputs x (2 ring + 2 extra views) x 4 kinds, named v00..v03.
  ASSERT_EQ(j.at("images").size(), 2u * 4u * 4u);
  EXPECT_NE(j.at("images").back().get<std::string>().find("-v03-"), std::string::npos);
  for (const auto& image : j.at("images")) EXPECT_TRUE(fs::exists(image.get<std::string>()));
  EXPECT_EQ(j.at("inputs")[1].at("as"), "splats");
}

TEST_F(EvalCommands, EvaluateSelfIsPerfectAndAMovedCopyWorseOnEveryMetric) {
  auto moved = sphereMesh(1.0, 24, 48);
  // 1 % of the bounding-box diagonal (2 sqrt 3).
  for (auto& p : moved.vertices.positions) p.x() += 0.01 * 2.0 * std::sqrt(3.0);
  pointcloud::writePly(dir / "moved.ply", moved);
  const fs::path out = dir / "eval";
  const auto j =
      runJson({"evaluate", "--reference", sphere.string(), "--candidate", "same=" + sphere.string(),
               "--candidate", "moved=" + (dir / "moved.ply").string(), "--out", out.string(),
               "--views", "3", "--size", "64", "--samples", "5000"});
  EXPECT_EQ(j.at("views"), 3);
  const auto& same = j.at("candidates").at("same");
  const auto& bad = j.at("candidates").at("moved");
  for (const char* key : {"psnr", "ssim", "depth_rmse", "normal_error_deg", "coverage",
                          "silhouette_iou", "chamfer", "hausdorff", "fscore"}) {
    EXPECT_TRUE(same.contains(key)) << key;
    EXPECT_TRUE(bad.contains(key)) << key;
  }
  EXPECT_EQ(same.at("psnr").get<double>(), j.at("psnr_cap_db").get<double>());
  EXPECT_NEAR(same.at("ssim").get<double>(), 1.0, 1e-6);
  EXPECT_EQ(same.at("depth_rmse").get<double>(), 0.0);
  EXPECT_EQ(same.at("coverage").get<double>(), 1.0);
  EXPECT_EQ(same.at("silhouette_iou").get<double>(), 1.0);
  EXPECT_LT(same.at("chamfer").get<double>(), 1e-9);
  EXPECT_EQ(same.at("fscore").get<double>(), 1.0);

  EXPECT_LT(bad.at("psnr").get<double>(), same.at("psnr").get<double>() - 10.0);
  EXPECT_LT(bad.at("ssim").get<double>(), same.at("ssim").get<double>());
  EXPECT_GT(bad.at("depth_rmse").get<double>(), 0.001);
  EXPECT_GT(bad.at("normal_error_deg").get<double>(), same.at("normal_error_deg").get<double>());
  EXPECT_LT(bad.at("coverage").get<double>(), 1.0);
  EXPECT_LT(bad.at("silhouette_iou").get<double>(), 1.0);
  EXPECT_GT(bad.at("chamfer").get<double>(), 0.005);
  EXPECT_GT(bad.at("hausdorff").get<double>(), 0.01);
  EXPECT_LT(bad.at("fscore").get<double>(), 1.0);

  for (const char* name :
       {"same-distances.ply", "moved-distances.ply", "moved-distances-histogram.png",
        "moved-v00-shaded.png", "moved-v02-depth-error.png", "reference-v01-shaded.png"}) {
    EXPECT_TRUE(fs::exists(out / name)) << name;
  }
  const auto distances = pointcloud::readPointCloud(out / "moved-distances.ply");
  const auto* field = distances.scalar("distance");
  ASSERT_NE(field, nullptr);
  EXPECT_EQ(field->values.size(), moved.vertices.size());
  EXPECT_TRUE(distances.hasColors());
}

TEST_F(EvalCommands, EvaluateRendersAPointCloudAsSplats) {
  const fs::path cloud = dir / "points.ply";
  pointcloud::writePly(cloud, sphereMesh(1.0, 48, 96).vertices);
  const auto j = runJson({"evaluate", "--reference", sphere.string(), "--candidate",
                          "points=" + cloud.string(), "--out", (dir / "e").string(), "--views", "2",
                          "--size", "48", "--samples", "2000"});
  const auto& c = j.at("candidates").at("points");
  EXPECT_EQ(c.at("rendered_as"), "splats");
  EXPECT_GT(c.at("coverage").get<double>(), 0.9);
}

TEST_F(EvalCommands, BadInputExitsWithTwoAndOneLine) {
  const fs::path out = dir / "never";
  auto expectBad = [&](const std::vector<std::string>& args, const std::string& needle) {
    const RunResult r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_NE(r.err.find("pointfan: error:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "output left behind";
  };
  expectBad({"evaluate", "--reference", (dir / "missing.ply").string(), "--candidate",
             "a=" + sphere.string(), "--out", out.string()},
            "missing.ply");
  expectBad({"evaluate", "--reference", sphere.string(), "--candidate", sphere.string(), "--out",
             out.string()},
            "NAME=FILE");
  const fs::path cloud = dir / "cloud.ply";
  pointcloud::writePly(cloud, sphereMesh(1.0, 8, 16).vertices);
  expectBad({"evaluate", "--reference", cloud.string(), "--candidate", "a=" + sphere.string(),
             "--out", out.string()},
            "no faces");
  expectBad({"scan", cloud.string(), "--out", out.string()}, "no faces");
  expectBad({"scan", sphere.string(), "--out", out.string(), "--up", "w"}, "--up");
  expectBad({"render", (dir / "nothing.off").string(), "--out", out.string()}, "nothing.off");
}

TEST_F(EvalCommands, EvaluateReportsTheTopologyOfMeshesAndTheNormalsOfEveryCandidate) {
  auto holed = sphereMesh(1.0, 24, 48);
  // The 48 faces around the north pole: their removal leaves one hole, a disc.
  holed.faces.erase(holed.faces.begin(), holed.faces.begin() + 48);
  pointcloud::writePly(dir / "holed.ply", holed);
  const fs::path cloud = dir / "points.ply";
  pointcloud::writePly(cloud, sphereMesh(1.0, 48, 96).vertices);
  const auto j =
      runJson({"evaluate", "--reference", sphere.string(), "--candidate", "same=" + sphere.string(),
               "--candidate", "holed=" + (dir / "holed.ply").string(), "--candidate",
               "points=" + cloud.string(), "--out", (dir / "e").string(), "--views", "2", "--size",
               "48", "--samples", "3000"});
  const auto& reference = j.at("reference_topology");
  EXPECT_EQ(reference.at("genus"), 0);
  const auto& same = j.at("candidates").at("same");
  const auto& t = same.at("topology");
  EXPECT_EQ(t.at("components"), 1);
  EXPECT_EQ(t.at("boundary_loops"), 0);
  EXPECT_EQ(t.at("nonmanifold_edges"), 0);
  EXPECT_EQ(t.at("nonmanifold_vertices"), 0);
  EXPECT_EQ(t.at("euler"), 2);
  EXPECT_EQ(t.at("genus"), 0);
  EXPECT_EQ(t.at("self_intersecting_share"), 0.0);
  // The candidate's samples lie on the reference's own faces.
  EXPECT_LT(same.at("normals").at("mean_deg").get<double>(), 0.1);
  const auto& h = j.at("candidates").at("holed").at("topology");
  EXPECT_EQ(h.at("boundary_loops"), 1);
  EXPECT_EQ(h.at("euler"), 1);
  EXPECT_FALSE(h.contains("genus")) << "genus is given for closed surfaces only";
  const auto& points = j.at("candidates").at("points");
  EXPECT_FALSE(points.contains("topology")) << "a point cloud has no surface topology";
  // Exact sphere normals against a 24 x 48 UV sphere's faces: within its facet angles.
  EXPECT_LT(points.at("normals").at("p95_deg").get<double>(), 10.0);
  EXPECT_GE(points.at("normals").at("p95_deg").get<double>(),
            points.at("normals").at("mean_deg").get<double>());
}

}  // namespace
}  // namespace pf::test
