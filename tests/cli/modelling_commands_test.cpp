// `pointfan edit`, `pointfan filter` and `pointfan csg` end to end: JSON keys of CLI.md, the
// results against what the library's analytic tests guarantee, and the usage errors (exit 2,
// one line naming the file, no output left behind).

#include "tests/cli/run_pointfan.h"

#include "pointcloud/io.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace pf::test {
namespace {

// Positions travel as doubles in PLY and .pfh; an identity edit repeats the same arithmetic.
constexpr double kRestoreTolerance = 1e-9;
// A rigid edit recomputes the detail frames from moved coordinates (see editing_test.cpp).
constexpr double kRigidTolerance = 1e-8;

nlohmann::json jsonOf(const RunResult& r) {
  return nlohmann::json::parse(r.out);
}

void expectUsageError(const RunResult& r, const std::string& mentions) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(mentions), std::string::npos) << r.err;
}

class ModellingCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    cloud_ = fibonacciSphere(2000, 1.0, Eigen::Vector3d(0.5, 0, 0), true);
    pointcloud::writePly(dir_ / "a.ply", cloud_);
    pointcloud::writePly(dir_ / "b.ply", fibonacciSphere(1500, 0.8, Eigen::Vector3d(1.2, 0, 0)));
    std::ofstream(dir_ / "id.json") << R"({"transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})";
    std::ofstream(dir_ / "shift.json") << R"({"transform": [1,0,0,2, 0,1,0,0, 0,0,1,0, 0,0,0,1]})";
    std::ofstream(dir_ / "bad.json") << R"({"rotation": {"axis": [0,0,1], "angle": "big"}})";
  }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  TempDir dir_;
  pointcloud::PointCloud cloud_;
};

