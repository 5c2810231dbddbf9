// cgal-alpha peer: CGAL's alpha shapes called as its manual's example does
// (Alpha_shapes_3/ex_alpha_shapes_3.cpp): the shape built from the points in REGULARIZED mode,
// alpha set to find_optimal_alpha(1), the smallest alpha whose solid is one component.

#include "bench/baselines/peer.h"
#include "pointcloud/progress.h"

#include <CGAL/Alpha_shape_3.h>
#include <CGAL/Alpha_shape_cell_base_3.h>
#include <CGAL/Alpha_shape_vertex_base_3.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>

#include <chrono>
#include <cmath>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <vector>

namespace pf::bench::peer {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Alpha_shape_vertex_base_3<Kernel>;
using Cb = CGAL::Alpha_shape_cell_base_3<Kernel>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using Delaunay = CGAL::Delaunay_triangulation_3<Kernel, Tds>;
using AlphaShape = CGAL::Alpha_shape_3<Delaunay>;
using Point = Kernel::Point_3;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

PeerResult runCgalAlpha(const pointcloud::PointCloud& cloud, unsigned seed) {
  PeerResult result;
  // As baselines/cgal_adapter.h seedCgalRandom (the Delaunay insertion's spatial sort).
  CGAL::get_default_random() = CGAL::Random(seed);
  auto start = std::chrono::steady_clock::now();
  std::vector<Point> points;
  points.reserve(cloud.size());
  for (const auto& p : cloud.positions) points.emplace_back(p.x(), p.y(), p.z());
  result.seconds["conversion"] = secondsSince(start);

  start = std::chrono::steady_clock::now();
  auto shape =
      std::make_unique<AlphaShape>(points.begin(), points.end(), 0, AlphaShape::REGULARIZED);
  if (shape->dimension() < 3)
    throw InputError("points: all coplanar, cgal-alpha needs a 3D point set");
  const AlphaShape::Alpha_iterator optimal = shape->find_optimal_alpha(1);
  if (optimal == shape->alpha_end())
    throw std::runtime_error("cgal-alpha: find_optimal_alpha(1) found no alpha");
  shape->set_alpha(*optimal);
  std::vector<AlphaShape::Facet> facets;
  shape->get_alpha_shape_facets(std::back_inserter(facets), AlphaShape::REGULAR);
  result.seconds["library"] = secondsSince(start);

  result.faces = facets.size();
  result.vertices = cloud.size();
  const double alpha = CGAL::to_double(shape->get_alpha());
  result.parameters["alpha"] = alpha;
  result.parameters["alpha_radius"] = std::sqrt(alpha);
  // A walk over the cells, not part of the example's work: untimed.
  result.parameters["alpha_solid_components"] =
      static_cast<double>(shape->number_of_solid_components());
  result.parameters["seed"] = seed;
  result.choices["alpha_source"] = "find_optimal_alpha(1)";
  result.choices["alpha_mode"] = "REGULARIZED";
  result.choices["alpha_facets"] = "REGULAR";

  // Freeing the shape and its triangulation is the library's work too (a user's program pays
  // it at the end of the scope), as pointfan counts it.
  start = std::chrono::steady_clock::now();
  facets.clear();
  facets.shrink_to_fit();
  shape.reset();
  result.seconds["release"] = secondsSince(start);
  result.seconds["library"] += result.seconds["release"];
  return result;
}

}  // namespace pf::bench::peer
