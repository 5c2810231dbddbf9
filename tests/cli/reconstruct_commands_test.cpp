// End-to-end: `pointfan reconstruct` — every point-cloud method on a sampled sphere writes a
// mesh near the sphere with the JSON keys of CLI.md; bad input and usage exit 2 with one line
// naming the problem and leave no output behind.

#include "pointcloud/io.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

// A reconstruction of a unit sphere sampled with 3,000 points (spacing about 0.065) lies within
// a few spacings of it wherever it has vertices; 0.1 is 1.5 spacings.
constexpr double kSphereTolerance = 0.1;

bool folderHoldsOnly(const fs::path& dir, const std::vector<std::string>& names) {
  std::size_t count = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++count;
    if (std::find(names.begin(), names.end(), e.path().filename().string()) == names.end())
      return false;
  }
  return count == names.size();
}

TEST(ReconstructCommand, EveryMethodGivesAMeshNearTheSphere) {
  TempDir tmp;
  const auto in = tmp / "sphere.ply";
  pointcloud::writePly(in, fibonacciSphere(3000));
  for (const std::string method :
       {"cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3", "pcl-hoppe", "open3d-bpa"}) {
    SCOPED_TRACE(method);
    const auto out = tmp / (method + ".ply");
    const auto r = runPointfan({"reconstruct", in.string(), "--method", method, "--out",
                                out.string(), "--json", "-", "--quiet"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = stdoutJson(r);
    EXPECT_EQ(j["method"].get<std::string>(), method);
    EXPECT_EQ(j["points"].get<std::size_t>(), 3000u);
    EXPECT_TRUE(j["seconds"].contains("total"));
    if (method == "cgal-delaunay") {
      EXPECT_TRUE(j["seconds"].contains("delaunay"));
    }
    EXPECT_TRUE(j.contains("parameters"));
    const auto mesh = pointcloud::readMesh(out);
    EXPECT_EQ(mesh.vertices.size(), j["vertices"].get<std::size_t>());
    EXPECT_EQ(mesh.faces.size(), j["faces"].get<std::size_t>());
    EXPECT_GT(mesh.faces.size(), 1000u);
    double worst = 0;
    for (const auto& p : mesh.vertices.positions) worst = std::max(worst, std::abs(p.norm() - 1));
    EXPECT_LT(worst, kSphereTolerance);
  }
}

// --settings picks the library's defaults or the matched resolution; an option given beside it
// overrides that one parameter and is listed; the JSON keeps the accounts of the seconds apart.
TEST(ReconstructCommand, SettingsAreNamedOverridableAndTheSecondsAccountedApart) {
  TempDir tmp;
  const auto in = tmp / "sphere.ply";
  pointcloud::writePly(in, fibonacciSphere(3000));
  auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"reconstruct", in.string(), "--method",
                                     "pcl-hoppe",   "--out",     (tmp / "hoppe.ply").string(),
                                     "--json",      "-",         "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    return runPointfan(args);
  };
  const auto defaults = run({"--settings", "defaults"});
  ASSERT_EQ(defaults.exitCode, 0) << defaults.err;
  const auto d = stdoutJson(defaults);
  EXPECT_EQ(d["settings"], "defaults");
  EXPECT_EQ(d["parameters"]["hoppe_grid_x"], 32.0);  // PCL's MarchingCubes default
  for (const char* key : {"library", "conversion", "spacing", "cleanup", "total"})
    EXPECT_TRUE(d["seconds"].contains(key)) << key;
  EXPECT_LT(d["seconds"]["library"].get<double>(), d["seconds"]["total"].get<double>());

  const auto matched = run({});
  ASSERT_EQ(matched.exitCode, 0) << matched.err;
  const auto m = stdoutJson(matched);
  EXPECT_EQ(m["settings"], "matched");
  EXPECT_NEAR(m["parameters"]["hoppe_voxel_spacings"].get<double>(), 1.5, 1e-9);

  const auto overridden = run({"--settings", "defaults", "--hoppe-voxel", "0.1"});
  ASSERT_EQ(overridden.exitCode, 0) << overridden.err;
  const auto o = stdoutJson(overridden);
  EXPECT_EQ(o["overrides"], nlohmann::json::array({"--hoppe-voxel"}));
  EXPECT_EQ(o["parameters"]["hoppe_voxel"], 0.1);

  const auto bad = run({"--settings", "default"});
  EXPECT_EQ(bad.exitCode, 2);
}

TEST(ReconstructCommand, BadInputExitsTwoAndWritesNothing) {
  TempDir tmp;
  const auto in = tmp / "sphere.ply";
  pointcloud::writePly(in, fibonacciSphere(500));
  const auto out = tmp / "out.ply";
  struct Case {
    std::vector<std::string> args;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {{"reconstruct", (tmp / "missing.ply").string(), "--method", "pcl-gp3", "--out",
        out.string()},
       "missing.ply"},
      {{"reconstruct", in.string(), "--method", "marching-squares", "--out", out.string()},
       "marching-squares"},
      {{"reconstruct", in.string(), "--method", "open3d-tsdf", "--out", out.string()}, ".conf"},
      {{"reconstruct", in.string(), "--method", "pcl-gp3", "--out",
        (tmp / "no" / "such" / "out.ply").string()},
       "does not exist"},
  };
  for (const auto& c : cases) {
    const auto r = runPointfan(c.args);
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_NE(r.err.find("pointfan: error:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_TRUE(folderHoldsOnly(tmp.path(), {"sphere.ply"})) << r.err;
  }
}

TEST(ReconstructCommand, TooFewPointsIsRefused) {
  TempDir tmp;
  const auto in = tmp / "three.xyz";
  std::ofstream(in) << "0 0 0\n1 0 0\n0 1 0\n";
  const auto out = tmp / "out.ply";
  const auto r =
      runPointfan({"reconstruct", in.string(), "--method", "cgal-delaunay", "--out", out.string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("three.xyz"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace pf::test
