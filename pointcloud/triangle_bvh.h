#pragma once
// A bounding-volume hierarchy of triangles for segment and ray hits: the other cloud's fans in
// the inside/outside tests of Section 6.3 (pointcloud/inside_outside.h).

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <vector>

namespace pf::pointcloud {

/// Triangles in a linear BVH, answering where a segment or ray origin + t dir meets them.
///
/// Why a BVH of our own: every tree edge of one cloud (10^5 - 10^6 of them) is tested against
/// the fan triangles of the other, and the root votes cast rays through the whole cloud; brute
/// force is O(edges x triangles). The core may not link Embree (STYLE.md: it belongs to eval/),
/// and a uniform grid suits the short tree edges but not the long root rays nor scans of very
/// uneven density. A BVH handles segments and rays alike in O(log n) each, and in double
/// precision its hits agree with the exact triangle test.
///
/// Built as a linear BVH: the triangles sorted by the Morton code of their centroids, each node
/// splitting its run of that order in half. A half of a Morton run is a union of octree cells,
/// so the split is spatial without looking at the triangles; the build is one sort and one
/// pass (it was a median split along the longest axis, nth_element at every level: 2.6 s of
/// one core for the 1.5 million fan triangles of 500,000 random sphere points, 0.25 s now,
/// with the same edge-test and ray times). The tree is the same whatever the thread count.
class TriangleBvh {
 public:
  /// Each triangle is grown by kGrow in barycentric terms for the hit test (each vertex moved
  /// away from the centroid by 3 kGrow of its distance). The fans of an irregular sample do not
  /// cover the surface everywhere: a tree edge of a random sample slipped through a gap beside
  /// a fan triangle (barycentric u + v = 1.08), which flips a whole subtree. The grown
  /// triangles close such gaps; hits of overlapping grown triangles merge into one crossing
  /// downstream, and a grown triangle still lies in its plane, so it is only met by lines that
  /// pass through the surface there.
  static constexpr double kGrow = 0.2;

  /// The hierarchy of `triangles` (indices into `positions`, which are copied). `threads`
  /// bounds the Morton sort (0 = all cores; the caller's task arena bounds the rest).
  TriangleBvh(const std::vector<Eigen::Vector3d>& positions, const std::vector<Triangle>& triangles,
              int threads);

  /// Whether it holds no triangle.
  bool empty() const { return tris_.empty(); }

  /// Appends to `hits` the parameters t in [0, tmax] where origin + t dir meets a (grown)
  /// triangle, in no particular order; one per triangle met. `dir` need not be unit length
  /// (t is in its units); tmax may be infinite (a ray).
  void hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmax,
            std::vector<double>& hits) const;

 private:
  static constexpr std::uint32_t kLeafSize = 4;
  static constexpr std::uint32_t kParallelCount = 1u << 15;
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    std::uint32_t first = 0, count = 0;  // count 0: children at first and right
    std::uint32_t right = 0;
  };
  struct Tri {
    Eigen::Vector3d a, e1, e2;
  };

  static bool overlaps(const Node& node, const Eigen::Vector3d& origin, const Eigen::Vector3d& inv,
                       double tmax);
  static bool intersect(const Tri& tri, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                        double tmax, double& t);
  std::uint32_t subtreeNodes(std::uint32_t count);
  std::uint32_t subtreeSizes(std::uint32_t count) const;
  void build(std::uint32_t index, std::uint32_t first, std::uint32_t count);

  std::map<std::uint32_t, std::uint32_t> subtreeSizes_;
  std::vector<Node> nodes_;
  std::vector<Tri> tris_;
};

}  // namespace pf::pointcloud
