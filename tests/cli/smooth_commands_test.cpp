// End-to-end: `pointfan smooth` — the JSON keys of CLI.md, the operators, attributes kept, a
// mesh keeps its faces, bad input and usage errors exit 2 and leave no output behind.

#include "pointcloud/io.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

// A unit sphere with Gaussian noise of 1 % of the radius, with colours.
pointcloud::PointCloud noisySphere(std::size_t n) {
  pointcloud::PointCloud c = sphere(n, 1.0, Eigen::Vector3d::Zero(), 5);
  std::mt19937_64 rng(6);
  std::normal_distribution<double> g(0.0, 0.01);
  for (auto& p : c.positions) p += Eigen::Vector3d(g(rng), g(rng), g(rng));
  c.colors.assign(n, Eigen::Vector3f(1.0f, 0.0f, 0.5f));
  return c;
}

double rmsToUnitSphere(const std::vector<Eigen::Vector3d>& points) {
  double s = 0;
  for (const auto& p : points) s += (p.norm() - 1.0) * (p.norm() - 1.0);
  return std::sqrt(s / double(points.size()));
}

TEST(SmoothCommand, WritesTheSmoothedCloudAndTheJsonKeys) {
  TempDir tmp;
  const auto in = tmp / "noisy.ply";
  const auto cloud = noisySphere(4000);
  pointcloud::writePly(in, cloud);
  for (const std::string op : {"linsen", "taubin", "laplace", "geometric"}) {
    const auto out = tmp / (op + ".ply");
    const auto r = runPointfan({"smooth", in.string(), "--out", out.string(), "--operator", op,
                                "--iterations", "5", "--json", "-", "--quiet"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = stdoutJson(r);
    EXPECT_EQ(j["points"].get<std::size_t>(), cloud.size());
    EXPECT_EQ(j["iterations"].get<int>(), 5);
    EXPECT_GT(j["mean_displacement"].get<double>(), 0.0);
    EXPECT_EQ(j["operator"].get<std::string>(), op);
    for (const char* key : {"total", "read", "neighbourhoods", "smoothing", "write"})
      EXPECT_TRUE(j["seconds"].contains(key)) << key;
    EXPECT_EQ(j.contains("fallbacks"), op == "linsen" || op == "geometric");
    const auto smoothed = pointcloud::readPointCloud(out);
    ASSERT_EQ(smoothed.size(), cloud.size());
    EXPECT_TRUE(smoothed.hasColors()) << "attributes are kept";
    if (op == "laplace") {
      // Plain Laplacian smoothing shrinks: the mean radius drops (its noise gain is lost to it).
      double before = 0, after = 0;
      for (const auto& p : cloud.positions) before += p.norm();
      for (const auto& p : smoothed.positions) after += p.norm();
      EXPECT_LT(after, before);
    } else {
      // lambda|mu removes some of the noise in 5 iterations (the weaker, the geometric
      // operator, a fifth of it on this random sampling; see smoothing_test.cpp).
      EXPECT_LT(rmsToUnitSphere(smoothed.positions), 0.95 * rmsToUnitSphere(cloud.positions)) << op;
    }
  }
}

TEST(SmoothCommand, ZeroIterationsCopyThePositions) {
  TempDir tmp;
  const auto in = tmp / "noisy.ply";
  const auto cloud = noisySphere(500);
  pointcloud::writePly(in, cloud);
  const auto out = tmp / "same.ply";
  const auto r = runPointfan({"smooth", in.string(), "--out", out.string(), "--iterations", "0",
                              "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(stdoutJson(r)["mean_displacement"].get<double>(), 0.0);
  EXPECT_EQ(pointcloud::readPointCloud(out).positions, cloud.positions);
}

TEST(SmoothCommand, AMeshKeepsItsFaces) {
  PF_REQUIRE_DATA(bunny, defaultData("meshes/bunny00.off"));
  TempDir tmp;
  const auto out = tmp / "bunny.ply";
  const auto r = runPointfan({"smooth", bunny.string(), "--out", out.string(), "--iterations", "2",
                              "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto original = pointcloud::readMesh(bunny);
  const auto smoothed = pointcloud::readMesh(out);
  EXPECT_EQ(smoothed.vertices.size(), original.vertices.size());
  EXPECT_EQ(smoothed.faces, original.faces);
}

TEST(SmoothCommand, BadInputExitsTwoAndWritesNothing) {
  TempDir tmp;
  const auto out = tmp / "out.ply";
  auto expectBad = [&](const std::vector<std::string>& args, const std::string& what) {
    const auto r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << what << ": " << r.err;
    EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << what << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << what;
  };
  expectBad({"smooth", (tmp / "missing.ply").string(), "--out", out.string()}, "missing input");

  const auto few = tmp / "few.ply";
  pointcloud::writePly(few, planeGrid(2, 3));  // 6 points, k = 8 needs 9
  expectBad({"smooth", few.string(), "--out", out.string()}, "too few points");

  const auto in = tmp / "noisy.ply";
  pointcloud::writePly(in, noisySphere(300));
  expectBad({"smooth", in.string(), "--out", out.string(), "--operator", "bogus"},
            "unknown operator");
  expectBad({"smooth", in.string(), "--out", out.string(), "--iterations", "-1"},
            "negative iterations");
  expectBad({"smooth", in.string(), "--out", out.string(), "--lambda", "0"}, "lambda 0");
  expectBad({"smooth", in.string(), "--out", out.string(), "--k", "2"}, "k 2");
  expectBad({"smooth", in.string()}, "no --out");
  expectBad({"smooth", in.string(), "--out", (tmp / "no-such-dir" / "x.ply").string()},
            "missing output folder");
  expectBad({"smooth", in.string(), "--out", in.string()}, "output is the input");
}

// The smoothing options are refused with the core's words (pointcloud::validate), as the
// Python module refuses them (tests/python/test_module.py); the neighbourhood options are
// tested for all three commands in fans_commands_test.cpp.
TEST(SmoothCommand, OptionsAreRefusedWithTheCoresWords) {
  TempDir tmp;
  const auto in = tmp / "noisy.ply", out = tmp / "out.ply";
  pointcloud::writePly(in, noisySphere(300));
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--iterations", "-1"}, "iterations = -1: must be >= 0"},
      {{"--lambda", "0"}, "lambda = 0: must be a finite number > 0"},
      {{"--lambda", "-0.25"}, "lambda = -0.25: must be a finite number > 0"},
      {{"--rebuild-every", "-3"}, "rebuild every = -3: must be >= 0 (0 = once at the start)"},
      {{"--k", "300"}, "k = 300: must be 3 to 255"},
  };
  for (const auto& [options, message] : cases) {
    std::vector<std::string> args = {"smooth", in.string(), "--out", out.string()};
    args.insert(args.end(), options.begin(), options.end());
    const auto r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << options.front() << ": " << r.err;
    EXPECT_EQ(r.err, "pointfan: error: " + message + "\n");
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(SmoothCommand, NonFiniteCoordinatesAreRefusedOrDropped) {
  TempDir tmp;
  const auto in = tmp / "nan.xyz";
  {
    std::ofstream f(in);
    const auto cloud = noisySphere(200);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (i == 17) {
        f << "nan 0 0\n";
      } else {
        f << cloud.positions[i].x() << " " << cloud.positions[i].y() << " "
          << cloud.positions[i].z() << "\n";
      }
    }
  }
  const auto out = tmp / "out.ply";
  const auto refused = runPointfan({"smooth", in.string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(refused.exitCode, 2) << refused.err;
  EXPECT_FALSE(fs::exists(out));
  const auto dropped = runPointfan(
      {"smooth", in.string(), "--out", out.string(), "--drop-invalid", "--json", "-", "--quiet"});
  ASSERT_EQ(dropped.exitCode, 0) << dropped.err;
  const auto j = stdoutJson(dropped);
  EXPECT_EQ(j["dropped"].get<std::size_t>(), 1u);
  EXPECT_EQ(j["points"].get<std::size_t>(), 199u);
}

}  // namespace
}  // namespace pf::test
