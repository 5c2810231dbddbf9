// `pointfan figures`: the paper's figures regenerated (quick mode), the page that shows them, its
// numbers against figures.json, a few of the paper's claims on those numbers, the refused
// outputs, and the page loaded in headless Chromium when it is installed.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

// Whether `bytes` is a whole PNG file: the signature, an IHDR chunk with a non-zero size first
// and an IEND chunk last.
bool validPng(const std::string& bytes) {
  static const std::string signature("\x89PNG\r\n\x1a\n", 8);
  if (bytes.size() < 8 + 25 + 12 || bytes.compare(0, 8, signature) != 0) return false;
  if (bytes.compare(12, 4, "IHDR") != 0) return false;
  auto u32 = [&](std::size_t at) {
    return (std::uint32_t(std::uint8_t(bytes[at])) << 24) |
           (std::uint32_t(std::uint8_t(bytes[at + 1])) << 16) |
           (std::uint32_t(std::uint8_t(bytes[at + 2])) << 8) |
           std::uint32_t(std::uint8_t(bytes[at + 3]));
  };
  return u32(16) > 0 && u32(20) > 0 && bytes.compare(bytes.size() - 8, 4, "IEND") == 0;
}

// Whether `text` is an SVG document with something drawn in it.
bool validSvg(const std::string& text) {
  return text.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0) == 0 &&
         text.find("</svg>") != std::string::npos &&
         (text.find("<circle") != std::string::npos || text.find("<polygon") != std::string::npos);
}

class FiguresCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!defaultData("meshes/bunny00.off")) return;
    dir_ = new TempDir();
    result_ = new RunResult(runPointfan({"figures", "--quick", "--out", out().string(), "--json",
                                         (dir_->path() / "run.json").string()}));
    if (result_->exitCode == 0) {
      std::ifstream in(out() / "figures.json");
      json_ = new nlohmann::json(nlohmann::json::parse(in));
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete result_;
    delete json_;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!dir_) GTEST_SKIP() << "test data not found: meshes/bunny00.off (run scripts/setup)";
    ASSERT_EQ(result_->exitCode, 0) << result_->err;
    ASSERT_NE(json_, nullptr);
  }

 public:
  // The checks of the one quick run (each a function, all run by one test: ctest starts a
  // process per test, and the run takes most of the time).
  void checkImages();
  void checkNumbers();
  void checkClaims();
  void checkBrowser();  // last: it skips the test when Chromium is not installed

 protected:
  static fs::path out() { return dir_->path() / "figures"; }
  static double number(const std::string& figure, const std::string& key) {
    return json_->at(figure).at("numbers").at(key).get<double>();
  }
  static TempDir* dir_;
  static RunResult* result_;
  static nlohmann::json* json_;
};
TempDir* FiguresCommand::dir_ = nullptr;
RunResult* FiguresCommand::result_ = nullptr;
nlohmann::json* FiguresCommand::json_ = nullptr;

void FiguresCommand::checkImages() {
  const std::string page = readText(out() / "index.html");
  for (const char* id : {"1", "2a", "2b", "2c", "3", "5", "7", "8", "11", "12", "13", "14", "15"})
    EXPECT_NE(page.find("id=\"figure-" + std::string(id) + "\""), std::string::npos)
        << "the page does not name figure " << id;
  std::set<std::string> files;
  for (const char* id : {"1", "2", "3", "5", "7", "8", "11", "12", "13", "14", "15"}) {
    ASSERT_TRUE(json_->contains(id)) << "figure " << id;
    const auto& f = json_->at(id);
    EXPECT_FALSE(f.contains("error")) << "figure " << id << ": " << f.value("error", "");
    ASSERT_GE(f.at("panels").size(), 2u) << "figure " << id;
    EXPECT_FALSE(f.at("caption").get<std::string>().empty()) << "figure " << id;
    for (const auto& p : f.at("panels")) {
      const std::string file = p.at("file");
      files.insert(file);
      const std::string bytes = readText(out() / file);
      ASSERT_FALSE(bytes.empty()) << file;
      if (fs::path(file).extension() == ".png")
        EXPECT_TRUE(validPng(bytes)) << file << " is not a whole PNG";
      else
        EXPECT_TRUE(validSvg(bytes)) << file << " is not an SVG drawing";
      EXPECT_NE(page.find("<img src=\"" + file + "\""), std::string::npos) << file;
    }
  }
  // Every image of the page is a panel of figures.json.
  const std::regex img("<img src=\"([^\"]+)\"");
  std::size_t images = 0;
  for (std::sregex_iterator it(page.begin(), page.end(), img), end; it != end; ++it, ++images)
    EXPECT_TRUE(files.count((*it)[1].str())) << (*it)[1].str();
  EXPECT_EQ(images, files.size());
  // The captions are the paper's.
  EXPECT_NE(page.find("Necessity of the angle criterion for choosing the neighbours of a point p."),
            std::string::npos);
  EXPECT_NE(page.find("Merging two partly overlapping samples to build one single point cloud."),
            std::string::npos);
}

