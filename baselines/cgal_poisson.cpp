// cgal-poisson: CGAL's Poisson surface reconstruction (Kazhdan, Bolitho & Hoppe 2006): the
// implicit function solved on CGAL's refined Delaunay triangulation, meshed by the surface
// mesher. The steps are those of CGAL's poisson_surface_reconstruction_delaunay(), written out
// so that each is timed; its defaults (settings "defaults": criteria of 30 and 0.375 average
// spacings, the spacing from compute_average_spacing over 6 neighbours) give a coarse mesh, the
// matched settings criteria of 1 and 0.25 median spacings, about as fine as the input.

#include "baselines/cgal_adapter.h"
#include "baselines/methods.h"

#include <CGAL/IO/facets_in_complex_2_to_triangle_mesh.h>
#include <CGAL/Implicit_surface_3.h>
#include <CGAL/Poisson_reconstruction_function.h>
#include <CGAL/Random.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_complex_2_in_triangulation_3.h>
#include <CGAL/Surface_mesh_default_triangulation_3.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/make_surface_mesh.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace pf::baselines::detail {

namespace {

using Poisson = CGAL::Poisson_reconstruction_function<CgalKernel>;
using MesherTriangulation =
    CGAL::Surface_mesher::Surface_mesh_default_triangulation_3_generator<CgalKernel>::Type;
using C2t3 = CGAL::Surface_mesh_complex_2_in_triangulation_3<MesherTriangulation>;
using ImplicitSurface = CGAL::Implicit_surface_3<CgalKernel, Poisson>;
using SurfaceMesh = CGAL::Surface_mesh<CgalPoint>;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void runCgalPoisson(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  if (!(options.poissonAngleDeg > 0 && options.poissonAngleDeg <= 30)) {
    // The surface mesher's termination is guaranteed for angle bounds up to 30 degrees only.
    throw InputError("poissonAngleDeg: must be in (0, 30] degrees, got " +
                     std::to_string(options.poissonAngleDeg));
  }
  // The unit the criteria are given in: CGAL's recipe measures them in the average distance to
  // 6 neighbours, ours in the median nearest-neighbour distance.
  double unit = input.spacing;
  auto convert = conversionStep(result);
  const auto points = toCgalWithNormals(input.cloud);
  convert.stop();
  if (options.poissonCgalSpacing) {
    const auto start = std::chrono::steady_clock::now();
    unit = CGAL::compute_average_spacing<CGAL::Sequential_tag>(
        points, 6,
        CGAL::parameters::point_map(
            CGAL::First_of_pair_property_map<std::pair<CgalPoint, CgalVector>>()));
    result.seconds["spacing"] += secondsSince(start);
    result.parameters["poisson_average_spacing"] = unit;
    result.choices["poisson_spacing"] = "compute_average_spacing, 6 neighbours (CGAL's recipe)";
  } else {
    result.choices["poisson_spacing"] = "median nearest-neighbour distance";
  }
  const double radius =
      derivedLength(0, options.poissonRadiusSpacings, unit, "poissonRadiusSpacings");
  const double distance =
      derivedLength(0, options.poissonDistanceSpacings, unit, "poissonDistanceSpacings");

  // The spatial sort before the Delaunay insertions and the mesher's initial points draw from
  // CGAL's default generator, which is seeded from the clock: seed it so runs repeat.
  seedCgalRandom(options.seed);
  reportProgress(options.progress, "poisson", 0.0);
  auto solve = libraryStep(result, "poisson");
  auto function = std::make_unique<Poisson>(
      points.begin(), points.end(),
      CGAL::First_of_pair_property_map<std::pair<CgalPoint, CgalVector>>(),
      CGAL::Second_of_pair_property_map<std::pair<CgalPoint, CgalVector>>());
  if (!function->compute_implicit_function()) {
    throw ReconstructionFailed("cgal-poisson: the linear solver did not converge");
  }
  solve.stop();
  reportProgress(options.progress, "poisson", 1.0);

  reportProgress(options.progress, "surface mesher", 0.0);
  auto mesher = libraryStep(result, "surface_mesher");
  const CgalPoint inner = function->get_inner_point();
  const CgalKernel::Sphere_3 bounds = function->bounding_sphere();
  const double boundsRadius = std::sqrt(CGAL::to_double(bounds.squared_radius()));
  // As CGAL's poisson_surface_reconstruction_delaunay(): a meshing sphere 5 times the points'
  // bounding sphere, and a bisection error a thousandth of the distance bound.
  const double sphereRadius = 5.0 * boundsRadius;
  const double bisectionError = distance / 1000.0;
  ImplicitSurface surface(*function, CgalKernel::Sphere_3(inner, sphereRadius * sphereRadius),
                          bisectionError / sphereRadius);
  CGAL::Surface_mesh_default_criteria_3<MesherTriangulation> criteria(options.poissonAngleDeg,
                                                                      radius, distance);
  auto triangulation = std::make_unique<MesherTriangulation>();
  auto complex = std::make_unique<C2t3>(*triangulation);
  CGAL::make_surface_mesh(*complex, surface, criteria, CGAL::Manifold_with_boundary_tag());
  if (triangulation->number_of_vertices() == 0) {
    throw ReconstructionFailed("cgal-poisson: the surface mesher found no surface");
  }
  SurfaceMesh mesh;
  CGAL::facets_in_complex_2_to_triangle_mesh(*complex, mesh);
  mesher.stop();
  reportProgress(options.progress, "surface mesher", 1.0);
  // Freeing the solver's and the mesher's triangulations is the library's work too.
  auto release = libraryStep(result, "release");
  complex.reset();
  triangulation.reset();
  function.reset();
  release.stop();

  result.parameters["poisson_angle_deg"] = options.poissonAngleDeg;
  result.parameters["poisson_radius"] = radius;
  result.parameters["poisson_radius_spacings"] = options.poissonRadiusSpacings;
  result.parameters["poisson_criteria_unit"] = unit;
  result.parameters["poisson_distance"] = distance;
  result.parameters["poisson_distance_spacings"] = options.poissonDistanceSpacings;
  result.parameters["poisson_bisection_error"] = bisectionError;
  result.parameters["poisson_mesher_seed"] =
      static_cast<double>(static_cast<unsigned int>(options.seed));
  result.choices["poisson_solver"] = "CGAL Eigen sparse (Poisson_reconstruction_function default)";

  const auto convertBack = conversionStep(result);
  std::vector<std::uint32_t> index(mesh.number_of_vertices(), 0);
  auto& positions = result.mesh.vertices.positions;
  positions.reserve(mesh.number_of_vertices());
  for (const auto v : mesh.vertices()) {
    index[v.idx()] = static_cast<std::uint32_t>(positions.size());
    positions.push_back(fromCgal(mesh.point(v)));
  }
  result.mesh.faces.reserve(mesh.number_of_faces());
  for (const auto f : mesh.faces()) {
    pointcloud::Triangle t{};
    int j = 0;
    for (const auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (j < 3) t[j] = index[v.idx()];
      ++j;
    }
    if (j == 3) result.mesh.faces.push_back(t);
  }
}

}  // namespace pf::baselines::detail
