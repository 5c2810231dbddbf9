// cgal-alpha: CGAL's Alpha_shape_3 in REGULARIZED mode (Edelsbrunner & Muecke 1994), the
// boundary facets of its solid. Alpha: at the defaults CGAL's automatic choice,
// find_optimal_alpha(1) (one solid component with every point on it: on scans of an object, the
// filled solid, concavities closed); at the matched settings the smallest whole multiple of the
// spacing that puts 99 % of the points on the shape (kCoveringRule). Smaller multiples are
// sieves: on the demo's merged scans 2 spacings render 0.53 of the reference's pixels, 6 spacings
// 0.95 with 98 % of the points on the shape, and the rule picks 8 (0.98).

#include "baselines/cgal_adapter.h"
#include "baselines/methods.h"

#include <CGAL/Alpha_shape_3.h>
#include <CGAL/Alpha_shape_cell_base_3.h>
#include <CGAL/Alpha_shape_vertex_base_3.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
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

// The share of the points on the shape's boundary or inside its solid (REGULAR or INTERIOR
// vertices): CGAL's find_alpha_solid is the smallest alpha at which it is 1.
double pointsOnShape(const AlphaShape& shape) {
  std::size_t on = 0, all = 0;
  for (auto v = shape.finite_vertices_begin(); v != shape.finite_vertices_end(); ++v) {
    const auto c = shape.classify(v);
    on += c == AlphaShape::REGULAR || c == AlphaShape::INTERIOR;
    ++all;
  }
  return all ? double(on) / double(all) : 0.0;
}

// The matched setting's rule. CGAL's find_alpha_solid asks for every point on the shape, so
// that the few stray points of a noisy scan decide it (on the demo's merged scans: 23 spacings,
// nearly the filled solid); the 1 % left out are those.
constexpr double kCoveredShare = 0.99;
const char* const kCoveringRule =
    "smallest whole multiple of the spacing with 99 % of the points on the shape";

// The squared radius of the matched setting: the smallest whole multiple m of the spacing at
// which at least kCoveredShare of the points are on the regularized shape. A point is on it
// (REGULAR or INTERIOR) once one of its cells is in the solid, i.e. from the smallest alpha of
// its incident cells on.
double coveringAlpha(const AlphaShape& shape, double spacing) {
  // Indexed by the vertices' info, their index in the cloud (distinct points: one vertex each).
  std::vector<double> smallest(shape.number_of_vertices(), std::numeric_limits<double>::infinity());
  for (auto c = shape.finite_cells_begin(); c != shape.finite_cells_end(); ++c) {
    const double alpha = CGAL::to_double(c->get_alpha());
    for (int j = 0; j < 4; ++j) {
      double& m = smallest[c->vertex(j)->info()];
      m = std::min(m, alpha);
    }
  }
  const std::size_t k = static_cast<std::size_t>(std::ceil(kCoveredShare * smallest.size()));
  std::nth_element(smallest.begin(), smallest.begin() + (k - 1), smallest.end());
  const double multiple = std::max(1.0, std::ceil(std::sqrt(smallest[k - 1]) / spacing));
  const double radius = multiple * spacing;
  return radius * radius;
}

}  // namespace

