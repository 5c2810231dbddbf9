// CGAL peer of `pointfan fans` / `pointfan normals`: jet_estimate_normals + mst_orient_normals
// (k neighbours, CGAL::Parallel_if_available_tag), reading and writing PLY itself.
//
//   cgal_normals_peer IN.ply OUT.ply [K] [--threads N]   (K = 8 unless given; --help)
//
// Writes the points in their input order with the oriented normals (CGAL's orientation
// reorders them; the order is restored so that outputs can be compared point by point), and
// prints one JSON line with the step times (seconds) and the threads to stdout. Linked with
// the programs' operator new (apps/pointfan/huge_pages.cpp), as `pointfan` is, so that both
// processes of the comparison allocate alike (bench/fans/run.py sets POINTFAN_ALLOCATOR for both).

#include "bench/bench_cli.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_ply_points.h>
#include <CGAL/IO/write_ply_points.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using Item = std::tuple<Point, Vector, std::size_t>;
using PointMap = CGAL::Nth_of_tuple_property_map<0, Item>;
using NormalMap = CGAL::Nth_of_tuple_property_map<1, Item>;

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "CGAL jet_estimate_normals + mst_orient_normals on a PLY point cloud, timed per "
      "step (one JSON line on stdout)"};
  std::string inPath, outPath;
  unsigned k = 8;
  app.add_option("IN", inPath, "Input PLY")->required();
  app.add_option("OUT", outPath, "Output PLY (points with the oriented normals)")->required();
  app.add_option("K", k, "Neighbours per point (at least 1)")->capture_default_str();
  unsigned threads = 0;
  app.add_option("--threads", threads,
                 "Threads of jet_estimate_normals (TBB; 0 = all cores); the orientation is "
                 "sequential")
      ->capture_default_str();
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
#ifdef CGAL_LINKED_WITH_TBB
  const std::size_t parallelism =
      threads > 0 ? threads : std::size_t(tbb::this_task_arena::max_concurrency());
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, parallelism);
  const unsigned threadsUsed =
      unsigned(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
#else
  const unsigned threadsUsed = 1;  // CGAL without TBB: Parallel_if_available_tag is sequential
#endif
  if (k < 1) {
    std::cerr << "cgal_normals_peer: error: K must be at least 1, got " << k << "\n";
    return 2;
  }
  auto t = std::chrono::steady_clock::now();
  std::vector<Item> points;
  {
    std::ifstream in(inPath, std::ios::binary);
    if (!in ||
        !CGAL::IO::read_PLY(in, std::back_inserter(points),
                            CGAL::parameters::point_map(PointMap()).normal_map(NormalMap()))) {
      std::cerr << "cgal_normals_peer: error: " << inPath << ": cannot read PLY\n";
      return 2;
    }
  }
  for (std::size_t i = 0; i < points.size(); ++i) std::get<2>(points[i]) = i;
  const double read = since(t);

  t = std::chrono::steady_clock::now();
  CGAL::jet_estimate_normals<CGAL::Parallel_if_available_tag>(
      points, k, CGAL::parameters::point_map(PointMap()).normal_map(NormalMap()));
  const double normals = since(t);

  t = std::chrono::steady_clock::now();
  const auto unoriented = CGAL::mst_orient_normals(
      points, k, CGAL::parameters::point_map(PointMap()).normal_map(NormalMap()));
  const std::size_t notOriented = std::size_t(std::distance(unoriented, points.end()));
  const double orientation = since(t);

  t = std::chrono::steady_clock::now();
  std::sort(points.begin(), points.end(),
            [](const Item& a, const Item& b) { return std::get<2>(a) < std::get<2>(b); });
  {
    std::ofstream out(outPath, std::ios::binary);
    CGAL::IO::set_binary_mode(out);
    if (!out || !CGAL::IO::write_PLY(
                    out, points, CGAL::parameters::point_map(PointMap()).normal_map(NormalMap()))) {
      std::cerr << "cgal_normals_peer: error: " << outPath << ": cannot write PLY\n";
      return 1;
    }
  }
  const double write = since(t);
  std::printf(
      "{\"points\": %zu, \"unoriented\": %zu, \"threads\": %u, \"seconds\": {\"read\": %.4f, "
      "\"normals\": %.4f, \"orientation\": %.4f, \"write\": %.4f}}\n",
      points.size(), notOriented, threadsUsed, read, normals, orientation, write);
  return 0;
}
