// Modelling benchmark: `modelling_bench [--points N] [--csg-points M] [--hierarchy H.pfh]
// [--threads T] [--json PATH] [--random-csg] [--repeat 3]` (--help lists them with their defaults).
// Times (Linsen 2001, Section 6) a multiresolution edit (a rotation of a capped region with a
// falloff, applied to the coarse level, every detail reinserted) and a low-pass filter on a
// hierarchy of N = 1,000,000 points (a bumpy sphere, reduced to 5 %), and CSG (union) of two
// overlapping spheres of M = 500,000 points each. The hierarchy is built once (not timed) and,
// with --hierarchy, kept in that .pfh file for later runs. Prints one JSON object, with the
// machine, the commit and the threads (bench/bench_report.h). No peer: each timed step (edit,
// filter, CSG) runs --repeat times in turn (edit, filter, CSG, again); `seconds` is the
// median, `seconds_runs` every run, and the counts are of the first run.

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "bench/thread_limit.h"
#include "pointcloud/csg.h"
#include "pointcloud/editing.h"
#include "pointcloud/hierarchy.h"
#include "pointcloud/reduction.h"
#include "pointcloud/spectrum.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>

namespace {

using namespace pf;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// n points uniformly at random on the sphere (fixed seed): irregular fans, the harder case.
pointcloud::PointCloud randomSphere(std::size_t n, double radius, const Eigen::Vector3d& center,
                                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss;
  pointcloud::PointCloud c;
  c.positions.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    c.positions.push_back(center + radius * d.normalized());
  }
  return c;
}