TEST_F(ModellingCommands, EditWritesTheEditedCloudAndFigures) {
  auto r = runPointfan({"edit", p("a.ply"), "--level", "0.1", "--edit", p("id.json"), "--out",
                        p("same.ply"), "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = jsonOf(r);
  EXPECT_EQ(j["points_in"], 2000);
  EXPECT_EQ(j["points_out"], 2000);
  EXPECT_TRUE(j["seconds"].contains("total"));
  const auto same = pointcloud::readPointCloud(dir_ / "same.ply");
  ASSERT_EQ(same.size(), cloud_.size());
  for (std::size_t i = 0; i < same.size(); ++i)
    EXPECT_LT((same.positions[i] - cloud_.positions[i]).norm(), kRestoreTolerance) << i;

  // Two edits in order: identity, then a shift of the whole level: the cloud moves by 2 in x.
  r = runPointfan({"edit", p("a.ply"), "--level", "0.1", "--edit", p("id.json"), "--edit",
                   p("shift.json"), "--out", p("moved.ply"), "--json", "-"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  j = jsonOf(r);
  EXPECT_EQ(j["moved_points"], j["level_points"]);
  const auto moved = pointcloud::readPointCloud(dir_ / "moved.ply");
  ASSERT_EQ(moved.size(), cloud_.size());
  for (std::size_t i = 0; i < moved.size(); ++i)
    EXPECT_LT((moved.positions[i] - cloud_.positions[i] - Eigen::Vector3d(2, 0, 0)).norm(),
              kRigidTolerance);
}

TEST_F(ModellingCommands, FilterOnAHierarchy) {
  auto r = runPointfan({"reduce", p("a.ply"), "--out", p("coarse.ply"), "--keep", "0.1",
                        "--hierarchy", p("h.pfh"), "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const std::vector<std::string>& how : {std::vector<std::string>{"--low-pass", "0.5"},
                                              {"--stop-band", "0.2:0.6"},
                                              {"--enhance", "1.5"},
                                              {"--enhance", "2", "--band", "0.5:1"},
                                              {"--low-pass", "1"}}) {
    std::vector<std::string> args = {"filter", p("h.pfh"), "--out", p("f.ply"), "--json", "-"};
    args.insert(args.end(), how.begin(), how.end());
    r = runPointfan(args);
    ASSERT_EQ(r.exitCode, 0) << how[0] << " " << r.err;
    const auto j = jsonOf(r);
    EXPECT_EQ(j["points_out"], 2000);
    EXPECT_TRUE(j["seconds"].contains("total"));
  }
  // The low pass at 1 keeps every detail: the original.
  const auto back = pointcloud::readPointCloud(dir_ / "f.ply");
  ASSERT_EQ(back.size(), cloud_.size());
  for (std::size_t i = 0; i < back.size(); ++i)
    EXPECT_LT((back.positions[i] - cloud_.positions[i]).norm(), kRestoreTolerance);
}

TEST_F(ModellingCommands, CsgOperations) {
  // Both classifiers (--classifier), and the default, which the JSON names.
  for (const std::string classifier : {"", "tree", "rays"}) {
    std::size_t counts[3];
    int k = 0;
    for (const std::string op : {"union", "intersection", "difference"}) {
      std::vector<std::string> args = {
          "csg",    p("a.ply"), p("b.ply"), "--op", op, "--out", p(op + classifier + ".ply"),
          "--json", "-",        "--quiet"};
      if (!classifier.empty()) args.insert(args.end(), {"--classifier", classifier});
      const auto r = runPointfan(args);
      ASSERT_EQ(r.exitCode, 0) << op << " " << classifier << " " << r.err;
      const auto j = jsonOf(r);
      EXPECT_EQ(j["points_a"], 2000);
      EXPECT_EQ(j["points_b"], 1500);
      EXPECT_EQ(j["op"], op);
      EXPECT_EQ(j["classifier"], classifier.empty() ? "rays" : classifier);
      EXPECT_TRUE(j["seconds"].contains("total"));
      counts[k++] = j["points_out"].get<std::size_t>();
      EXPECT_EQ(pointcloud::readPointCloud(dir_ / (op + classifier + ".ply")).size(),
                counts[k - 1]);
    }
    // Every point of A and B is kept by exactly one of union and intersection.
    EXPECT_EQ(counts[0] + counts[1], 3500u) << classifier;
    EXPECT_GT(counts[1], 0u) << classifier;
    EXPECT_GT(counts[2], 0u) << classifier;
  }
  // The default is the ray classifier: the same cloud, byte for byte.
  std::ifstream byDefault(dir_ / "union.ply", std::ios::binary);
  std::ifstream byRays(dir_ / "unionrays.ply", std::ios::binary);
  const std::string d((std::istreambuf_iterator<char>(byDefault)), {});
  const std::string r((std::istreambuf_iterator<char>(byRays)), {});
  EXPECT_EQ(d, r);
}

TEST_F(ModellingCommands, BadInputExitsWithTwoAndLeavesNothing) {
  expectUsageError(runPointfan({"edit", p("missing.ply"), "--level", "0.1", "--edit", p("id.json"),
                                "--out", p("o1.ply")}),
                   "missing.ply");
  expectUsageError(runPointfan({"edit", p("a.ply"), "--level", "0.1", "--edit", p("bad.json"),
                                "--out", p("o2.ply")}),
                   "bad.json: key \"rotation.angle\"");
  expectUsageError(runPointfan({"edit", p("a.ply"), "--level", "0.1", "--edit", p("nope.json"),
                                "--out", p("o3.ply")}),
                   "nope.json");
  expectUsageError(runPointfan({"edit", p("a.ply"), "--level", "1.5", "--edit", p("id.json"),
                                "--out", p("o4.ply")}),
                   "--level");
  expectUsageError(runPointfan({"filter", p("a.ply"), "--out", p("o5.ply"), "--low-pass", "0.5"}),
                   "not a hierarchy");
  expectUsageError(runPointfan({"filter", p("h.pfh"), "--out", p("o6.ply"), "--low-pass", "0.5"}),
                   "h.pfh");
  expectUsageError(
      runPointfan({"csg", p("a.ply"), p("b.ply"), "--op", "xor", "--out", p("o7.ply")}),
      "--op xor");
  expectUsageError(
      runPointfan({"csg", p("a.ply"), p("gone.ply"), "--op", "union", "--out", p("o8.ply")}),
      "gone.ply");
  expectUsageError(runPointfan({"csg", p("a.ply"), p("b.ply"), "--op", "union", "--out",
                                p("o10.ply"), "--classifier", "mst"}),
                   "--classifier mst: must be tree or rays");
  // An open cloud: refused, or taken with a warning.
  pointcloud::PointCloud cap;
  for (const auto& q : cloud_.positions)
    if (q.z() > 0) cap.positions.push_back(q);
  pointcloud::writePly(dir_ / "cap.ply", cap);
  expectUsageError(
      runPointfan({"csg", p("a.ply"), p("cap.ply"), "--op", "union", "--out", p("o9.ply")}),
      "not closed");
  const auto warned = runPointfan({"csg", p("b.ply"), p("cap.ply"), "--op", "union", "--out",
                                   p("open.ply"), "--allow-open", "--json", "-"});
  EXPECT_EQ(warned.exitCode, 0) << warned.err;
  EXPECT_NE(warned.err.find("pointfan: warning: "), std::string::npos) << warned.err;
  EXPECT_TRUE(jsonOf(warned).contains("warning"));
  for (int i = 1; i <= 10; ++i)
    EXPECT_FALSE(std::filesystem::exists(dir_ / ("o" + std::to_string(i) + ".ply"))) << i;
  // Nothing temporary left either.
  for (const auto& e : std::filesystem::directory_iterator(dir_.path()))
    EXPECT_EQ(e.path().string().find(".pftmp"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace pf::test
