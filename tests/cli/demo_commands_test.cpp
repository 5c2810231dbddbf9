// `pointfan demo`: the whole workbench end to end (quick mode), and the report it writes,
// checked in a real browser when Chromium is installed.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <regex>
#include <set>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

// The text of each <table> of a page, tags removed, in order.
std::vector<std::string> tablesText(const std::string& html) {
  std::vector<std::string> tables;
  const std::regex table(R"(<table[^>]*>([\s\S]*?)</table>)"), tag(R"(<[^>]*>)");
  for (std::sregex_iterator it(html.begin(), html.end(), table), end; it != end; ++it)
    tables.push_back(std::regex_replace((*it)[1].str(), tag, " "));
  return tables;
}

// The rows of the first Markdown table in `md` (its header row included, the |---| line not),
// each cell trimmed and without Markdown emphasis.
std::vector<std::vector<std::string>> markdownRows(const std::string& md) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(md);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("|", 0) != 0) {
      if (!rows.empty()) break;
      continue;
    }
    if (line.find("---") != std::string::npos) continue;
    std::vector<std::string> cells;
    std::stringstream cellsIn(line.substr(1));
    std::string cell;
    while (std::getline(cellsIn, cell, '|')) {
      cell.erase(std::remove(cell.begin(), cell.end(), '*'), cell.end());
      const auto a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
      cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
    }
    rows.push_back(cells);
  }
  return rows;
}

// HTML text with the entities mustache writes replaced by their characters.
std::string unescape(std::string text) {
  for (const auto& [entity, c] :
       {std::pair{"&lt;", "<"}, std::pair{"&gt;", ">"}, std::pair{"&quot;", "\""},
        std::pair{"&apos;", "'"}, std::pair{"&amp;", "&"}})
    for (std::size_t at; (at = text.find(entity)) != std::string::npos;)
      text.replace(at, std::strlen(entity), c);
  return text;
}

// The rows of the HTML table with id `id`, each cell's text trimmed.
std::vector<std::vector<std::string>> htmlRows(const std::string& html, const std::string& id) {
  std::vector<std::vector<std::string>> rows;
  const auto start = html.find("id=\"" + id + "\"");
  if (start == std::string::npos) return rows;
  const std::string table = html.substr(start, html.find("</table>", start) - start);
  const std::regex row(R"(<tr[^>]*>([\s\S]*?)</tr>)"), cell(R"(<t[dh][^>]*>([\s\S]*?)</t[dh]>)");
  for (std::sregex_iterator r(table.begin(), table.end(), row), end; r != end; ++r) {
    const std::string text = (*r)[1].str();
    std::vector<std::string> cells;
    for (std::sregex_iterator c(text.begin(), text.end(), cell); c != end; ++c)
      cells.push_back(unescape((*c)[1].str()));
    rows.push_back(cells);
  }
  return rows;
}

class DemoCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!defaultData("meshes/bunny00.off")) return;
    dir_ = new TempDir();
    result_ =
        new RunResult(runPointfan({"demo", "--quick", "--out", (dir_->path() / "demo").string(),
                                   "--json", (dir_->path() / "demo.json").string()}));
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete result_;
  }
  void SetUp() override {
    if (!dir_) GTEST_SKIP() << "test data not found: meshes/bunny00.off (run scripts/setup)";
    ASSERT_EQ(result_->exitCode, 0) << result_->err;
  }
  static fs::path demo() { return dir_->path() / "demo"; }
  static TempDir* dir_;
  static RunResult* result_;
};
TempDir* DemoCommand::dir_ = nullptr;
RunResult* DemoCommand::result_ = nullptr;

TEST_F(DemoCommand, RunsEveryStepAndReportsRegistrationErrors) {
  std::ifstream in(dir_->path() / "demo.json");
  const auto j = nlohmann::json::parse(in);
  std::set<std::string> names;
  for (const auto& s : j["steps"]) names.insert(s["step"].get<std::string>());
  for (const char* step :
       {"scan", "merge", "smooth", "reduce", "fans", "normals", "evaluate", "table1"})
    EXPECT_TRUE(names.count(step)) << step;
  ASSERT_FALSE(j["registration_errors"].empty());
  // The virtual scans start 3 degrees off; registration must bring every scan closer.
  for (const auto& e : j["registration_errors"])
    EXPECT_LE(e["rotation_deg"].get<double>(), e["start_rotation_deg"].get<double>() + 1e-9)
        << e.dump();
}

