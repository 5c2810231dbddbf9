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

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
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
