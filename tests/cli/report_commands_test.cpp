// `pointfan report DIR --out OUT`: the page rebuilt from a user's own runs of fans,
// reconstruct and evaluate (no demo), its summary equal to those runs' figures, and bad folders
// refused with exit 2 and no OUT left behind. The demo's folder is reported on in
// demo_commands_test.cpp, which runs the demo once for all its tests.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(ReportCommand, MissingFolderIsExit2AndNoOutput) {
  TempDir dir;
  const auto r =
      runPointfan({"report", (dir / "nowhere").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("nowhere: no such folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(ReportCommand, FolderWithoutResultsIsExit2AndNoOutput) {
  TempDir dir;
  fs::create_directories(dir / "in" / "sub");
  writeText(dir / "in" / "sub" / "other.json", R"({"not": "a result"})");
  const auto r = runPointfan({"report", (dir / "in").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("no results found"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(ReportCommand, CorruptJsonIsExit2NamingTheFileAndNoOutput) {
  TempDir dir;
  fs::create_directories(dir / "in");
  writeText(dir / "in" / "fans.json", R"({"triangles": 10, "triangles_before_dedup": 12, "bou)");
  const auto r = runPointfan({"report", (dir / "in").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("fans.json: not valid JSON"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  // Nothing beside OUT either (the folder is staged under a temporary name).
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".pftmp"), std::string::npos) << e.path();
}

TEST(ReportCommand, OutThatIsAFileIsExit2) {
  TempDir dir;
  fs::create_directories(dir / "in");
  writeText(dir / "out", "x");
  const auto r = runPointfan({"report", (dir / "in").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(readText(dir / "out"), "x");
}

// A folder with only a fans run and the paper's figures (pointfan figures --out DIR/figures):
// the page lists the run with the seconds the summary would count and links the figures' page,
// copied beside it; a --figures folder without its page is refused.
TEST(ReportCommand, ListsRunsAndLinksThePaperFigures) {
  TempDir dir;
  fs::create_directories(dir / "in" / "figures");
  writeText(dir / "in" / "run.json", R"({"points": 100, "triangles": 180,
    "triangles_before_dedup": 300, "boundary_points": 12,
    "seconds": {"total": 0.5, "read": 0.125, "write": 0.25}})");
  writeText(dir / "in" / "figures" / "index.html", "<html>figures</html>");
  const auto r = runPointfan({"report", (dir / "in").string(), "--out", (dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string html = readText(dir / "out" / "report.html");
  EXPECT_NE(html.find("href=\"figures/index.html\""), std::string::npos);
  EXPECT_EQ(readText(dir / "out" / "figures" / "index.html"), "<html>figures</html>");
  EXPECT_NE(html.find("<td>run.json</td><td class=\"text\">fans</td><td>100</td><td>180</td>"
                      "<td>0.125</td><td>0.500</td>"),
            std::string::npos)
      << "0.5 - 0.125 - 0.25 s of computing";
  EXPECT_TRUE(readJson(dir / "out" / "report.json")["summary"].empty()) << "no evaluation";

  const auto bad = runPointfan({"report", (dir / "in").string(), "--out", (dir / "out2").string(),
                                "--figures", (dir / "in").string()});
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_NE(bad.err.find("no index.html"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "out2"));
}

// A user's own runs, no demo: fans and a baseline of a sampled bunny, evaluated against the
// bunny. The summary holds exactly evaluate's figures and the runs' seconds, the speed-up is
// their ratio, and OUT works copied elsewhere.
TEST(ReportCommand, ReportsOnTheUsersOwnRuns) {
  PF_REQUIRE_DATA(mesh, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const fs::path in = dir / "runs";
  fs::create_directories(in);
  auto run = [&](std::vector<std::string> args) {
    const auto r = runPointfan(args);
    ASSERT_EQ(r.exitCode, 0) << r.err;
  };
  run({"sample", mesh.string(), "--points", "3000", "--out", (in / "cloud.ply").string()});
  run({"fans", (in / "cloud.ply").string(), "--out", (in / "my-fans.ply").string(), "--json",
       (in / "my-fans.json").string()});
  run({"reconstruct", (in / "cloud.ply").string(), "--method", "cgal-delaunay", "--out",
       (in / "delaunay.ply").string(), "--json", (in / "delaunay.json").string()});
  run({"evaluate", "--reference", mesh.string(), "--candidate",
       "fans=" + (in / "my-fans.ply").string(), "--candidate",
       "delaunay=" + (in / "delaunay.ply").string(), "--out", (in / "eval").string(), "--views",
       "2", "--size", "96", "--json", (in / "metrics.json").string()});

  const fs::path out = dir / "page";
  const auto r = runPointfan(
      {"report", in.string(), "--out", out.string(), "--json", (dir / "report-run.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto report = readJson(out / "report.json");
  const auto metrics = readJson(in / "metrics.json")["candidates"];
  const auto fans = readJson(in / "my-fans.json")["seconds"];
  const auto delaunay = readJson(in / "delaunay.json")["seconds"];
  const auto& summary = report["summary"];
  ASSERT_EQ(summary.size(), 2u) << summary.dump();
  for (const char* name : {"fans", "delaunay"})
    for (const char* key : {"psnr", "ssim", "chamfer", "fscore", "coverage"})
      EXPECT_EQ(summary[name][key].get<double>(), metrics[name][key].get<double>())
          << name << " " << key;
  // The fans' computation without reading and writing; the baseline's library calls alone.
  const double fansSeconds =
      fans["total"].get<double>() - fans["read"].get<double>() - fans["write"].get<double>();
  EXPECT_DOUBLE_EQ(summary["fans"]["seconds"].get<double>(), fansSeconds);
  EXPECT_EQ(summary["delaunay"]["seconds"].get<double>(), delaunay["library"].get<double>());
  EXPECT_DOUBLE_EQ(summary["delaunay"]["speedup"].get<double>(),
                   delaunay["library"].get<double>() / fansSeconds);
  EXPECT_EQ(report["summary_order"][0], "fans");
  EXPECT_EQ(report["sources"]["timings"]["fans"], "my-fans.json");

  const std::string html = readText(out / "report.html");
  EXPECT_LT(html.find("summary-table"), html.find("metrics-table")) << "the verdict comes first";
  EXPECT_LE(widestFixedWidth(html), 1280);
  for (const char* plot : {"plots/fans-distances.svg", "plots/delaunay-distances.svg"}) {
    EXPECT_NE(html.find(plot), std::string::npos) << plot;
    const std::string svg = readText(out / plot);
    EXPECT_NE(svg.find("distance to the reference (model units)"), std::string::npos) << plot;
    EXPECT_NE(svg.find("share of points (%)"), std::string::npos) << plot;
  }
  // The 3D viewer: the reference evaluate recorded, the fans and the baseline, opened from
  // evaluate's first camera (its 96-pixel pictures).
  ASSERT_TRUE(report.contains("viewer")) << report.value("viewer_error", std::string());
  std::vector<std::string> models;
  for (const auto& m : report["viewer"]["models"]) models.push_back(m["name"]);
  EXPECT_EQ(models, (std::vector<std::string>{"reference", "fans", "delaunay"}));
  EXPECT_EQ(report["viewer"]["camera"]["width"], 96);
  EXPECT_NE(html.find("src=\"viewer/viewer.js\""), std::string::npos);
  // OUT stands alone: moved elsewhere, every picture it links is inside it.
  const fs::path moved = dir / "moved";
  fs::rename(out, moved);
  const std::regex src(R"(src="([^"]+)\")");
  int images = 0;
  for (std::sregex_iterator it(html.begin(), html.end(), src), end; it != end; ++it, ++images)
    EXPECT_TRUE(fs::exists(moved / (*it)[1].str())) << (*it)[1].str();
  EXPECT_GE(images, 2 * 3 + 2 * 2 + 2) << "pictures of 2 views, differences, histograms";
}

}  // namespace
}  // namespace pf::test