void FiguresCommand::checkNumbers() {
  const std::string page = readText(out() / "index.html");
  const std::regex cell(
      "data-figure=\"([0-9]+)\" data-key=\"([a-z0-9_]+)\" data-value=\"([^\"]+)\">([^<]+)<");
  std::size_t cells = 0;
  for (std::sregex_iterator it(page.begin(), page.end(), cell), end; it != end; ++it, ++cells) {
    const std::string figure = (*it)[1], key = (*it)[2];
    const double value = std::stod((*it)[3]), shown = std::stod((*it)[4]);
    // data-value is written with 17 significant digits: it reads back as the JSON's double.
    EXPECT_EQ(value, number(figure, key)) << figure << "." << key;
    // The shown text has four significant digits (or is the integer itself).
    constexpr double kShownDigits = 5e-4;
    EXPECT_NEAR(shown, value, kShownDigits * std::abs(value) + 1e-300) << figure << "." << key;
  }
  std::size_t numbers = 0;
  for (const auto& [id, f] : json_->items()) numbers += f.at("numbers").size();
  EXPECT_EQ(cells, numbers) << "every number of figures.json is on the page, and only those";
  EXPECT_GT(numbers, 60u);
  // The command's --json carries the same figures.
  std::ifstream in(dir_->path() / "run.json");
  const auto run = nlohmann::json::parse(in);
  EXPECT_EQ(run.at("figures"), *json_);
}

// What the paper claims of its figures, on the regenerated numbers.
void FiguresCommand::checkClaims() {
  // Figure 1: some points' k nearest are one-sided, and the angle criterion closes their rings.
  EXPECT_GT(number("1", "one_sided_closed"), 0);
  EXPECT_GT(number("1", "shown_gap_nearest_deg"), 90);
  EXPECT_LE(number("1", "shown_gap_angle_deg"), 90);
  // Figure 2: deduplicated fans hold a few triangles per point, far fewer than before.
  EXPECT_LT(number("2", "triangles"), number("2", "triangles_before_dedup"));
  EXPECT_GT(number("2", "triangles_per_point"), 1.5);
  // Figure 3: the Laplacian slides points within the plane, the paper's operator much less.
  EXPECT_LT(number("3", "linsen_sliding"), 0.5 * number("3", "laplace_sliding"));
  EXPECT_LT(number("3", "linsen_angle_change_deg"), number("3", "laplace_angle_change_deg"));
  // Figure 5: smoothing brings the points nearer the surface.
  EXPECT_LT(number("5", "rms_after"), number("5", "rms_before"));
  // Figure 7: 42 % kept by both; Figure 8: 50 %, and M_colour keeps more colour edges.
  constexpr double kOnePoint = 1.0;  // rounding of the kept count
  EXPECT_NEAR(number("7", "points_out"), 0.42 * number("7", "points_in"), kOnePoint);
  EXPECT_NEAR(number("8", "points_out"), 0.5 * number("8", "points_in"), kOnePoint);
  EXPECT_GT(number("8", "edge_kept_with"), number("8", "edge_kept_without"));
  // Figure 11: 1000 %.
  EXPECT_NEAR(number("11", "ratio"), 10.0, 1.0 / number("11", "points_in"));
  // Figure 12: every point comes back, those the edits leave alone where they were.
  EXPECT_EQ(number("12", "points_out"), number("12", "points"));
  EXPECT_GT(number("12", "moved_level_points"), 0);
  // Figure 13: enhancement roughens the terrain, every filter keeps every point. (Whether the
  // low pass smooths it is issue 20's "stable filters": the page shows today's numbers.)
  EXPECT_GT(number("13", "enhance_roughness"), number("13", "input_roughness"));
  // Figure 14: the union drops points of each cloud inside the other, and the bunny's points
  // clear of the sphere are classified as the analytic answer says.
  EXPECT_EQ(number("14", "agree_a"), number("14", "checked_a"));
  EXPECT_LT(number("14", "kept_a"), number("14", "points_a"));
  EXPECT_LT(number("14", "kept_b"), number("14", "points_b"));
  // Figure 15: the overlap is thinned towards the single scans' spacing.
  EXPECT_LT(number("15", "points_out"),
            number("15", "points_scan0") + number("15", "points_scan1"));
  EXPECT_GT(number("15", "overlap_spacing_after"), number("15", "overlap_spacing_before"));
}

