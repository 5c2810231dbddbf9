// End-to-end: `pointfan merge` on real scans, its JSON keys, refusal of scans that do not
// overlap (exit 1, nothing written), usage errors (exit 2).

#include "pointcloud/io.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <fstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

// Three neighbouring bunny scans at their bun.conf poses, the last two turned by 4 degrees
// about the vertical and moved 3 mm: `merge --conf` must put them back.
TEST(MergeCommand, RefinesPerturbedBunnyScans) {
  PF_REQUIRE_DATA(dir, sharedData("stanford-bunny/data"));
  TempDir tmp;
  std::ofstream(tmp / "three.conf")
      << "bmesh " << (dir / "bun000.ply").string() << " 0 0 0 0 0 0 1\n"
      << "bmesh " << (dir / "bun045.ply").string()
      << " -0.049 -0.000383981 -0.0109223 0.00548449 -0.26 -0.0038555 0.96\n"
      << "bmesh " << (dir / "bun315.ply").string()
      << " -0.0035 -1.36122e-05 -0.0129064 0.00449209 0.41 -0.00976512 0.91\n";
  const auto r = runPointfan({"merge", "--conf", (tmp / "three.conf").string(), "--out",
                              (tmp / "merged.ply").string(), "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = stdoutJson(r);
  ASSERT_TRUE(j.contains("scans"));
  ASSERT_EQ(j["scans"].size(), 3u);
  std::size_t points = 0;
  for (const auto& s : j["scans"]) {
    EXPECT_TRUE(s.contains("file"));
    EXPECT_EQ(s["pose"].size(), 16u);
    EXPECT_GT(s["fitness"].get<double>(), 0.2);
    EXPECT_GT(s["rmse"].get<double>(), 0.0);
    points += s["points"].get<std::size_t>();
  }
  EXPECT_EQ(j["points_in"].get<std::size_t>(), points);
  EXPECT_TRUE(j["converged"].get<bool>());
  EXPECT_GT(j["overlap_points"].get<std::size_t>(), 0u);
  EXPECT_LT(j["points_out"].get<std::size_t>(), points);
  for (const char* key :
       {"registration", "merge", "overlap_smoothing", "overlap_reduction", "total"})
    EXPECT_TRUE(j["seconds"].contains(key)) << key;
  // The first pose is fixed; the others went back to bun.conf's within a degree and 1 mm
  // (bun045: t = (-0.0520211, -0.000383981, -0.0109223)).
  const auto& p0 = j["scans"][0]["pose"];
  for (int k = 0; k < 16; ++k) EXPECT_DOUBLE_EQ(p0[k].get<double>(), k % 5 == 0 ? 1.0 : 0.0);
  const auto& p1 = j["scans"][1]["pose"];
  EXPECT_NEAR(p1[3].get<double>(), -0.0520211, 1e-3);
  EXPECT_NEAR(p1[11].get<double>(), -0.0109223, 1e-3);
  const auto merged = pointcloud::readPointCloud(tmp / "merged.ply");
  EXPECT_EQ(merged.size(), j["points_out"].get<std::size_t>());
  ASSERT_NE(merged.scalar("scan_id"), nullptr);
}

TEST(MergeCommand, ScansThatDoNotOverlapAreRefused) {
  PF_REQUIRE_DATA(scan, sharedData("stanford-bunny/data/bun000.ply"));
  TempDir tmp;
  auto far = pointcloud::readPointCloud(scan);
  for (auto& p : far.positions) p.x() += 5.0;  // 5 m away: nothing near
  pointcloud::writePly(tmp / "far.ply", far);
  const auto out = tmp / "merged.ply";
  const auto r = runPointfan({"merge", scan.string(), (tmp / "far.ply").string(), "--poses",
                              "refine", "--out", out.string(), "--quiet"});
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("registration failed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("far.ply"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(MergeCommand, GivenPosesWithoutOverlapProcessingConcatenates) {
  PF_REQUIRE_DATA(conf, sharedData("stanford-bunny/data/bun.conf"));
  PF_REQUIRE_DATA(dir, sharedData("stanford-bunny/data"));
  TempDir tmp;
  std::ofstream(tmp / "two.conf") << "bmesh " << (dir / "bun000.ply").string() << " 0 0 0 0 0 0 1\n"
                                  << "bmesh " << (dir / "bun045.ply").string()
                                  << " -0.0520211 -0.000383981 -0.0109223 0.00548449 -0.294635 "
                                     "-0.0038555 0.955586\n";
  const auto r = runPointfan({"merge", "--conf", (tmp / "two.conf").string(), "--poses", "given",
                              "--no-overlap-smoothing", "--no-overlap-reduction", "--out",
                              (tmp / "m.ply").string(), "--json", "-", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = stdoutJson(r);
  EXPECT_EQ(j["points_in"], j["points_out"]);
  EXPECT_FALSE(j["seconds"].contains("overlap_smoothing"));
  EXPECT_FALSE(j["seconds"].contains("overlap_reduction"));
  EXPECT_FALSE(j.contains("converged"));  // nothing was registered
  EXPECT_NEAR(j["scans"][1]["pose"][3].get<double>(), -0.0520211, 1e-12);
  // Nothing reduced: no reduction named, the overlap's spacing unchanged.
  EXPECT_FALSE(j.contains("overlap_reduction"));
  EXPECT_EQ(j["overlap_spacing_after"], j["overlap_spacing_before"]);
}

// The overlap reduction: the paper's information content by default, thinning on request;
// --json names it and reports the overlap's spacing before and after against the single
// scans'. The default reaches the single scans' spacing within 10 % (the bound).
TEST(MergeCommand, OverlapReductionIsNamedAndReportsTheSpacing) {
  PF_REQUIRE_DATA(dir, sharedData("stanford-bunny/data"));
  TempDir tmp;
  std::ofstream(tmp / "two.conf") << "bmesh " << (dir / "bun000.ply").string() << " 0 0 0 0 0 0 1\n"
                                  << "bmesh " << (dir / "bun045.ply").string()
                                  << " -0.0520211 -0.000383981 -0.0109223 0.00548449 -0.294635 "
                                     "-0.0038555 0.955586\n";
  for (const std::string reduction : {"", "information", "thinning"}) {
    std::vector<std::string> args = {"merge", "--conf", (tmp / "two.conf").string(), "--poses",
                                     "given", "--out",  (tmp / "m.ply").string(),    "--json",
                                     "-",     "--quiet"};
    if (!reduction.empty()) args.insert(args.end(), {"--overlap-reduction", reduction});
    const auto r = runPointfan(args);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = stdoutJson(r);
    EXPECT_EQ(j["overlap_reduction"], reduction.empty() ? "information" : reduction);
    const double single = j["single_scan_spacing"].get<double>();
    const double before = j["overlap_spacing_before"].get<double>();
    const double after = j["overlap_spacing_after"].get<double>();
    EXPECT_GT(single, 0.0);
    EXPECT_LT(before, 0.8 * single);  // two scans: denser than one
    EXPECT_GT(after, before);
    constexpr double kSpacingTolerance = 0.10;  // the bound
    if (reduction != "thinning") {
      EXPECT_NEAR(after / single, 1.0, kSpacingTolerance);
    }
    EXPECT_LT(j["overlap_points_after"].get<std::size_t>(), j["overlap_points"].get<std::size_t>());
    EXPECT_GT(j["overlap_single_scan_points"].get<double>(), 0.0);
  }
}

TEST(MergeCommand, UsageErrors) {
  TempDir tmp;
  const auto both =
      runPointfan({"merge", "--conf", "a.conf", "b.ply", "--out", (tmp / "o.ply").string()});
  EXPECT_EQ(both.exitCode, 2);
  EXPECT_EQ(both.err.rfind("pointfan: error: ", 0), 0u) << both.err;
  const auto none = runPointfan({"merge", "--out", (tmp / "o.ply").string()});
  EXPECT_EQ(none.exitCode, 2);
  const auto missing = runPointfan(
      {"merge", "--conf", (tmp / "absent.conf").string(), "--out", (tmp / "o.ply").string()});
  EXPECT_EQ(missing.exitCode, 2);
  EXPECT_NE(missing.err.find("absent.conf"), std::string::npos) << missing.err;
  const auto badMode =
      runPointfan({"merge", "x.ply", "--poses", "magic", "--out", (tmp / "o.ply").string()});
  EXPECT_EQ(badMode.exitCode, 2);
  EXPECT_FALSE(fs::exists(tmp / "o.ply"));
}

}  // namespace
}  // namespace pf::test
