#include "bench/reduction/cgal_peer.h"

#include <CGAL/Simple_cartesian.h>
#include <CGAL/grid_simplify_point_set.h>
#include <CGAL/hierarchy_simplify_point_set.h>
#include <CGAL/tags.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <chrono>
#include <iterator>

namespace pf::bench {

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<Point> toCgal(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Point> pts;
  pts.reserve(points.size());
  for (const auto& p : points) pts.emplace_back(p.x(), p.y(), p.z());
  return pts;
}

std::vector<Eigen::Vector3d> fromCgal(const std::vector<Point>& pts) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(p.x(), p.y(), p.z());
  return out;
}

}  // namespace

PeerResult cgalHierarchySimplify(const std::vector<Eigen::Vector3d>& points, unsigned size,
                                 double variation) {
  std::vector<Point> pts = toCgal(points);
  const auto start = std::chrono::steady_clock::now();
  auto end = CGAL::hierarchy_simplify_point_set(
      pts, CGAL::parameters::size(size).maximum_variation(variation));
  pts.erase(end, pts.end());
  PeerResult r;
  r.seconds = seconds(start);
  r.points = fromCgal(pts);
  return r;
}

PeerResult cgalGridSimplify(const std::vector<Eigen::Vector3d>& points, double cell) {
  std::vector<Point> pts = toCgal(points);
  const auto start = std::chrono::steady_clock::now();
  auto end = CGAL::grid_simplify_point_set(pts, cell);
  pts.erase(end, pts.end());
  PeerResult r;
  r.seconds = seconds(start);
  r.points = fromCgal(pts);
  return r;
}

PeerResult cgalWlop(const std::vector<Eigen::Vector3d>& points, double percentage) {
  std::vector<Point> pts = toCgal(points);  // CGAL 5.5 wants a mutable range here
  std::vector<Point> out;
  const auto start = std::chrono::steady_clock::now();
  CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_if_available_tag>(
      pts, std::back_inserter(out), CGAL::parameters::select_percentage(percentage));
  PeerResult r;
  r.seconds = seconds(start);
  r.points = fromCgal(out);
  return r;
}

}  // namespace pf::bench