// Every baseline runs at both settings, and the fans are at least as good as the median
// baseline on every image and geometric metric (not merely better than the worst).
TEST_F(DemoCommand, FansAreAtLeastAsGoodAsTheMedianBaselineAtBothSettings) {
  std::ifstream in(dir_->path() / "demo.json");
  const auto j = nlohmann::json::parse(in);
  nlohmann::json candidates;
  for (const auto& s : j["steps"])
    if (s["step"] == "evaluate") candidates = s["figures"]["candidates"];
  ASSERT_TRUE(candidates.contains("fans"));
  std::set<std::string> methods;
  for (const auto& [name, figures] : candidates.items()) {
    for (const char* settings : {"-defaults", "-matched"}) {
      const std::size_t at = name.rfind(settings);
      if (at != std::string::npos && at + std::strlen(settings) == name.size())
        methods.insert(name.substr(0, at));
    }
  }
  // Every point-cloud baseline and the range-image one, each at both settings.
  EXPECT_EQ(methods.size(), 7u);
  for (const auto& m : methods) {
    EXPECT_TRUE(candidates.contains(m + "-defaults")) << m;
    EXPECT_TRUE(candidates.contains(m + "-matched")) << m;
  }
  for (const char* key : {"psnr", "ssim", "coverage", "fscore"}) {
    std::vector<double> values;
    for (const auto& m : methods)
      for (const char* settings : {"-defaults", "-matched"})
        if (candidates.contains(m + settings))
          values.push_back(candidates[m + settings].at(key).get<double>());
    ASSERT_FALSE(values.empty());
    std::sort(values.begin(), values.end());
    const std::size_t h = values.size() / 2;
    const double median = values.size() % 2 ? values[h] : (values[h - 1] + values[h]) / 2;
    EXPECT_GE(candidates["fans"].at(key).get<double>(), median) << key;
  }
}

// The report shows the paper's Figure 7: the cloud reduced to 42 % by M_d alone and by the
// full M, both measured against the original points and both shown as fans. The figures hold
// the claim the page states, as tests/pointcloud/reduction_test.cpp asserts it on the Stanford
// bunny: the full M's distance to the original points is lower than M_d alone's.
TEST_F(DemoCommand, ReportShowsFigure7SideBySide) {
  const fs::path steps = demo() / "steps";
  double mean[2] = {0, 0}, p95[2] = {0, 0};
  int i = 0;
  for (const char* step : {"figure7-distances", "figure7-information"}) {
    std::ifstream in(steps / (std::string(step) + ".json"));
    ASSERT_TRUE(in) << step;
    const auto j = nlohmann::json::parse(in);
    EXPECT_NEAR(j["points_out"].get<double>(), 0.42 * j["points_in"].get<double>(), 1.0) << step;
    mean[i] = j["fan_distance_mean"].get<double>();
    p95[i++] = j["fan_distance_p95"].get<double>();
  }
  EXPECT_GT(mean[0], 0.0);
  // The full M must win by a clear margin, not by rounding: the reduction test's margin.
  constexpr double kMargin = 0.05;
  EXPECT_LT(mean[1], (1 - kMargin) * mean[0])
      << "full M mean " << mean[1] << ", M_d alone " << mean[0];
  EXPECT_LT(p95[1], (1 - kMargin) * p95[0]) << "full M p95 " << p95[1] << ", M_d alone " << p95[0];
  const std::string html = readText(demo() / "report.html");
  EXPECT_NE(html.find("Figure 7"), std::string::npos);
  for (const char* image : {"figure7/images/0-distances-fans-v00-shaded.png",
                            "figure7/images/1-information-fans-v00-shaded.png"}) {
    EXPECT_NE(html.find(image), std::string::npos) << image;
    EXPECT_TRUE(fs::exists(demo() / image)) << image;
  }
}

