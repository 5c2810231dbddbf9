// cgal-delaunay peer: CGAL's advancing front surface reconstruction called as its manual's
// first example does (Advancing_front_surface_reconstruction/reconstruction_fct.cpp): the
// free function over Epick points, at its default parameters.

#include "bench/baselines/peer.h"

#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>

#include <array>
#include <chrono>
#include <iterator>
#include <vector>

namespace pf::bench::peer {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;

// The defaults of advancing_front_surface_reconstruction() in CGAL 5.5
// (CGAL/Advancing_front_surface_reconstruction.h), reported, not passed: the call is plain.
constexpr double kRadiusRatioBound = 5;
constexpr double kBeta = 0.52;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

PeerResult runCgalDelaunay(const pointcloud::PointCloud& cloud, unsigned seed) {
  PeerResult result;
  // As baselines/cgal_adapter.h seedCgalRandom: CGAL's default generator (clock-seeded
  // otherwise) drives the shuffles of its spatial sort.
  CGAL::get_default_random() = CGAL::Random(seed);
  auto start = std::chrono::steady_clock::now();
  std::vector<Point> points;
  points.reserve(cloud.size());
  for (const auto& p : cloud.positions) points.emplace_back(p.x(), p.y(), p.z());
  result.seconds["conversion"] = secondsSince(start);

  start = std::chrono::steady_clock::now();
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::advancing_front_surface_reconstruction(points.begin(), points.end(),
                                               std::back_inserter(facets));
  result.seconds["library"] = secondsSince(start);

  result.faces = facets.size();
  result.vertices = cloud.size();
  result.parameters["afs_radius_ratio_bound"] = kRadiusRatioBound;
  result.parameters["afs_beta"] = kBeta;
  result.parameters["seed"] = seed;
  return result;
}

}  // namespace pf::bench::peer
