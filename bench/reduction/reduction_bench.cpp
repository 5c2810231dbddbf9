// Reduction benchmark: `reduction_bench [--points N] [--keep F] [--no-wlop] [--json PATH]
// [--weights d=1,p=1,...] [--k 8] [--only-ours] [--repeat 3] [--threads N]` (`--help` lists
// them).
// Samples bunny00.off area-uniformly (fixed seed), reduces it to F with our information
// content (Linsen 2001, Section 5.1) and with CGAL's hierarchy, grid and WLOP simplification at
// (about) the same output count, and measures each result by the distance from the original
// points to its triangle fans (pointcloud/fan_distance.h distanceToFans). Prints one JSON object
// with the machine, the commit and every method's threads (bench/bench_report.h). The peers'
// parameters are searched first (untimed); then every method runs --repeat times, ours and
// CGAL's alternating (ours, ours with hierarchy, ours by distance, grid, hierarchy, WLOP,
// again): `seconds` is the median, `seconds_runs` every run, the distances are of the first.

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "bench/reduction/cgal_peer.h"

#include "pointcloud/fan_distance.h"
#include "pointcloud/io.h"
#include "pointcloud/reduction.h"
#include "pointcloud/sampling.h"

#include <oneapi/tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>

namespace {

using namespace pf;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The result's size and distances; its times are added by bench::putTime.
nlohmann::json measure(const std::vector<Eigen::Vector3d>& original,
                       const std::vector<Eigen::Vector3d>& result) {
  pointcloud::PointCloud c;
  c.positions = result;
  const auto d = pointcloud::distanceToFans(original, c);
  return {{"points", result.size()},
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
    const std::size_t count = r.points.size();  // read before r is moved from
    const double error = std::abs(double(count) - double(target)) / double(target);
    if (error < bestError) bestError = error, best = std::move(r), chosen = mid;
    if (error < 0.02) break;
    if (count > target)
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
  std::string rings = pointcloud::ringsName(pointcloud::ReductionOptions{}.rings);
  app.add_option("--rings", rings, "Our rings: angle (Section 3) or nearest (the k nearest)")
      ->capture_default_str();
  app.add_option("--weights", weightsText, "Weights of M, e.g. d=1,p=1,c=1,u=1 (default: all 1)");
  app.add_flag("--only-ours", oursOnly, "Run our reduction only, no CGAL peer");
  int repeat = 3;
  app.add_option("--repeat", repeat, "Runs of every method, ours and CGAL's alternating")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  unsigned threads = 0;
  app.add_option("--threads", threads, "Threads of ours and of CGAL's WLOP (TBB; 0 = all cores)")
      ->capture_default_str();
  if (const int code = bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  const std::size_t parallelism = threads > 0 ? threads : std::thread::hardware_concurrency();
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, parallelism);
  const auto threadsUsed =
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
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
  nlohmann::json out = bench::reportHeader(repeat);
  // CGAL's grid and hierarchy simplification have no parallel version; WLOP runs with
  // Parallel_if_available_tag on the same TBB limit as ours.
  out["threads"] = {{"pointfan", threadsUsed},
                    {"cgal_grid", 1},
                    {"cgal_hierarchy", 1},
                    {"cgal_wlop", threadsUsed}};
  out["input"] = {{"mesh", mesh.string()}, {"points", n}, {"keep", keep}, {"target", target}};

  pointcloud::ReductionOptions opt;
  opt.targetPoints = target;
  opt.recordDetails = false;
  opt.weights = weights;
  opt.k = ringK;
  opt.rings = pointcloud::parseReductionRings(rings);
  out["k"] = ringK;
  out["rings"] = rings;
  out["weights"] = {{"d", weights.d}, {"p", weights.p}, {"c", weights.c}, {"u", weights.u}};
  // The peers' size parameters, searched for our output count (not timed).
  const auto box = pointcloud::boundingBox(cloud.positions);
  const double diag = box.diagonal().norm();
  double cell = 0, clusterSize = 0;
  if (!oursOnly) {
    matchCount(
        target, 1e-4 * diag, 0.1 * diag, 12,
        [&](double c) { return bench::cgalGridSimplify(cloud.positions, c); }, cell);
    // Cluster size 1 / keep with CGAL's default variation gives about the target; adjusted.
    matchCount(
        target, 2, 100, 8,
        [&](double size) {
          return bench::cgalHierarchySimplify(cloud.positions, unsigned(std::lround(size)), 0.333);
        },
        clusterSize);
  }
  std::map<std::string, std::vector<double>> runs;
  for (int run = 0; run < repeat; ++run) {
    const bool first = run == 0;
    opt.recordDetails = false;
    opt.weights = weights;
    auto t0 = std::chrono::steady_clock::now();
    const auto ours = pointcloud::reducePointCloud(cloud, opt);
    runs["pointfan"].push_back(seconds(t0));
    runs["pointfan/seconds_neighbourhoods"].push_back(ours.secondsNeighbourhoods);
    runs["pointfan/seconds_reduction"].push_back(ours.secondsReduction);
    if (first) {
      out["pointfan"] = measure(cloud.positions, ours.cloud.positions);
      std::cerr << "pointfan: " << out["pointfan"].dump() << "\n";
    }
    if (oursOnly) continue;
    opt.recordDetails = true;
    t0 = std::chrono::steady_clock::now();
    const auto withDetails = pointcloud::reducePointCloud(cloud, opt);
    runs["pointfan_with_hierarchy"].push_back(seconds(t0));
    if (first) out["pointfan_with_hierarchy"] = {{"records", withDetails.hierarchy.records()}};

    opt.recordDetails = false;
    opt.weights = pointcloud::InformationWeights{1, 0, 0, 0, 0};
    t0 = std::chrono::steady_clock::now();
    const auto byDistance = pointcloud::reducePointCloud(cloud, opt);
    runs["pointfan_md_only"].push_back(seconds(t0));
    if (first) out["pointfan_md_only"] = measure(cloud.positions, byDistance.cloud.positions);

    const auto grid = bench::cgalGridSimplify(cloud.positions, cell);
    runs["cgal_grid"].push_back(grid.seconds);
    if (first) {
      out["cgal_grid"] = measure(cloud.positions, grid.points);
      out["cgal_grid"]["cell"] = cell;
      std::cerr << "cgal grid: " << out["cgal_grid"].dump() << "\n";
    }
    const auto hier =
        bench::cgalHierarchySimplify(cloud.positions, unsigned(std::lround(clusterSize)), 0.333);
    runs["cgal_hierarchy"].push_back(hier.seconds);
    if (first) {
      out["cgal_hierarchy"] = measure(cloud.positions, hier.points);
      out["cgal_hierarchy"]["size"] = std::lround(clusterSize);
      std::cerr << "cgal hierarchy: " << out["cgal_hierarchy"].dump() << "\n";
    }
    if (wlop) {
      const auto w = bench::cgalWlop(cloud.positions, 100.0 * keep);
      runs["cgal_wlop"].push_back(w.seconds);
      if (first) {
        out["cgal_wlop"] = measure(cloud.positions, w.points);
        std::cerr << "cgal wlop: " << out["cgal_wlop"].dump() << "\n";
      }
    }
  }
  // "method" -> seconds, "method/key" -> key of that method.
  for (const auto& [name, r] : runs) {
    const auto slash = name.find('/');
    if (slash == std::string::npos)
      bench::putTime(out[name], "seconds", r);
    else
      bench::putTime(out[name.substr(0, slash)], name.substr(slash + 1), r);
  }
  if (oursOnly) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  const std::string text = out.dump(2);
  if (!jsonPath.empty()) {
    std::ofstream(jsonPath) << text << "\n";
  }
  std::cout << text << "\n";
  return 0;
}