TEST_F(DemoCommand, ReportReferencesOnlyFilesThatExist) {
  const std::string html = readText(demo() / "report.html");
  ASSERT_FALSE(html.empty());
  const std::regex src(R"(src="([^"]+)\")");
  int images = 0;
  for (std::sregex_iterator it(html.begin(), html.end(), src), end; it != end; ++it, ++images)
    EXPECT_TRUE(fs::exists(demo() / (*it)[1].str())) << (*it)[1].str();
  EXPECT_GT(images, 10) << "the picture grid should be there";
  EXPECT_NE(html.find("Stanford"), std::string::npos) << "credit for the data";
}

// The page opens with the verdict, whose figures are exactly evaluate's (candidates.NAME.*) and
// the seconds of the runs that made each candidate: a baseline's seconds.library, the fans'
// computation without reading and writing; the speed-up is their ratio.
TEST_F(DemoCommand, SummaryHoldsTheMetricsAndTheRunsSeconds) {
  const auto report = readJson(demo() / "report.json");
  const auto candidates = readJson(demo() / "steps" / "evaluate.json")["candidates"];
  const auto& summary = report["summary"];
  ASSERT_EQ(summary.size(), candidates.size());
  const auto fans = readJson(demo() / "steps" / "fans.json")["seconds"];
  const double fansSeconds =
      fans["total"].get<double>() - fans["read"].get<double>() - fans["write"].get<double>();
  EXPECT_DOUBLE_EQ(summary["fans"]["seconds"].get<double>(), fansSeconds);
  int timed = 0;
  for (const auto& [name, c] : candidates.items()) {
    ASSERT_TRUE(summary.contains(name)) << name;
    for (const char* key : {"psnr", "ssim", "chamfer", "fscore", "coverage"})
      EXPECT_EQ(summary[name][key].get<double>(), c[key].get<double>()) << name << " " << key;
    if (name == "fans" || name == "splats") continue;
    const auto run = readJson(demo() / "steps" / (name + ".json"));
    EXPECT_EQ(summary[name]["seconds"].get<double>(), run["seconds"]["library"].get<double>())
        << name;
    EXPECT_DOUBLE_EQ(summary[name]["speedup"].get<double>(),
                     run["seconds"]["library"].get<double>() / fansSeconds)
        << name;
    ++timed;
  }
  EXPECT_EQ(timed, 14) << "7 baselines at 2 settings";
  // The best of each column is the extreme of the column (higher PSNR, lower Chamfer).
  double bestPsnr = -1, bestChamfer = 1e300;
  for (const auto& [name, row] : summary.items()) {
    bestPsnr = std::max(bestPsnr, row["psnr"].get<double>());
    bestChamfer = std::min(bestChamfer, row["chamfer"].get<double>());
  }
  for (const auto& name : report["summary_best"]["psnr"])
    EXPECT_EQ(summary[name.get<std::string>()]["psnr"].get<double>(), bestPsnr);
  for (const auto& name : report["summary_best"]["chamfer"])
    EXPECT_EQ(summary[name.get<std::string>()]["chamfer"].get<double>(), bestChamfer);
  const std::string html = readText(demo() / "report.html");
  EXPECT_LT(html.find("id=\"summary-table\""), html.find("<h2>Pipeline</h2>"))
      << "the verdict comes before the details";
  EXPECT_LE(widestFixedWidth(html), 1280);
}

// `pointfan report` on the demo's folder rebuilds the demo's page: the same summary and the
// same tables, in a folder that holds every picture it shows.
TEST_F(DemoCommand, ReportCommandReproducesTheDemosPage) {
  const fs::path out = dir_->path() / "rebuilt";
  const auto r = runPointfan({"report", demo().string(), "--out", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto demoJson = readJson(demo() / "report.json");
  const auto rebuilt = readJson(out / "report.json");
  EXPECT_EQ(rebuilt["summary"], demoJson["summary"]);
  EXPECT_EQ(rebuilt["summary_best"], demoJson["summary_best"]);
  const std::string html = readText(out / "report.html");
  const auto tables = tablesText(readText(demo() / "report.html"));
  EXPECT_GE(tables.size(), 6u) << "summary, pipeline, scans, metrics, Figure 7, Table 1";
  EXPECT_EQ(tablesText(html), tables);
  const std::regex src(R"(src="([^"]+)\")");
  for (std::sregex_iterator it(html.begin(), html.end(), src), end; it != end; ++it)
    EXPECT_TRUE(fs::exists(out / (*it)[1].str())) << (*it)[1].str();
  // Table 1 in the paper's layout: the same rows and cells as table1.md (one code path writes
  // both), the paper's rows first.
  const auto md = markdownRows(readText(demo() / "table1" / "table1.md"));
  const auto times = htmlRows(html, "table1-times");
  ASSERT_GE(md.size(), 3u);
  EXPECT_EQ(times, md);
  EXPECT_EQ(times.at(1).at(1), "paper");
}

TEST_F(DemoCommand, EveryImageLoadsInABrowser) {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) GTEST_SKIP() << "chromium not installed (scripts/setup installs it)";
  const fs::path profile = dir_->path() / "profile";
  const std::string flags =
      std::string(chromium) +
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
      " --disable-background-networking --disable-component-update --disable-sync"
      " --user-data-dir=" +
      profile.string() + " --virtual-time-budget=15000";
  const fs::path dom = dir_->path() / "dom.html";
  const std::string url = "file://" + (demo() / "report.html").string();
  ASSERT_EQ(
      std::system((flags + " --dump-dom " + url + " > " + dom.string() + " 2>/dev/null").c_str()),
      0);
  const std::string text = readText(dom);
  EXPECT_NE(text.find("data-images-failed=\"0\""), std::string::npos) << "some image did not load";
  const fs::path shot = dir_->path() / "report.png";
  ASSERT_EQ(std::system((flags + " --window-size=1400,2400 --screenshot=" + shot.string() + " " +
                         url + " > /dev/null 2>&1")
                            .c_str()),
            0);
  ASSERT_TRUE(fs::exists(shot));
  EXPECT_GT(fs::file_size(shot), 20000u) << "the screenshot should show the page";
}

// The targets of the evaluation issue on real data: the fans of the Stanford bunny's reference
// vertices (bun_zipper, 35,947 points) against the reference mesh itself: SSIM >= 0.9,
// coverage >= 0.98, F-score >= 0.95, and image metrics within the spread of the baselines'
// (no worse than the worst of them) on the same points and cameras. Every mesh is Phong-shaded
// (area-weighted vertex normals where the file has none), the fans by their own normals.
TEST(FansOfTheBunnyReferenceVertices, MeetTheTargetsAndLieWithinTheBaselinesSpread) {
  PF_REQUIRE_DATA(zipper, sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  TempDir dir;
  auto run = [](const std::vector<std::string>& args) {
    const RunResult r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return r.exitCode == 0;
  };
  ASSERT_TRUE(run({"fans", zipper.string(), "--out", (dir / "fans.ply").string()}));
  std::vector<std::string> evaluate = {"evaluate",
                                       "--reference",
                                       zipper.string(),
                                       "--candidate",
                                       "fans=" + (dir / "fans.ply").string(),
                                       "--out",
                                       (dir / "eval").string(),
                                       "--views",
                                       "8",
                                       "--size",
                                       "256",
                                       "--json",
                                       (dir / "eval.json").string()};
  // The baselines that take a second or two here (Poisson and Hoppe take a minute each).
  const std::vector<std::string> baselines = {"cgal-delaunay", "cgal-alpha", "pcl-gp3",
                                              "open3d-bpa"};
  for (const auto& m : baselines) {
    ASSERT_TRUE(run(
        {"reconstruct", zipper.string(), "--method", m, "--out", (dir / (m + ".ply")).string()}));
    evaluate.insert(evaluate.end(), {"--candidate", m + "=" + (dir / (m + ".ply")).string()});
  }
  ASSERT_TRUE(run(evaluate));
  std::ifstream in(dir / "eval.json");
  const auto j = nlohmann::json::parse(in);
  const auto& fans = j.at("candidates").at("fans");
  EXPECT_GE(fans.at("ssim").get<double>(), 0.9);
  EXPECT_GE(fans.at("coverage").get<double>(), 0.98);
  EXPECT_GE(fans.at("fscore").get<double>(), 0.95);
  for (const char* key : {"psnr", "ssim", "coverage", "silhouette_iou"}) {
    double worst = std::numeric_limits<double>::infinity();
    for (const auto& m : baselines)
      worst = std::min(worst, j.at("candidates").at(m).at(key).get<double>());
    EXPECT_GE(fans.at(key).get<double>(), worst) << key;
  }
}

}  // namespace
}  // namespace pf::test
