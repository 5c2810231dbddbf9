// `pointfan table1`: the timing table completes, marks cells that fail, and writes its files.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

namespace pf::test {
namespace {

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

// A baseline is timed by its library calls alone, at both settings, as the median of three
// alternating rounds: the wrapper's own steps
// (converting the input, estimating the spacing, cleaning the mesh) are left out of its time.
TEST(Table1Command, EveryBaselineAtBothSettingsTimedByItsLibraryCallsAlone) {
  PF_REQUIRE_DATA(mesh, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const auto r = runPointfan({"table1", "--out", (dir / "t").string(), "--sizes", "1248",
                              "--methods", "fans,cgal-delaunay,pcl-gp3", "--repeat", "3",
                              "--source", mesh.string(), "--json", (dir / "t.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto table = readJson(dir / "t" / "table1.json");
  std::set<std::string> lines;
  for (const auto& row : table["rows"]) {
    ASSERT_EQ(row["status"], "ok") << row.dump();
    const std::string method = row["method"];
    // Three alternating rounds; the time is their median.
    ASSERT_EQ(row["runs"].size(), 3u) << method;
    std::vector<double> runs;
    for (const auto& run : row["runs"]) runs.push_back(run["seconds"].get<double>());
    std::sort(runs.begin(), runs.end());
    EXPECT_EQ(row["seconds"].get<double>(), runs[1]) << method;
    if (method == "fans") {
      EXPECT_FALSE(row.contains("settings"));
      lines.insert(method);
      continue;
    }
    const std::string settings = row["settings"];
    lines.insert(method + " " + settings);
    const auto& steps = row["steps"];
    EXPECT_EQ(row["seconds"].get<double>(), steps["library"].get<double>()) << method;
    double wrapper = 0;
    for (const char* own : {"conversion", "spacing", "cleanup"}) {
      ASSERT_TRUE(steps.contains(own)) << method << " " << own;
      wrapper += steps[own].get<double>();
    }
    EXPECT_GT(wrapper, 0.0);
    // Each process computed its library calls and its wrapper's steps (and read the options):
    // never less than their sum. Per run: the row's seconds_computing is the median over the
    // runs on its own, which may come from another run than the steps (the median run's).
    for (const auto& run : row["runs"]) {
      double own = 0;
      for (const char* step : {"conversion", "spacing", "cleanup"})
        own += run["steps"][step].get<double>();
      EXPECT_LE(run["seconds"].get<double>() + own, run["seconds_computing"].get<double>() + 1e-6)
          << method;
    }
    EXPECT_TRUE(row.contains("parameters")) << method;
  }
  EXPECT_EQ(lines, (std::set<std::string>{"fans", "cgal-delaunay defaults", "cgal-delaunay matched",
                                          "pcl-gp3 defaults", "pcl-gp3 matched"}));
  // The paper's layout: its row at 1248 points above ours, and the speed-ups.
  std::ifstream in(dir / "t" / "table1.md");
  std::stringstream md;
  md << in.rdbuf();
  EXPECT_NE(
      md.str().find("| *Delaunay tetrahedrization [19], SGI Indigo2 Extreme* | paper | *45 s*"),
      std::string::npos)
      << md.str();
  EXPECT_NE(md.str().find("| pcl-gp3 | defaults |"), std::string::npos);
  EXPECT_NE(md.str().find("Speed-up of `fans`"), std::string::npos);
}

TEST(Table1Command, AMethodThatRunsOutIsMarkedAndTheTableCompletes) {
  PF_REQUIRE_DATA(mesh, defaultData("meshes/bunny00.off"));
  TempDir dir;
  // 64 MiB of address space is too little for pointfan-modules (PCL, VTK, Open3D, CGAL) to
  // start; the lean program running fans would fit.
  const auto r =
      runPointfan({"table1", "--out", (dir / "t").string(), "--sizes", "400", "--methods",
                   "cgal-poisson", "--settings", "matched", "--source", mesh.string(),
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