void runCgalAlpha(const MethodInput& input, ReconstructionResult& result) {
  const ReconstructionOptions& options = input.options;
  const bool given = options.alphaRadius > 0 || options.alphaRadiusSpacings > 0;
  const double givenRadius = given ? derivedLength(options.alphaRadius, options.alphaRadiusSpacings,
                                                   input.spacing, "alphaRadius")
                                   : 0.0;
  if (options.alphaRadius < 0 || options.alphaRadiusSpacings < 0)
    throw InputError("alphaRadius: must be >= 0 (0 = chosen by the settings)");

  // Delaunay insertion is spatially sorted with a random shuffle from CGAL's clock-seeded
  // default generator; on degenerate (cospherical) input the triangulation depends on it.
  seedCgalRandom(options.seed);
  reportProgress(options.progress, "delaunay", 0.0);
  auto convert = conversionStep(result);
  const auto points = toCgalIndexed(input.cloud);
  convert.stop();
  auto delaunay = libraryStep(result, "delaunay");
  Delaunay dt(points.begin(), points.end());
  delaunay.stop();
  reportProgress(options.progress, "delaunay", 1.0);
  if (dt.dimension() < 3) {
    throw InputError("points: all coplanar (Delaunay triangulation of dimension " +
                     std::to_string(dt.dimension()) + "), cgal-alpha needs a 3D point set");
  }

  reportProgress(options.progress, "alpha shape", 0.0);
  auto alphaShape = libraryStep(result, "alpha_shape");
  // The shape takes the triangulation over (CGAL swaps it in) and sorts its alpha spectrum.
  auto shape = std::make_unique<AlphaShape>(dt, 0, AlphaShape::REGULARIZED);
  const double solidSpacings =
      std::sqrt(CGAL::to_double(shape->find_alpha_solid())) / input.spacing;
  if (given) {
    // CGAL's alpha is the squared radius of the alpha ball.
    shape->set_alpha(givenRadius * givenRadius);
    result.choices["alpha_source"] = "given";
  } else if (options.alphaRule == AlphaRule::OptimalOneComponent) {
    const auto optimal = shape->find_optimal_alpha(1);
    if (optimal != shape->alpha_end()) shape->set_alpha(*optimal);
    result.choices["alpha_source"] = "find_optimal_alpha(1) (CGAL's automatic choice)";
  } else {
    shape->set_alpha(coveringAlpha(*shape, input.spacing));
    result.choices["alpha_source"] = kCoveringRule;
  }
  std::vector<pointcloud::Triangle> faces = boundaryFacets(*shape);
  if (faces.empty()) {
    // No cell of the Delaunay triangulation is as small as the alpha ball: the points are
    // (nearly) cospherical, so that every cell has the same circumradius up to rounding, or
    // far sparser than their median spacing says. Any alpha between then takes an arbitrary
    // subset of equal cells (facets through the inside); the largest alpha takes them all and
    // gives the convex hull, the one honest answer left.
    if (shape->alpha_begin() == shape->alpha_end()) {
      throw ReconstructionFailed(
          "cgal-alpha: the alpha spectrum is empty (no finite Delaunay cell)");
    }
    const double tried = std::sqrt(CGAL::to_double(shape->get_alpha()));
    const double largest = CGAL::to_double(*std::prev(shape->alpha_end()));
    shape->set_alpha(largest);
    faces = boundaryFacets(*shape);
    result.choices["alpha_source"] = "largest alpha, the convex hull (no cell fits the alpha)";
    result.warnings.push_back("cgal-alpha: no Delaunay cell fits an alpha-ball radius of " +
                              std::to_string(tried) +
                              " (points cospherical or sparse); gave the convex hull, alpha-ball "
                              "radius " +
                              std::to_string(std::sqrt(largest)));
  }
  alphaShape.stop();
  reportProgress(options.progress, "alpha shape", 1.0);

  const double alpha = CGAL::to_double(shape->get_alpha());
  result.parameters["alpha"] = alpha;
  result.parameters["alpha_radius"] = std::sqrt(alpha);
  result.parameters["alpha_radius_spacings"] = std::sqrt(alpha) / input.spacing;
  result.parameters["alpha_solid_spacings"] = solidSpacings;
  result.parameters["alpha_points_on_shape"] = pointsOnShape(*shape);
  result.parameters["alpha_solid_components"] =
      static_cast<double>(shape->number_of_solid_components());
  result.choices["alpha_mode"] = "REGULARIZED";
  result.choices["alpha_facets"] = "REGULAR";
  // Freeing the shape and its triangulation is the library's work too.
  auto release = libraryStep(result, "release");
  shape.reset();
  release.stop();

  const auto convertBack = conversionStep(result);
  result.mesh.vertices.positions = input.cloud.positions;
  result.mesh.faces = std::move(faces);
}

}  // namespace pf::baselines::detail
