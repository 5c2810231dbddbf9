// Smoothing benchmark (Linsen 2001, Section 4): our geometric operator and Taubin's lambda|mu
// against CGAL's jet and bilateral smoothing, in the same run, on noisy area-uniform samples of
// the bunny (bunny00.off). Reports seconds per iteration and the distance to the true surface
// (CGAL AABB tree, point-to-triangle) before and after smoothing.
//
//   smoothing_bench [--sizes 170000,1000000] [--iterations 10] [--cgal-iterations 3]
//                   [--threads 2] [--k 8] [--mesh PATH] [--noise 0.0025]
//                   [--lambda 0.6307] [--mu -0.6732] [--normalise 1] [--update-weights 0]
//                   [--rebuild-every 0] [--candidates 0 (= 3k)] [--repeat 3]
// (--cgal-iterations 0 leaves the CGAL peers out; --help lists every option with its default.)
//
// JSON on stdout (machine, commit, threads: bench/bench_report.h), a table on stderr. Every
// time is the median of --repeat runs, ours and CGAL's alternating (Linsen, Taubin, CGAL jet,
// CGAL bilateral, again), each run's figure kept beside it (KEY_runs); the distances are
// those of the first run (every run computes the same points). Ours and CGAL run in this
// process on the same TBB thread limit (--threads) and the same operator new.

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "bench/smoothing/cgal_peer.h"
#include "pointcloud/io.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/sampling.h"
#include "pointcloud/smoothing.h"

#include <oneapi/tbb/global_control.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using pf::pointcloud::PointCloud;

struct Args {
  std::vector<std::size_t> sizes = {170000, 1000000};
  int iterations = 10;
  int cgalIterations = 3;
  int threads = 2;
  int repeat = 3;
  int cgalK = 16;
  int k = 8;                              // our neighbourhood size
  double noise = 0.0025;                  // Gaussian sigma per axis, fraction of the bbox diagonal
  pf::pointcloud::SmoothingOptions ours;  // lambda, mu and the switches of our operators
  std::string mesh = std::string(PF_DEFAULT_DATA_DIR) + "/meshes/bunny00.off";
};

struct Distance {
  double mean = 0;
  double rms = 0;
};

Distance summarise(const std::vector<double>& d) {
  Distance s;
  for (double x : d) {
    s.mean += x;
    s.rms += x * x;
  }
  s.mean /= double(d.size());
  s.rms = std::sqrt(s.rms / double(d.size()));
  return s;
}