// n points on a Fibonacci spiral of the sphere (near-uniform), radially bumped by `bump`.
pointcloud::PointCloud sphere(std::size_t n, double radius, const Eigen::Vector3d& center,
                              double bump) {
  pointcloud::PointCloud c;
  c.positions.reserve(n);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d d(r * std::cos(golden * double(i)), r * std::sin(golden * double(i)), z);
    const double s =
        1.0 + bump * std::sin(20 * d.x()) * std::sin(20 * d.y()) * std::sin(20 * d.z());
    c.positions.push_back(center + radius * s * d);
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 1000000, m = 500000;
  int threads = 0;
  std::string hierarchyPath, jsonPath;
  bool randomCsg = false;
  CLI::App app{
      "Modelling benchmark (Linsen 2001, Section 6): edit, filter and CSG; one JSON object"};
  app.add_option("--points", n, "Points of the hierarchy (a bumpy sphere, reduced to 5 %)")
      ->capture_default_str();
  app.add_option("--csg-points", m, "Points of each of the two CSG spheres")->capture_default_str();
  app.add_option("--hierarchy", hierarchyPath,
                 "Keep the hierarchy in this .pfh file (read when it holds --points points)");
  app.add_option("--threads", threads, "Threads (0 = all cores)")->capture_default_str();
  app.add_option("--json", jsonPath, "Write the JSON to this file instead of stdout (- = stdout)");
  app.add_flag("--random-csg", randomCsg,
               "CSG of uniformly random sphere samples (default: Fibonacci, near-uniform)");
  int repeat = 3;
  app.add_option("--repeat", repeat, "Runs of every timed step")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  const pf::bench::ThreadLimit limit(threads);
  nlohmann::json out = pf::bench::reportHeader(repeat);
  out["order"] = "edit, filter, CSG, repeated (no peer)";
  out["threads"] = {{"pointfan", pf::bench::ThreadLimit::active()}};
  out["points"] = n;
  out["csg_points"] = m;

  // The hierarchy (setup, not timed against the targets).
  pointcloud::MultiresolutionHierarchy h;
  auto start = std::chrono::steady_clock::now();
  if (!hierarchyPath.empty() && std::filesystem::exists(hierarchyPath) &&
      pointcloud::readHierarchy(hierarchyPath, 0).hierarchy.totalPoints == n) {
    h = pointcloud::readHierarchy(hierarchyPath).hierarchy;
    out["setup"] = {{"hierarchy_read_seconds", seconds(start)}};
  } else {
    pointcloud::ReductionOptions o;
    o.keepFraction = 0.05;
    o.threads = threads;
    h = pointcloud::reducePointCloud(sphere(n, 1.0, Eigen::Vector3d::Zero(), 0.01), o).hierarchy;
    out["setup"] = {{"reduction_seconds", seconds(start)}};
    if (!hierarchyPath.empty()) pointcloud::writeHierarchy(hierarchyPath, h);
  }
  out["coarse_points"] = h.coarse.size();

  // Edit: turn the cap around +z by 30 degrees about the z axis, smooth falloff.
  pointcloud::Edit e;
  e.kind = pointcloud::EditKind::Rotation;
  e.axis = Eigen::Vector3d::UnitZ();
  e.angle = M_PI / 6;
  e.region.shape = pointcloud::RegionShape::Sphere;
  e.region.center = Eigen::Vector3d(0, 0, 1);
  e.region.radius = 0.5;
  e.region.falloff = 0.3;
  // Filter: low pass at the 25 % level. CSG: union of two overlapping unit spheres.
  // Near-uniform (Fibonacci) samples, or with --random-csg uniformly random ones.
  const pointcloud::PointCloud a = randomCsg ? randomSphere(m, 1.0, Eigen::Vector3d::Zero(), 1)
                                             : sphere(m, 1.0, Eigen::Vector3d::Zero(), 0.0);
  const pointcloud::PointCloud b = randomCsg
                                       ? randomSphere(m, 1.0, Eigen::Vector3d(1.0, 0.3, -0.2), 2)
                                       : sphere(m, 1.0, Eigen::Vector3d(1.0, 0.3, -0.2), 0.0);
  out["csg_sampling"] = randomCsg ? "uniformly random" : "Fibonacci (near-uniform)";
  pointcloud::CsgOptions co;
  co.threads = threads;
  std::vector<double> editRuns, reinsertionRuns, filterRuns, csgRuns, csgNeighbourhoodRuns,
      csgFanRuns, csgClassificationRuns;
  pointcloud::CsgResult u;
  for (int run = 0; run < repeat; ++run) {
    start = std::chrono::steady_clock::now();
    const pointcloud::EditResult edited = pointcloud::editHierarchy(h, 0.0, {e}, threads);
    editRuns.push_back(seconds(start));
    reinsertionRuns.push_back(edited.secondsReinsertion);
    if (run == 0)
      out["edit"] = {{"points_out", edited.cloud.size()}, {"moved_points", edited.movedPoints}};

    start = std::chrono::steady_clock::now();
    const pointcloud::LevelCloud filtered =
        pointcloud::filteredCloud(h, pointcloud::lowPassFilter(0.25));
    filterRuns.push_back(seconds(start));
    if (run == 0) out["filter"] = {{"points_out", filtered.cloud.size()}};

    start = std::chrono::steady_clock::now();
    pointcloud::CsgResult r = pointcloud::csg(a, b, pointcloud::CsgOperation::Union, co);
    csgRuns.push_back(seconds(start));
    csgNeighbourhoodRuns.push_back(r.secondsNeighbourhoods);
    csgFanRuns.push_back(r.secondsFans);
    csgClassificationRuns.push_back(r.secondsClassification);
    if (run == 0) u = std::move(r);
  }
  pf::bench::putTime(out["edit"], "seconds", editRuns);
  pf::bench::putTime(out["edit"], "seconds_reinsertion", reinsertionRuns);
  pf::bench::putTime(out["filter"], "seconds", filterRuns);

  out["csg"] = {{"points_out", u.cloud.size()},
                {"voted_pieces", u.componentsA + u.componentsB},
                {"band_votes", u.bandVotes},
                {"split_votes", u.splitVotes},
                {"crossing_edges", u.crossingsA + u.crossingsB}};
  pf::bench::putTime(out["csg"], "seconds", csgRuns);
  pf::bench::putTime(out["csg"], "seconds_neighbourhoods", csgNeighbourhoodRuns);
  pf::bench::putTime(out["csg"], "seconds_fans", csgFanRuns);
  pf::bench::putTime(out["csg"], "seconds_classification", csgClassificationRuns);
  // Against the analytic spheres: points farther than two spacings from the other sphere must
  // be classified exactly; nearer ones may follow the fans' chords instead of the sphere.
  const Eigen::Vector3d cb(1.0, 0.3, -0.2);
  const double width = 2.0 * std::sqrt(4 * M_PI / double(m));
  std::size_t wrongOutsideBand = 0, wrongInBand = 0;
  double wrongFarthest = 0;  // distance of the farthest misclassified point to the other sphere
  auto check = [&](const pointcloud::PointCloud& c, const std::vector<std::uint8_t>& inside,
                   const Eigen::Vector3d& other) {
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double r = (c.positions[i] - other).norm();
      const bool wrong = (inside[i] != 0) != (r < 1.0);
      (std::abs(r - 1.0) > width ? wrongOutsideBand : wrongInBand) += wrong ? 1 : 0;
      if (wrong) wrongFarthest = std::max(wrongFarthest, std::abs(r - 1.0));
    }
  };
  check(a, u.aInsideB, cb);
  check(b, u.bInsideA, Eigen::Vector3d::Zero());
  out["csg"]["misclassified_outside_band"] = wrongOutsideBand;
  out["csg"]["misclassified_in_band"] = wrongInBand;
  out["csg"]["band_width"] = width;
  out["csg"]["misclassified_farthest"] = wrongFarthest;
  out["target_seconds"] = 5.0;
  const std::string text = out.dump(2);
  if (jsonPath.empty() || jsonPath == "-") {
    std::cout << text << "\n";
  } else {
    std::ofstream(jsonPath) << text << "\n";
  }
  return 0;
}
