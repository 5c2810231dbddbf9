// cgal-delaunay: the 3D Delaunay triangulation of the points (the "Delaunay tetrahedrization"
// row of Linsen 2001, Table 1) and the surface CGAL's advancing front extracts from it
// (Cohen-Steiner & Da 2004). The triangulation is built here, not inside CGAL's convenience
// function, so that it is timed alone.

#include "baselines/cgal_adapter.h"
#include "baselines/methods.h"

#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Triangulation_data_structure_3.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace pf::baselines::detail {

namespace {

using Vb = CGAL::Advancing_front_surface_reconstruction_vertex_base_3<CgalKernel>;
using Cb = CGAL::Advancing_front_surface_reconstruction_cell_base_3<CgalKernel>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using Delaunay = CGAL::Delaunay_triangulation_3<CgalKernel, Tds>;
using AdvancingFront = CGAL::Advancing_front_surface_reconstruction<Delaunay>;

}  // namespace

void runCgalDelaunay(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  if (!(options.afsRadiusRatioBound > 0)) {
    throw InputError("afsRadiusRatioBound: must be positive, got " +
                     std::to_string(options.afsRadiusRatioBound));
  }
  if (!(options.afsBeta > 0 && options.afsBeta < M_PI)) {
    throw InputError("afsBeta: must be in (0, pi) radians, got " + std::to_string(options.afsBeta));
  }
  // Delaunay insertion is spatially sorted with a random shuffle from CGAL's clock-seeded
  // default generator; on degenerate (cospherical) input the triangulation depends on it.
  seedCgalRandom(options.seed);
  reportProgress(options.progress, "delaunay", 0.0);
  // Each vertex carries its index into the cloud (the vertex base's id), as CGAL's own
  // advancing_front_surface_reconstruction() does.
  auto convert = conversionStep(result);
  const auto points = toCgalIndexed(input.cloud);
  convert.stop();
  auto delaunay = libraryStep(result, "delaunay");
  auto dt = std::make_unique<Delaunay>(points.begin(), points.end());
  delaunay.stop();
  result.parameters["delaunay_vertices"] = static_cast<double>(dt->number_of_vertices());
  result.parameters["delaunay_cells"] = static_cast<double>(dt->number_of_finite_cells());
  reportProgress(options.progress, "delaunay", 1.0);
  if (dt->dimension() < 3) {
    throw InputError("points: all coplanar (Delaunay triangulation of dimension " +
                     std::to_string(dt->dimension()) + "), cgal-delaunay needs a 3D point set");
  }

  reportProgress(options.progress, "advancing front", 0.0);
  auto advancing = libraryStep(result, "advancing_front");
  auto front = std::make_unique<AdvancingFront>(*dt);
  front->run(options.afsRadiusRatioBound, options.afsBeta);
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::write_triple_indices(std::back_inserter(facets), *front);
  advancing.stop();
  reportProgress(options.progress, "advancing front", 1.0);

  result.parameters["afs_radius_ratio_bound"] = options.afsRadiusRatioBound;
  result.parameters["afs_beta"] = options.afsBeta;
  result.parameters["afs_outliers"] = front->number_of_outliers();
  result.parameters["afs_components"] = front->number_of_connected_components();
  // Freeing the triangulation is part of the library's work (CGAL's own function does it
  // before it returns).
  auto release = libraryStep(result, "release");
  front.reset();
  dt.reset();
  release.stop();

  const auto convertBack = conversionStep(result);
  result.mesh.vertices.positions = input.cloud.positions;
  result.mesh.faces.reserve(facets.size());
  for (const auto& f : facets) {
    result.mesh.faces.push_back({static_cast<std::uint32_t>(f[0]), static_cast<std::uint32_t>(f[1]),
                                 static_cast<std::uint32_t>(f[2])});
  }
}

}  // namespace pf::baselines::detail
