// cgal-alpha: CGAL's Alpha_shape_3 in REGULARIZED mode (Edelsbrunner & Muecke 1994), the
// boundary facets of the solid at an alpha-ball radius tied to the point spacing.

#include "baselines/cgal_adapter.h"
#include "baselines/methods.h"

#include <CGAL/Alpha_shape_3.h>
#include <CGAL/Alpha_shape_cell_base_3.h>
#include <CGAL/Alpha_shape_vertex_base_3.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <chrono>
#include <string>
#include <vector>

namespace pf::baselines::detail {

namespace {

using InfoVb = CGAL::Triangulation_vertex_base_with_info_3<std::size_t, CgalKernel>;
using Vb = CGAL::Alpha_shape_vertex_base_3<CgalKernel, InfoVb>;
using Cb = CGAL::Alpha_shape_cell_base_3<CgalKernel>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using Delaunay = CGAL::Delaunay_triangulation_3<CgalKernel, Tds>;
using AlphaShape = CGAL::Alpha_shape_3<Delaunay>;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The REGULAR facets of the shape at its current alpha, each oriented away from the one
// incident cell that is inside the solid (outward).
std::vector<pointcloud::Triangle> boundaryFacets(const AlphaShape& shape) {
  std::vector<AlphaShape::Facet> facets;
  shape.get_alpha_shape_facets(std::back_inserter(facets), AlphaShape::REGULAR);
  std::vector<pointcloud::Triangle> faces;
  faces.reserve(facets.size());
  for (const auto& facet : facets) {
    AlphaShape::Cell_handle inside = facet.first;
    int opposite = facet.second;
    if (shape.classify(inside) != AlphaShape::INTERIOR) {
      AlphaShape::Cell_handle mirror = inside->neighbor(opposite);
      opposite = mirror->index(inside);
      inside = mirror;
    }
    std::array<AlphaShape::Vertex_handle, 3> v;
    for (int j = 0; j < 3; ++j) v[j] = inside->vertex((opposite + 1 + j) & 3);
    const CgalPoint& apex = inside->vertex(opposite)->point();
    const CgalVector normal =
        CGAL::cross_product(v[1]->point() - v[0]->point(), v[2]->point() - v[0]->point());
    if (normal * (v[0]->point() - apex) < 0) std::swap(v[1], v[2]);
    faces.push_back({static_cast<std::uint32_t>(v[0]->info()),
                     static_cast<std::uint32_t>(v[1]->info()),
                     static_cast<std::uint32_t>(v[2]->info())});
  }
  return faces;
}

}  // namespace

void runCgalAlpha(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  const double radius =
      derivedLength(options.alphaRadius, options.alphaRadiusSpacings, input.spacing, "alphaRadius");

  // Delaunay insertion is spatially sorted with a random shuffle from CGAL's clock-seeded
  // default generator; on degenerate (cospherical) input the triangulation depends on it.
  seedCgalRandom(options.seed);
  reportProgress(options.progress, "delaunay", 0.0);
  auto start = std::chrono::steady_clock::now();
  const auto points = toCgalIndexed(input.cloud);
  Delaunay dt(points.begin(), points.end());
  result.seconds["delaunay"] = secondsSince(start);
  reportProgress(options.progress, "delaunay", 1.0);
  if (dt.dimension() < 3) {
    throw InputError("points: all coplanar (Delaunay triangulation of dimension " +
                     std::to_string(dt.dimension()) + "), cgal-alpha needs a 3D point set");
  }

  reportProgress(options.progress, "alpha shape", 0.0);
  start = std::chrono::steady_clock::now();
  // CGAL's alpha is the squared radius of the alpha ball.
  AlphaShape shape(dt, radius * radius, AlphaShape::REGULARIZED);
  std::vector<pointcloud::Triangle> faces = boundaryFacets(shape);
  result.choices["alpha_source"] = "spacing";
  if (faces.empty()) {
    // No cell of the Delaunay triangulation is as small as the alpha ball: the points are
    // (nearly) cospherical, so that every cell has the same circumradius up to rounding, or
    // far sparser than their median spacing says. Any alpha between then takes an arbitrary
    // subset of equal cells (facets through the inside); the largest alpha takes them all and
    // gives the convex hull, the one honest answer left.
    if (shape.alpha_begin() == shape.alpha_end()) {
      throw ReconstructionFailed(
          "cgal-alpha: the alpha spectrum is empty (no finite Delaunay cell)");
    }
    const double largest = CGAL::to_double(*std::prev(shape.alpha_end()));
    shape.set_alpha(largest);
    faces = boundaryFacets(shape);
    result.choices["alpha_source"] =
        "largest alpha, the convex hull (no cell fits the spacing-tied alpha)";
    result.warnings.push_back(
        "cgal-alpha: no Delaunay cell fits an alpha-ball radius of " + std::to_string(radius) +
        " (points cospherical or sparse); gave the convex hull, alpha-ball radius " +
        std::to_string(std::sqrt(largest)));
  }
  result.seconds["alpha_shape"] = secondsSince(start);
  reportProgress(options.progress, "alpha shape", 1.0);

  const double alpha = CGAL::to_double(shape.get_alpha());
  result.parameters["alpha"] = alpha;
  result.parameters["alpha_radius"] = std::sqrt(alpha);
  result.parameters["alpha_radius_spacings"] = std::sqrt(alpha) / input.spacing;
  result.parameters["alpha_solid_components"] =
      static_cast<double>(shape.number_of_solid_components());
  result.choices["alpha_mode"] = "REGULARIZED";
  result.choices["alpha_facets"] = "REGULAR";

  result.mesh.vertices.positions = input.cloud.positions;
  result.mesh.faces = std::move(faces);
}

}  // namespace pf::baselines::detail
