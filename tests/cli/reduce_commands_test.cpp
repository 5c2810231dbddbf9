// `pointfan reduce` and `pointfan refine` end to end: JSON keys, the .pfh round trip through the
// program, refinement by a factor, and the usage errors (exit 2, one line, no output left).

#include "tests/cli/run_pointfan.h"

#include "pointcloud/io.h"
#include "pointcloud/refinement.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace pf::test {
namespace {

// Positions travel as doubles in PLY and .pfh; reinsertion repeats the same arithmetic.
constexpr double kRestoreTolerance = 1e-9;

nlohmann::json jsonOf(const RunResult& r) {
  return nlohmann::json::parse(r.out);
}

void expectUsageError(const RunResult& r) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
}

class ReduceCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    cloud_ = sphere(2000, 1.0, Eigen::Vector3d(0.5, 0, 0), 3, true);
    pointcloud::writePly(dir_ / "in.ply", cloud_);
  }
  TempDir dir_;
  pointcloud::PointCloud cloud_;
};

TEST_F(ReduceCommands, ReduceWritesCloudHierarchyAndFigures) {
  const auto r = runPointfan({"reduce", (dir_ / "in.ply").string(), "--out",
                              (dir_ / "out.ply").string(), "--keep", "0.25", "--hierarchy",
                              (dir_ / "h.pfh").string(), "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = jsonOf(r);
  EXPECT_EQ(j["points_in"], 2000);
  EXPECT_EQ(j["points_out"], 500);
  EXPECT_TRUE(j["seconds"].contains("total"));
  EXPECT_EQ(j["records"], 1500);
  const auto out = pointcloud::readPointCloud(dir_ / "out.ply");
  EXPECT_EQ(out.size(), 500u);
  EXPECT_TRUE(out.hasNormals());

  // Back to every point.
  const auto full = runPointfan({"refine", (dir_ / "h.pfh").string(), "--out",
                                 (dir_ / "full.ply").string(), "--json", "-", "--quiet"});
  ASSERT_EQ(full.exitCode, 0) << full.err;
  const auto jf = jsonOf(full);
  EXPECT_EQ(jf["points_in"], 500);
  EXPECT_EQ(jf["points_out"], 2000);
  EXPECT_TRUE(jf["seconds"].contains("total"));
  const auto back = pointcloud::readPointCloud(dir_ / "full.ply");
  ASSERT_EQ(back.size(), cloud_.size());
  for (std::size_t i = 0; i < back.size(); ++i)
    EXPECT_LT((back.positions[i] - cloud_.positions[i]).norm(), kRestoreTolerance) << i;

  // Half of the points.
  const auto half = runPointfan({"refine", (dir_ / "h.pfh").string(), "--out",
                                 (dir_ / "half.ply").string(), "--level", "0.5", "--json", "-"});
  ASSERT_EQ(half.exitCode, 0) << half.err;
  EXPECT_EQ(jsonOf(half)["points_out"], 1000);
}

// Both ring kinds through the program: the JSON names them, the PLY comment names angle rings,
// and a hierarchy of angle rings reinserts every point.
TEST_F(ReduceCommands, RingsAreNamedAndAngleRingsRoundTrip) {
  const std::string in = (dir_ / "in.ply").string();
  const auto def = runPointfan({"reduce", in, "--out", (dir_ / "d.ply").string(), "--keep", "0.5",
                                "--json", "-", "--quiet"});
  ASSERT_EQ(def.exitCode, 0) << def.err;
  const std::string byDefault = jsonOf(def)["rings"];
  EXPECT_TRUE(byDefault == "angle" || byDefault == "nearest") << byDefault;
  for (const std::string rings : {"angle", "nearest"}) {
    const auto r = runPointfan({"reduce", in, "--out", (dir_ / (rings + ".ply")).string(), "--keep",
                                "0.3", "--rings", rings, "--hierarchy",
                                (dir_ / (rings + ".pfh")).string(), "--json", "-", "--quiet"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(jsonOf(r)["rings"], rings);
    EXPECT_EQ(jsonOf(r)["points_out"], 600);
    const auto full = runPointfan({"refine", (dir_ / (rings + ".pfh")).string(), "--out",
                                   (dir_ / (rings + "-full.ply")).string(), "--quiet"});
    ASSERT_EQ(full.exitCode, 0) << full.err;
    const auto back = pointcloud::readPointCloud(dir_ / (rings + "-full.ply"));
    ASSERT_EQ(back.size(), cloud_.size());
    for (std::size_t i = 0; i < back.size(); ++i)
      ASSERT_LT((back.positions[i] - cloud_.positions[i]).norm(), kRestoreTolerance) << i;
  }
  // Different rings, different reductions.
  EXPECT_NE(pointcloud::readPointCloud(dir_ / "angle.ply").positions,
            pointcloud::readPointCloud(dir_ / "nearest.ply").positions);
}

TEST_F(ReduceCommands, PointsAndWeights) {
  const auto r =
      runPointfan({"reduce", (dir_ / "in.ply").string(), "--out", (dir_ / "out.ply").string(),
                   "--points", "123", "--weights", "d=1", "--measure", "--json", "-"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = jsonOf(r);
  EXPECT_EQ(j["points_out"], 123);
  EXPECT_EQ(j["weights"]["p"], 0.0);
  EXPECT_GT(j["fan_distance_mean"].get<double>(), 0.0);
}

TEST_F(ReduceCommands, RefineByFactor) {
  const auto r = runPointfan({"refine", (dir_ / "in.ply").string(), "--factor", "3", "--out",
                              (dir_ / "dense.ply").string(), "--json", "-"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = jsonOf(r);
  EXPECT_EQ(j["points_in"], 2000);
  EXPECT_EQ(j["points_out"], 6000);
  EXPECT_TRUE(j["seconds"].contains("total"));
  EXPECT_EQ(pointcloud::readPointCloud(dir_ / "dense.ply").size(), 6000u);
}

// refine --rings: the JSON and the PLY comment name the kind (the default is RefinementOptions'),
// the kinds give different clouds, and a bad kind or a k too small for angle rings is a usage
// error that leaves no output.
TEST_F(ReduceCommands, RefineRingsAreNamedAndBadKindsRefused) {
  const std::string in = (dir_ / "in.ply").string();
  const auto def = runPointfan({"refine", in, "--factor", "2", "--out",
                                (dir_ / "default.ply").string(), "--json", "-", "--quiet"});
  ASSERT_EQ(def.exitCode, 0) << def.err;
  EXPECT_EQ(jsonOf(def)["rings"], pointcloud::ringsName(pointcloud::RefinementOptions{}.rings));
  for (const std::string rings : {"angle", "nearest"}) {
    const auto r = runPointfan({"refine", in, "--factor", "2", "--rings", rings, "--out",
                                (dir_ / (rings + ".ply")).string(), "--json", "-", "--quiet"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = jsonOf(r);
    EXPECT_EQ(j["rings"], rings);
    EXPECT_EQ(j["points_out"], 4000);
    EXPECT_GT(j["ring_updates"].get<int>(), 2000);
    const std::string text = readText(dir_ / (rings + ".ply"));
    EXPECT_NE(text.find("rings=" + rings), std::string::npos);
  }
  EXPECT_NE(pointcloud::readPointCloud(dir_ / "angle.ply").positions,
            pointcloud::readPointCloud(dir_ / "nearest.ply").positions);
  const std::string out = (dir_ / "bad.ply").string();
  const auto bad = runPointfan({"refine", in, "--factor", "2", "--rings", "knn", "--out", out});
  expectUsageError(bad);
  EXPECT_NE(bad.err.find("rings = knn: must be angle or nearest"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.err.find('\n'), bad.err.size() - 1) << "one line: " << bad.err;
  const auto k =
      runPointfan({"refine", in, "--factor", "2", "--rings", "angle", "--k", "2", "--out", out});
  expectUsageError(k);
  EXPECT_NE(k.err.find("with angle rings"), std::string::npos) << k.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(ReduceCommands, TruncatedHierarchyGivesACoarserLevelWithAWarning) {
  ASSERT_EQ(runPointfan({"reduce", (dir_ / "in.ply").string(), "--out", (dir_ / "out.ply").string(),
                         "--keep", "0.5", "--hierarchy", (dir_ / "h.pfh").string()})
                .exitCode,
            0);
  const auto size = std::filesystem::file_size(dir_ / "h.pfh");
  std::filesystem::resize_file(dir_ / "h.pfh", size - size / 4 - 3);
  const auto r = runPointfan(
      {"refine", (dir_ / "h.pfh").string(), "--out", (dir_ / "part.ply").string(), "--json", "-"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  const auto j = jsonOf(r);
  EXPECT_GT(j["records_missing"].get<int>(), 0);
  EXPECT_LT(j["points_out"].get<int>(), 2000);
  EXPECT_GT(j["points_out"].get<int>(), 1000);
  // Truncated inside the header: an error, nothing written.
  std::filesystem::resize_file(dir_ / "h.pfh", 10);
  const auto bad =
      runPointfan({"refine", (dir_ / "h.pfh").string(), "--out", (dir_ / "none.ply").string()});
  expectUsageError(bad);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "none.ply"));
}

TEST_F(ReduceCommands, UsageErrors) {
  const std::string in = (dir_ / "in.ply").string(), out = (dir_ / "x.ply").string();
  expectUsageError(runPointfan({"reduce", in, "--out", out}));  // neither --keep nor --points
  expectUsageError(runPointfan({"reduce", in, "--out", out, "--keep", "0.5", "--points", "3"}));
  expectUsageError(runPointfan({"reduce", in, "--out", out, "--keep", "1.5"}));
  expectUsageError(runPointfan({"reduce", in, "--out", out, "--points", "999999"}));
  const auto w = runPointfan({"reduce", in, "--out", out, "--keep", "0.5", "--weights", "q=1"});
  expectUsageError(w);
  EXPECT_EQ(w.err.find('\n'), w.err.size() - 1) << "one line: " << w.err;
  expectUsageError(
      runPointfan({"reduce", (dir_ / "missing.ply").string(), "--out", out, "--keep", "0.5"}));
  const auto rings = runPointfan({"reduce", in, "--out", out, "--keep", "0.5", "--rings", "knn"});
  expectUsageError(rings);
  EXPECT_NE(rings.err.find("rings = knn: must be angle or nearest"), std::string::npos)
      << rings.err;
  const auto k =
      runPointfan({"reduce", in, "--out", out, "--keep", "0.5", "--rings", "angle", "--k", "2"});
  expectUsageError(k);
  EXPECT_NE(k.err.find("with angle rings"), std::string::npos) << k.err;
  expectUsageError(runPointfan({"refine", in, "--out", out}));  // no --factor
  expectUsageError(runPointfan({"refine", in, "--out", out, "--factor", "20"}));
  expectUsageError(runPointfan({"refine", in, "--out", out, "--level", "0.5"}));
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace pf::test
