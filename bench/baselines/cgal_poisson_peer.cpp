// cgal-poisson peer: CGAL's Poisson surface reconstruction called as its manual's example does
// (Poisson_surface_reconstruction_3/poisson_reconstruction_example.cpp): the average spacing
// of the 6 nearest neighbours, then poisson_surface_reconstruction_delaunay() at its default
// meshing criteria, on the points with their own normals.

#include "bench/baselines/peer.h"
#include "pointcloud/progress.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/poisson_surface_reconstruction.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <stdexcept>
#include <utility>
#include <vector>

namespace pf::bench::peer {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using PointWithNormal = std::pair<Point, Vector>;
using PointMap = CGAL::First_of_pair_property_map<PointWithNormal>;
using NormalMap = CGAL::Second_of_pair_property_map<PointWithNormal>;

// The example's neighbours for the average spacing.
constexpr unsigned kSpacingNeighbours = 6;
// The defaults of poisson_surface_reconstruction_delaunay() in CGAL 5.5
// (CGAL/poisson_surface_reconstruction.h): reported, not passed, since the call is plain.
constexpr double kAngleDeg = 20.0;
constexpr double kRadiusSpacings = 30.0;
constexpr double kDistanceSpacings = 0.375;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

PeerResult runCgalPoisson(const pointcloud::PointCloud& cloud, unsigned seed) {
  if (!cloud.hasNormals()) throw InputError("points: cgal-poisson needs normals (nx ny nz)");
  PeerResult result;
  // As baselines/cgal_adapter.h seedCgalRandom: the spatial sort and the surface mesher's
  // initial points draw from CGAL's default generator, clock-seeded otherwise.
  CGAL::get_default_random() = CGAL::Random(seed);
  auto start = std::chrono::steady_clock::now();
  std::vector<PointWithNormal> points;
  points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d& p = cloud.positions[i];
    const Eigen::Vector3f& n = cloud.normals[i];
    points.emplace_back(Point(p.x(), p.y(), p.z()), Vector(n.x(), n.y(), n.z()));
  }
  result.seconds["conversion"] = secondsSince(start);

  start = std::chrono::steady_clock::now();
  const double spacing = CGAL::compute_average_spacing<CGAL::Sequential_tag>(
      points, kSpacingNeighbours, CGAL::parameters::point_map(PointMap()));
  result.seconds["spacing"] = secondsSince(start);

  start = std::chrono::steady_clock::now();
  CGAL::Surface_mesh<Point> mesh;
  const bool ok = CGAL::poisson_surface_reconstruction_delaunay(
      points.begin(), points.end(), PointMap(), NormalMap(), mesh, spacing);
  result.seconds["library"] = secondsSince(start);
  if (!ok) throw std::runtime_error("cgal-poisson: poisson_surface_reconstruction_delaunay failed");

  result.faces = mesh.number_of_faces();
  result.vertices = mesh.number_of_vertices();
  result.parameters["poisson_average_spacing"] = spacing;
  result.parameters["spacing_neighbours"] = kSpacingNeighbours;
  result.parameters["poisson_angle_deg"] = kAngleDeg;
  result.parameters["poisson_radius_spacings"] = kRadiusSpacings;
  result.parameters["poisson_radius"] = kRadiusSpacings * spacing;
  result.parameters["poisson_distance_spacings"] = kDistanceSpacings;
  result.parameters["poisson_distance"] = kDistanceSpacings * spacing;
  result.parameters["seed"] = seed;
  result.choices["poisson_spacing"] = "CGAL compute_average_spacing, 6 neighbours";
  return result;
}

}  // namespace pf::bench::peer