nlohmann::json toJson(const Distance& d) {
  return {{"mean", d.mean}, {"rms", d.rms}};
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{
      "Smoothing benchmark (Linsen 2001, Section 4): ours against CGAL's jet and "
      "bilateral smoothing on noisy bunny samples; JSON on stdout, a table on stderr"};
  app.add_option("--sizes", args.sizes, "Sample sizes, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--iterations", args.iterations, "Iterations of our operators")
      ->capture_default_str();
  app.add_option("--cgal-iterations", args.cgalIterations,
                 "Passes of each CGAL smoother (0 leaves the CGAL peers out)")
      ->capture_default_str();
  app.add_option("--threads", args.threads, "Threads of ours and of CGAL (one TBB limit)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--repeat", args.repeat, "Runs of every method, ours and CGAL's alternating")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--k", args.k, "Our neighbourhood size")->capture_default_str();
  app.add_option("--mesh", args.mesh, "Mesh sampled (its surface is the truth)")
      ->capture_default_str();
  app.add_option("--noise", args.noise,
                 "Gaussian noise, sigma per axis as a fraction of the bounding-box diagonal")
      ->capture_default_str();
  app.add_option("--lambda", args.ours.lambda, "Taubin's lambda step")->capture_default_str();
  app.add_option("--mu", args.ours.mu, "Taubin's mu step")->capture_default_str();
  app.add_option("--normalise", args.ours.normaliseSteps, "Normalise our steps (1 or 0)")
      ->capture_default_str();
  app.add_option("--update-weights", args.ours.updateWeights,
                 "Recompute our weights every iteration (1 or 0)")
      ->capture_default_str();
  app.add_option("--candidates", args.ours.neighbourhood.candidates,
                 "Neighbourhood candidates (0 = 3k)")
      ->capture_default_str();
  app.add_option("--rebuild-every", args.ours.rebuildEvery,
                 "Rebuild the neighbourhoods every this many iterations (0 = never)")
      ->capture_default_str();
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, args.threads);
  const pf::pointcloud::TriangleMesh mesh = pf::pointcloud::readMesh(args.mesh);
  std::vector<std::array<std::uint32_t, 3>> faces(mesh.faces.begin(), mesh.faces.end());
  const pf::bench::MeshDistance distance(mesh.vertices.positions, faces);
  const double diagonal = pf::pointcloud::boundingBox(mesh.vertices.positions).diagonal().norm();

  nlohmann::json out = pf::bench::reportHeader(args.repeat);
  out["mesh"] = args.mesh;
  const int threadsUsed =
      int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  out["threads"] = {{"ours", threadsUsed}, {"cgal", threadsUsed}};
  out["iterations"] = args.iterations;
  out["k"] = args.k;
  out["cgal_iterations"] = args.cgalIterations;
  out["noise_sigma"] = args.noise * diagonal;
  out["lambda"] = args.ours.lambda;
  out["mu"] = args.ours.mu;
  out["normalise_steps"] = args.ours.normaliseSteps;
  out["update_weights"] = args.ours.updateWeights;
  out["rebuild_every"] = args.ours.rebuildEvery;
  out["candidates"] = args.ours.neighbourhood.candidates;
  out["runs"] = nlohmann::json::array();
  std::fprintf(stderr, "%-22s %9s %12s %12s %14s %14s\n", "method", "points", "s/iteration",
               "s total", "mean dist", "rms dist");
  auto row = [](const std::string& name, std::size_t n, double perIteration, double total,
                const Distance& d) {
    std::fprintf(stderr, "%-22s %9zu %12.4f %12.3f %14.4e %14.4e\n", name.c_str(), n, perIteration,
                 total, d.mean, d.rms);
  };

  for (std::size_t n : args.sizes) {
    PointCloud clean = pf::pointcloud::sampleSurface(mesh, n, /*seed=*/1);
    PointCloud noisy = clean;
    std::mt19937_64 rng(2);
    std::normal_distribution<double> g(0.0, args.noise * diagonal);
    for (auto& p : noisy.positions) p += Eigen::Vector3d(g(rng), g(rng), g(rng));
    noisy.normals.clear();  // the smoothers get positions only (bilateral: CGAL's jet normals)

    nlohmann::json run;
    run["points"] = n;
    const Distance before = summarise(distance.distances(noisy.positions));
    run["distance_before"] = toJson(before);
    row("noisy input", n, 0, 0, before);

    // Times per method, one entry per run; distances from the first run.
    std::map<std::string, std::map<std::string, std::vector<double>>> times;
    for (int rep = 0; rep < args.repeat; ++rep) {
      const bool first = rep == 0;
      for (auto [name, op] : {std::pair{"linsen", pf::pointcloud::SmoothingOperator::Linsen},
                              std::pair{"geometric", pf::pointcloud::SmoothingOperator::Geometric},
                              std::pair{"taubin", pf::pointcloud::SmoothingOperator::Taubin}}) {
        pf::pointcloud::SmoothingOptions o = args.ours;
        o.op = op;
        o.iterations = args.iterations;
        o.threads = args.threads;
        o.neighbourhood.k = args.k;
        const auto r = pf::pointcloud::smoothPointCloud(noisy, o);
        const double total = r.secondsNeighbourhoods + r.secondsSmoothing;
        auto& t = times[name];
        t["seconds_neighbourhoods"].push_back(r.secondsNeighbourhoods);
        t["seconds_smoothing"].push_back(r.secondsSmoothing);
        t["seconds_per_iteration"].push_back(total / args.iterations);
        t["seconds_per_iteration_smoothing_only"].push_back(r.secondsSmoothing / args.iterations);
        if (!first) continue;
        const Distance after = summarise(distance.distances(r.cloud.positions));
        run[name] = {{"fallbacks", r.fallbacks}, {"distance_after", toJson(after)}};
        row(std::string("pointfan ") + name + " k=" + std::to_string(args.k), n,
            total / args.iterations, total, after);
      }

      if (args.cgalIterations > 0) {
        std::vector<Eigen::Vector3d> pts = noisy.positions;
        double total = 0;
        nlohmann::json passes = nlohmann::json::array();
        for (int it = 0; it < args.cgalIterations; ++it) {
          total += pf::bench::cgalJetSmooth(pts, args.cgalK);
          if (!first) continue;
          const Distance d = summarise(distance.distances(pts));
          passes.push_back(toJson(d));
          row("cgal jet k=16 pass " + std::to_string(it + 1), n, total / (it + 1), total, d);
        }
        times["cgal_jet"]["seconds_per_iteration"].push_back(total / args.cgalIterations);
        times["cgal_jet"]["seconds_total"].push_back(total);
        if (first) run["cgal_jet"] = {{"distance_after_pass", passes}};
      }
      if (args.cgalIterations > 0) {
        std::vector<Eigen::Vector3d> pts = noisy.positions, normals;
        const double normalSeconds =
            pf::bench::cgalJetNormals(pts, clean.normals, args.cgalK, normals);
        double total = 0;
        nlohmann::json passes = nlohmann::json::array();
        for (int it = 0; it < args.cgalIterations; ++it) {
          total += pf::bench::cgalBilateralSmooth(pts, normals, args.cgalK);
          if (!first) continue;
          const Distance d = summarise(distance.distances(pts));
          passes.push_back(toJson(d));
          row("cgal bilateral pass " + std::to_string(it + 1), n, total / (it + 1), total, d);
        }
        auto& t = times["cgal_bilateral"];
        t["seconds_normals"].push_back(normalSeconds);
        t["seconds_per_iteration"].push_back(total / args.cgalIterations);
        t["seconds_total"].push_back(total);
        if (first) run["cgal_bilateral"] = {{"distance_after_pass", passes}};
      }
    }
    for (const auto& [method, keys] : times)
      for (const auto& [key, runs] : keys) pf::bench::putTime(run[method], key, runs);
    out["runs"].push_back(run);
  }
  std::cout << out.dump(2) << "\n";
  return 0;
}