void FiguresCommand::checkBrowser() {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) GTEST_SKIP() << "chromium not installed (scripts/setup installs it)";
  const fs::path profile = dir_->path() / "profile";
  const fs::path dom = dir_->path() / "dom.html";
  const std::string command =
      std::string(chromium) +
      " --headless --no-sandbox --disable-gpu --disable-background-networking"
      " --disable-component-update --disable-sync --no-first-run --user-data-dir=" +
      profile.string() + " --virtual-time-budget=5000 --dump-dom file://" +
      (out() / "index.html").string() + " > " + dom.string() + " 2>/dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const std::string text = readText(dom);
  std::size_t panels = 0;
  for (const auto& [id, f] : json_->items()) panels += f.at("panels").size();
  EXPECT_NE(text.find("data-images=\"" + std::to_string(panels) + "\""), std::string::npos)
      << "the page's script did not count " << panels << " images";
  EXPECT_NE(text.find("data-images-failed=\"0\""), std::string::npos) << "some image did not load";
  EXPECT_NE(text.find("data-errors=\"0\""), std::string::npos) << "a script error occurred";
}

TEST_F(FiguresCommand, QuickRunMakesEveryFigureAndAPageThatShowsItsNumbersAndLoads) {
  for (const auto& [name, check] : std::vector<std::pair<const char*, void (FiguresCommand::*)()>>{
           {"every named figure, as valid images", &FiguresCommand::checkImages},
           {"the page's numbers are figures.json's", &FiguresCommand::checkNumbers},
           {"the numbers show what the paper claims", &FiguresCommand::checkClaims},
           {"the page loads in headless Chromium", &FiguresCommand::checkBrowser}}) {
    SCOPED_TRACE(name);
    (this->*check)();
    if (HasFatalFailure() || IsSkipped()) return;
  }
}

TEST(FiguresCommandOutput, RefusesAFileOrAnInputFolder) {
  PF_REQUIRE_DATA(bunny, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const fs::path file = dir / "taken.txt";
  std::ofstream(file) << "not a folder\n";
  RunResult r = runPointfan({"figures", "--quick", "--out", file.string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("pointfan: error: " + file.string()), std::string::npos) << r.err;
  EXPECT_EQ(readText(file), "not a folder\n");
  // The input mesh itself, and a folder inside the input data.
  r = runPointfan({"figures", "--quick", "--out", bunny.string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  const fs::path inside = bunny.parent_path() / "figures-here";
  r = runPointfan({"figures", "--quick", "--out", inside.string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("inside the input folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(inside));
  r = runPointfan({"figures", "--quick", "--only", "4", "--out", (dir / "x").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x" / "index.html"));
}

// Without the Stanford scans Figure 15 merges two virtual scans of the demo bunny, and says so.
TEST(FiguresCommandVirtualScans, MergeTwoVirtualScansWhenTheStanfordOnesAreNotUsed) {
  PF_REQUIRE_DATA(bunny, defaultData("meshes/bunny00.off"));
  TempDir dir;
  const RunResult r = runPointfan(
      {"figures", "--quick", "--no-stanford", "--only", "15", "--out", (dir / "figures").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream in(dir / "figures" / "figures.json");
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j.size(), 1u) << "--only 15 makes Figure 15 alone";
  const auto& numbers = j.at("15").at("numbers");
  EXPECT_EQ(numbers.at("stanford").get<double>(), 0.0);
  // The overlap reduction's aim (issue 20): the overlap's spacing within 10 % of the single scans'.
  constexpr double kSpacingTolerance = 0.1;
  EXPECT_NEAR(numbers.at("overlap_spacing_ratio").get<double>(), 1.0, kSpacingTolerance);
  const std::string page = readText(dir / "figures" / "index.html");
  EXPECT_NE(page.find("Figure 15 merges two virtual scans"), std::string::npos);
  EXPECT_NE(page.find("two virtual scans of CGAL's bunny00.off"), std::string::npos);
  // A --stanford folder without the scans is refused.
  const RunResult bad = runPointfan(
      {"figures", "--quick", "--stanford", dir.path().string(), "--out", (dir / "other").string()});
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_NE(bad.err.find("not the Stanford bunny's scans"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace pf::test
