// baseline_peer: one baseline's library function called directly on a point cloud, timed on
// its own, as the reference that `pointfan reconstruct --settings defaults` is checked against
// (bench/baselines/run.py).
//
//   baseline_peer IN.ply --method M [--threads N] [--seed S] --json OUT.json
//
// M is one of cgal-delaunay, cgal-alpha, cgal-poisson, pcl-gp3, pcl-hoppe, open3d-bpa. The
// file is read with pointfan's reader (untimed). Where a method's radius has no library
// default (pcl-gp3, open3d-bpa), it is a multiple of s, the median nearest-neighbour distance,
// computed with pointcloud::KnnIndex as pointfan does and timed apart ("spacing"). The JSON
// holds method, points, faces, vertices, threads, seconds.{library, conversion, spacing, read,
// total}, parameters and choices.

#include "bench/baselines/peer.h"
#include "bench/bench_cli.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/progress.h"

#include <omp.h>
#include <oneapi/tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace {

using pf::bench::peer::PeerResult;

const std::vector<std::string> kMethods = {"cgal-delaunay", "cgal-alpha", "cgal-poisson",
                                           "pcl-gp3",       "pcl-hoppe",  "open3d-bpa"};

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The median distance from each point to its nearest other point, as baselines::medianSpacing
// computes it (pointfan's s).
double medianSpacing(const std::vector<Eigen::Vector3d>& positions, int threads) {
  if (positions.size() < 2) throw pf::InputError("points: fewer than 2, no spacing");
  const pf::pointcloud::KnnIndex index(positions, threads);
  pf::pointcloud::KnnOptions options;
  options.threads = threads;
  std::vector<double> d = index.allNearest(1, options).squaredDistances;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return std::sqrt(d[d.size() / 2]);
}

PeerResult runMethod(const std::string& method, const pf::pointcloud::PointCloud& cloud,
                     unsigned seed, int threads) {
  namespace peer = pf::bench::peer;
  if (method == "cgal-delaunay") return peer::runCgalDelaunay(cloud, seed);
  if (method == "cgal-alpha") return peer::runCgalAlpha(cloud, seed);
  if (method == "cgal-poisson") return peer::runCgalPoisson(cloud, seed);
  if (method == "pcl-hoppe") return peer::runPclHoppe(cloud);
  // The radius-based methods: s first, timed apart from the library.
  const auto start = std::chrono::steady_clock::now();
  const double spacing = medianSpacing(cloud.positions, threads);
  const double spacingSeconds = secondsSince(start);
  PeerResult result =
      method == "pcl-gp3" ? peer::runPclGp3(cloud, spacing) : peer::runOpen3dBpa(cloud, spacing);
  result.seconds["spacing"] = spacingSeconds;
  result.parameters["spacing"] = spacing;
  result.choices["spacing"] = "median nearest-neighbour distance (pointcloud::KnnIndex)";
  return result;
}

int run(const std::string& input, const std::string& method, int threads, unsigned seed,
        const std::string& jsonPath) {
  const auto total = std::chrono::steady_clock::now();
  // Thread counts of the libraries' own parallel loops (TBB: CGAL, pointfan's kNN; OpenMP: PCL,
  // Open3D), 0 = all cores as in pointfan.
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) {
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  threads);
    omp_set_num_threads(threads);
  }
  auto start = std::chrono::steady_clock::now();
  const pf::pointcloud::PointCloud cloud = pf::pointcloud::readFile(input).mesh.vertices;
  const double readSeconds = secondsSince(start);
  if (cloud.size() < 4) throw pf::InputError("points: " + method + " needs at least 4 points");

  PeerResult result = runMethod(method, cloud, seed, threads);
  result.seconds["read"] = readSeconds;
  result.seconds["total"] = secondsSince(total);

  nlohmann::json json;
  json["method"] = method;
  json["input"] = input;
  json["points"] = cloud.size();
  json["faces"] = result.faces;
  json["vertices"] = result.vertices;
  json["threads"] = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  json["seconds"] = result.seconds;
  json["parameters"] = result.parameters;
  json["choices"] = result.choices;
  const std::string text = json.dump(2) + "\n";
  if (jsonPath == "-") {
    std::cout << text;
  } else {
    std::ofstream out(jsonPath);
    out << text;
    if (!out) throw pf::InputError(jsonPath + ": cannot be written");
    std::cout << method << ": " << result.faces << " faces, " << result.vertices
              << " vertices from " << cloud.size() << " points, library "
              << result.seconds.at("library") << " s\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "One baseline's library function called directly, at the settings of `pointfan "
      "reconstruct --settings defaults`, its own time apart (bench/baselines/run.py)"};
  std::string input, method, jsonPath;
  int threads = 0;
  unsigned seed = 1;
  app.add_option("input", input, "Point cloud (.ply, .off, .xyz, .pcd; normals where needed)")
      ->required();
  app.add_option("--method", method, "Baseline")->required()->check(CLI::IsMember(kMethods));
  app.add_option("--threads", threads, "Worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--seed", seed, "Seed of CGAL's default random generator, as pointfan's --seed")
      ->capture_default_str();
  app.add_option("--json", jsonPath, "Write the figures as JSON to PATH (- = stdout)")
      ->required()
      ->type_name("PATH");
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  try {
    return run(input, method, threads, seed, jsonPath);
  } catch (const pf::InputError& e) {
    // The reader's messages name the file already; the peer's name what is wrong in it.
    const std::string what = e.what();
    std::cerr << "baseline_peer: error: " << (what.rfind(input, 0) == 0 ? "" : input + ": ") << what
              << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "baseline_peer: error: " << input << ": " << method << ": " << e.what() << "\n";
    return 1;
  }
}
