// `pointfan table1`: the timing table completes, marks cells that fail, and writes its files.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <fstream>

namespace pf::test {
namespace {

nlohmann::json readJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(Table1Command, WritesTheTableThePlotAndTheMachine) {
  PF_REQUIRE_DATA(mesh, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const auto r =
      runPointfan({"table1", "--out", (dir / "t").string(), "--sizes", "400,1600", "--methods",
                   "fans", "--source", mesh.string(), "--json", (dir / "t.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"table1.md", "table1.json", "table1.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir / "t" / f)) << f;
  const auto j = readJson(dir / "t.json");
  ASSERT_TRUE(j.contains("machine"));
  EXPECT_GT(j["machine"]["cores"].get<int>(), 0);
  ASSERT_EQ(j["rows"].size(), 2u);
  for (const auto& row : j["rows"]) {
    EXPECT_EQ(row["method"], "fans");
    EXPECT_EQ(row["status"], "ok");
    EXPECT_GT(row["seconds"].get<double>(), 0.0);
  }
  EXPECT_EQ(j["rows"][0]["points"], 400);
  EXPECT_EQ(j["rows"][1]["points"], 1600);
  // The quoted paper rows are there too.
  const auto table = readJson(dir / "t" / "table1.json");
  EXPECT_GE(table["paper"].size(), 19u);
}

TEST(Table1Command, AMethodThatRunsOutIsMarkedAndTheTableCompletes) {
  PF_REQUIRE_DATA(mesh, defaultData("meshes/bunny00.off"));
  TempDir dir;
  // 64 MiB of address space is too little for pointfan-modules (PCL, VTK, Open3D, CGAL) to
  // start; the lean program running fans would fit.
  const auto r = runPointfan({"table1", "--out", (dir / "t").string(), "--sizes", "400",
                              "--methods", "cgal-poisson", "--source", mesh.string(),
                              "--memory-limit-gb", "0.0625", "--json", (dir / "t.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = readJson(dir / "t.json");
  ASSERT_EQ(j["rows"].size(), 1u);
  EXPECT_NE(j["rows"][0]["status"], "ok");
  EXPECT_FALSE(j["rows"][0].contains("seconds"));
}

TEST(Table1Command, BadSizesAreRefused) {
  TempDir dir;
  const auto r = runPointfan({"table1", "--out", (dir / "t").string(), "--sizes", "3"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
}

}  // namespace
}  // namespace pf::test
