// End-to-end test of `pointfan sweep`: a small ladder run, its JSON, plots and page, and a second
// run that resumes instead of running again.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

TEST(SweepCommand, RunsTheLadderWritesPlotsAndResumes) {
  PF_REQUIRE_DATA(bunny, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const fs::path out = dir / "sweep";
  const std::vector<std::string> args = {"sweep",
                                         "--out",
                                         out.string(),
                                         "--reference",
                                         bunny.string(),
                                         "--artifacts",
                                         "noise",
                                         "--levels",
                                         "2",
                                         "--methods",
                                         "fans,cgal-delaunay",
                                         "--points",
                                         "3000",
                                         "--views",
                                         "3",
                                         "--eval-views",
                                         "2",
                                         "--eval-size",
                                         "64",
                                         "--eval-samples",
                                         "5000",
                                         "--json",
                                         "-",
                                         "--quiet"};
  const RunResult first = runPointfan(args);
  ASSERT_EQ(first.exitCode, 0) << first.err;
  EXPECT_EQ(nlohmann::json::parse(first.out).at("levels_run"), 2);

  const auto sweep = readJson(out / "sweep.json");
  const auto& levels = sweep.at("artifacts").at("noise").at("levels");
  ASSERT_EQ(levels.size(), 2u);
  // Two levels, geometric from harmless to severe: 0.0005 and 0.01 of the diagonal.
  EXPECT_DOUBLE_EQ(levels[0].at("value").get<double>(), 0.0005);
  EXPECT_DOUBLE_EQ(levels[1].at("value").get<double>(), 0.01);
  for (const auto& level : levels) {
    EXPECT_TRUE(level.at("complete").get<bool>());
    EXPECT_GT(level.at("points").get<int>(), 1000);
    for (const char* method : {"fans", "cgal-delaunay"}) {
      const auto& m = level.at("methods").at(method);
      EXPECT_EQ(m.at("status"), "ok") << method;
      for (const char* key : {"chamfer", "fscore", "psnr", "components", "boundary_loops",
                              "self_intersecting_share", "normal_mean_deg"})
        EXPECT_TRUE(m.contains(key)) << method << " " << key;
    }
  }
  // Twenty times the noise moves the fans' points off the surface: a larger Chamfer distance.
  EXPECT_GT(levels[1]["methods"]["fans"]["chamfer"].get<double>(),
            levels[0]["methods"]["fans"]["chamfer"].get<double>());

  std::ifstream page(out / "index.html");
  std::stringstream html;
  html << page.rdbuf();
  for (const char* metric : {"chamfer", "fscore", "psnr", "coverage", "components"}) {
    const std::string plot = std::string("plots/noise-") + metric + ".svg";
    EXPECT_TRUE(fs::exists(out / plot)) << plot;
    EXPECT_NE(html.str().find(plot), std::string::npos) << plot;
  }

  // The same sweep again: every level is in sweep.json already.
  const RunResult again = runPointfan(args);
  ASSERT_EQ(again.exitCode, 0) << again.err;
  const auto j = nlohmann::json::parse(again.out);
  EXPECT_EQ(j.at("levels_run"), 0);
  EXPECT_EQ(j.at("levels_resumed"), 2);
  EXPECT_EQ(readJson(out / "sweep.json")["artifacts"], sweep["artifacts"]);

  // Other settings in the same folder would mix two sweeps: refused.
  std::vector<std::string> other = args;
  other[std::find(other.begin(), other.end(), "3000") - other.begin()] = "4000";
  const RunResult mixed = runPointfan(other);
  EXPECT_EQ(mixed.exitCode, 2);
  EXPECT_NE(mixed.err.find("other settings"), std::string::npos) << mixed.err;

  // The demo report links the sweep's page and shows its F-score plot.
  const fs::path demo = dir / "demo";
  const RunResult report =
      runPointfan({"demo", "--quick", "--no-table", "--methods", "cgal-delaunay", "--out",
                   demo.string(), "--sweep", out.string(), "--quiet"});
  ASSERT_EQ(report.exitCode, 0) << report.err;
  std::ifstream demoPage(demo / "report.html");
  std::stringstream demoHtml;
  demoHtml << demoPage.rdbuf();
  EXPECT_NE(demoHtml.str().find("href=\"../sweep/index.html\""), std::string::npos);
  EXPECT_NE(demoHtml.str().find("src=\"../sweep/plots/noise-fscore.svg\""), std::string::npos);
  // A folder without sweep.json is no sweep.
  const RunResult notASweep = runPointfan({"demo", "--quick", "--out", (dir / "d2").string(),
                                           "--sweep", dir.path().string(), "--quiet"});
  EXPECT_EQ(notASweep.exitCode, 2);
  EXPECT_NE(notASweep.err.find("not a sweep folder"), std::string::npos) << notASweep.err;
}

TEST(SweepCommand, BadArtifactsAndLevelsAreRefused) {
  TempDir dir;
  const std::string out = (dir / "s").string();
  auto expectBad = [&](std::vector<std::string> args, const std::string& words) {
    const RunResult r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_NE(r.err.find(words), std::string::npos) << r.err;
  };
  expectBad({"sweep", "--out", out, "--artifacts", "rain"}, "unknown artifact");
  expectBad({"sweep", "--out", out, "--levels", "0"}, "--levels");
  expectBad({"sweep", "--out", out, "--levels", "0.1,0.2"}, "exactly one artifact");
  expectBad({"sweep", "--out", out, "--artifacts", "noise", "--levels", "0.1,x"}, "--levels");
}

}  // namespace
}  // namespace pf::test
