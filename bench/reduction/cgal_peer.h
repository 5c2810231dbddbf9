#pragma once
// CGAL's point-set simplifications as peers of our reduction (bench only; CGAL stays here).

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::bench {

/// What a peer produced: the kept (or, for WLOP, new) points and the seconds it took.
struct PeerResult {
  std::vector<Eigen::Vector3d> points;
  double seconds = 0;
};

/// CGAL::hierarchy_simplify_point_set with clusters of at most `size` points and maximum
/// variation `variation`.
PeerResult cgalHierarchySimplify(const std::vector<Eigen::Vector3d>& points, unsigned size,
                                 double variation);

/// CGAL::grid_simplify_point_set with cells of edge `cell` (model units).
PeerResult cgalGridSimplify(const std::vector<Eigen::Vector3d>& points, double cell);

/// CGAL::wlop_simplify_and_regularize_point_set keeping `percentage` % of the points, in
/// parallel where CGAL was built with TBB, with CGAL's default neighbour radius.
PeerResult cgalWlop(const std::vector<Eigen::Vector3d>& points, double percentage);

}  // namespace pf::bench
