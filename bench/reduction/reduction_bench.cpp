// Reduction benchmark: `reduction_bench [--points N] [--keep F] [--no-wlop] [--json PATH]
// [--weights d=1,p=1,...] [--k 8] [--only-ours]` (`--help` lists them).
// Samples bunny00.off area-uniformly (fixed seed), reduces it to F with our information
// content (Linsen 2001, Section 5.1) and with CGAL's hierarchy, grid and WLOP simplification at
// (about) the same output count, and measures each result by the distance from the original
// points to its triangle fans (pointcloud/fan_distance.h distanceToFans). Prints one JSON object.

#include "bench/bench_cli.h"
#include "bench/reduction/cgal_peer.h"

#include "pointcloud/fan_distance.h"
#include "pointcloud/io.h"
#include "pointcloud/reduction.h"
#include "pointcloud/sampling.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

namespace {

using namespace pf;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

nlohmann::json measure(const std::vector<Eigen::Vector3d>& original,
                       const std::vector<Eigen::Vector3d>& result, double secs) {
  pointcloud::PointCloud c;
  c.positions = result;
  const auto d = pointcloud::distanceToFans(original, c);
  return {{"points", result.size()},
          {"seconds", secs},
          {"fan_distance_mean", d.mean},
          {"fan_distance_p95", d.p95},
          {"fan_distance_max", d.max}};
}

// Searches a peer's size parameter (monotone: larger = fewer points) for `target` points
// within 2 %, in at most `tries` runs; returns the closest run.
template <typename Run>
bench::PeerResult matchCount(std::size_t target, double lo, double hi, int tries, Run run,
                             double& chosen) {
  bench::PeerResult best;
  double bestError = 1e300;
  for (int t = 0; t < tries; ++t) {
    const double mid = std::sqrt(lo * hi);  // the parameter acts on a log scale
    bench::PeerResult r = run(mid);
    const double error = std::abs(double(r.points.size()) - double(target)) / double(target);
    if (error < bestError) bestError = error, best = std::move(r), chosen = mid;
    if (error < 0.02) break;
    if (r.points.size() > target)
      lo = mid;
    else
      hi = mid;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 1000000;
  double keep = 0.1;
  bool wlop = true, oursOnly = false;
  std::string jsonPath;
  pointcloud::InformationWeights weights;  // the paper's full M by default
  int ringK = 8;                           // our reduction's rings (the measure keeps k = 8)
  std::string weightsText;
  CLI::App app{
      "Reduction by information content (Linsen 2001, 5.1) against CGAL's hierarchy, "
      "grid and WLOP simplification at the same output count, on bunny00.off samples",
      "reduction_bench"};
  app.add_option("--points", n, "Points sampled from bunny00.off")->capture_default_str();
  app.add_option("--keep", keep, "Fraction of the points to keep")->capture_default_str();
  app.add_flag(
      "--no-wlop", [&](std::int64_t) { wlop = false; }, "Leave out CGAL's WLOP (slow)");
  app.add_option("--json", jsonPath, "Also write the JSON object to PATH");
  app.add_option("--k", ringK, "Neighbours of our reduction's rings")->capture_default_str();
  app.add_option("--weights", weightsText, "Weights of M, e.g. d=1,p=1,c=1,u=1 (default: all 1)");
  app.add_flag("--only-ours", oursOnly, "Run our reduction only, no CGAL peer");
  if (const int code = bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  if (!weightsText.empty()) {
    try {
      weights = pointcloud::parseInformationWeights(weightsText);
    } catch (const std::exception& e) {
      std::cerr << "reduction_bench: --weights " << weightsText << ": " << e.what() << "\n";
      return 2;
    }
  }
  const char* dataDir = std::getenv("PF_DATA_DIR");
  const std::filesystem::path mesh =
      std::filesystem::path(dataDir ? dataDir : PF_DEFAULT_DATA_DIR) / "meshes" / "bunny00.off";
  if (!std::filesystem::exists(mesh)) {
    std::cerr << "reduction_bench: " << mesh << " not found (run scripts/setup)\n";
    return 2;
  }
  const pointcloud::PointCloud cloud =
      pointcloud::sampleSurface(pointcloud::readMesh(mesh), n, /*seed=*/1);
  const std::size_t target = std::size_t(std::llround(keep * double(n)));
  nlohmann::json out;
  out["input"] = {{"mesh", mesh.string()}, {"points", n}, {"keep", keep}, {"target", target}};

  pointcloud::ReductionOptions opt;
  opt.targetPoints = target;
  opt.recordDetails = false;
  opt.weights = weights;
  opt.k = ringK;
  out["k"] = ringK;
  out["weights"] = {{"d", weights.d}, {"p", weights.p}, {"c", weights.c}, {"u", weights.u}};
  auto t0 = std::chrono::steady_clock::now();
  const auto ours = pointcloud::reducePointCloud(cloud, opt);
  const double oursSeconds = seconds(t0);
  out["pointfan"] = measure(cloud.positions, ours.cloud.positions, oursSeconds);
  out["pointfan"]["seconds_neighbourhoods"] = ours.secondsNeighbourhoods;
  out["pointfan"]["seconds_reduction"] = ours.secondsReduction;
  std::cerr << "pointfan: " << out["pointfan"].dump() << "\n";

  if (oursOnly) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  opt.recordDetails = true;
  t0 = std::chrono::steady_clock::now();
  const auto withDetails = pointcloud::reducePointCloud(cloud, opt);
  out["pointfan_with_hierarchy"] = {{"seconds", seconds(t0)},
                                    {"records", withDetails.hierarchy.records()}};

  opt.recordDetails = false;
  opt.weights = pointcloud::InformationWeights{1, 0, 0, 0, 0};
  t0 = std::chrono::steady_clock::now();
  const auto byDistance = pointcloud::reducePointCloud(cloud, opt);
  out["pointfan_md_only"] = measure(cloud.positions, byDistance.cloud.positions, seconds(t0));

  const auto box = pointcloud::boundingBox(cloud.positions);
  const double diag = box.diagonal().norm();
  double chosen = 0;
  const auto grid = matchCount(
      target, 1e-4 * diag, 0.1 * diag, 12,
      [&](double cell) { return bench::cgalGridSimplify(cloud.positions, cell); }, chosen);
  out["cgal_grid"] = measure(cloud.positions, grid.points, grid.seconds);
  out["cgal_grid"]["cell"] = chosen;
  std::cerr << "cgal grid: " << out["cgal_grid"].dump() << "\n";

  // Cluster size 1 / keep with CGAL's default variation gives about the target; adjusted.
  const auto hier = matchCount(
      target, 2, 100, 8,
      [&](double size) {
        return bench::cgalHierarchySimplify(cloud.positions, unsigned(std::lround(size)), 0.333);
      },
      chosen);
  out["cgal_hierarchy"] = measure(cloud.positions, hier.points, hier.seconds);
  out["cgal_hierarchy"]["size"] = std::lround(chosen);
  std::cerr << "cgal hierarchy: " << out["cgal_hierarchy"].dump() << "\n";

  if (wlop) {
    const auto w = bench::cgalWlop(cloud.positions, 100.0 * keep);
    out["cgal_wlop"] = measure(cloud.positions, w.points, w.seconds);
    std::cerr << "cgal wlop: " << out["cgal_wlop"].dump() << "\n";
  }
  const std::string text = out.dump(2);
  if (!jsonPath.empty()) {
    std::ofstream(jsonPath) << text << "\n";
  }
  std::cout << text << "\n";
  return 0;
}
