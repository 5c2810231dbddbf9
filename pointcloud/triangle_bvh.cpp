#include "pointcloud/triangle_bvh.h"

#include "pointcloud/morton.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_invoke.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace pf::pointcloud {

TriangleBvh::TriangleBvh(const std::vector<Eigen::Vector3d>& positions,
                         const std::vector<Triangle>& tris, int threads) {
  const std::size_t n = tris.size();
  std::vector<Eigen::Vector3d> centroid(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
    for (std::size_t t = range.begin(); t != range.end(); ++t)
      centroid[t] = (positions[tris[t][0]] + positions[tris[t][1]] + positions[tris[t][2]]) / 3.0;
  });
  const std::vector<std::uint32_t> order = mortonOrder(centroid, threads);
  std::vector<Eigen::Vector3d>().swap(centroid);
  tris_.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Triangle& tri = tris[order[i]];
      tris_[i] = {positions[tri[0]], positions[tri[1]] - positions[tri[0]],
                  positions[tri[2]] - positions[tri[0]]};
    }
  });
  // Each subtree's nodes occupy a fixed range of indices that depends on its triangle count
  // only, so the tree is the same whatever the scheduling.
  if (n > 0) {
    nodes_.resize(subtreeNodes(std::uint32_t(n)));
    build(0, 0, std::uint32_t(n));
  }
}

// The slab test and the triangle test are inline (defined before hits, used only here): as
// out-of-line calls they cost 5 % more instructions in csg (callgrind, bunny 100k and sphere 60k).
inline bool TriangleBvh::overlaps(const Node& n, const Eigen::Vector3d& o,
                                  const Eigen::Vector3d& inv, double tmax) {
  double t0 = 0, t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    double near = (n.lo[a] - o[a]) * inv[a];
    double far = (n.hi[a] - o[a]) * inv[a];
    if (std::isnan(near) || std::isnan(far)) {  // 0 * inf: the ray runs in the slab's plane
      if (o[a] < n.lo[a] || o[a] > n.hi[a]) return false;
      continue;
    }
    if (near > far) std::swap(near, far);
    // A relative margin so that a hit exactly on a box face is never culled by rounding.
    far *= 1 + 4e-16 * 4;
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
    if (t0 > t1) return false;
  }
  return true;
}

// Moeller-Trumbore on the triangle grown by kGrow (see there).
inline bool TriangleBvh::intersect(const Tri& tri, const Eigen::Vector3d& o,
                                   const Eigen::Vector3d& d, double tmax, double& t) {
  constexpr double kSlack = kGrow;
  const Eigen::Vector3d p = d.cross(tri.e2);
  const double det = tri.e1.dot(p);
  const double scale = tri.e1.norm() * p.norm();
  if (!(std::abs(det) > 1e-14 * scale)) return false;  // parallel to the triangle
  const double invDet = 1.0 / det;
  const Eigen::Vector3d s = o - tri.a;
  const double u = s.dot(p) * invDet;
  if (u < -kSlack) return false;
  const Eigen::Vector3d q = s.cross(tri.e1);
  const double v = d.dot(q) * invDet;
  if (v < -kSlack || u + v > 1 + kSlack) return false;
  t = tri.e2.dot(q) * invDet;
  return t >= 0 && t <= tmax;
}

void TriangleBvh::hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmax,
                       std::vector<double>& hits) const {
  if (nodes_.empty()) return;
  const Eigen::Vector3d inv(1.0 / dir[0], 1.0 / dir[1], 1.0 / dir[2]);
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!overlaps(node, origin, inv, tmax)) continue;
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
        double t;
        if (intersect(tris_[i], origin, dir, tmax, t)) hits.push_back(t);
      }
    } else if (top + 2 <= 128) {
      stack[top++] = node.first;
      stack[top++] = node.right;
    }
  }
}

// Nodes of the subtree over `count` triangles (a node splits at count / 2 while it holds
// more than kLeafSize); memoised, since a level has at most two distinct counts.
std::uint32_t TriangleBvh::subtreeNodes(std::uint32_t count) {
  if (count <= kLeafSize) return 1;
  const auto known = subtreeSizes_.find(count);
  if (known != subtreeSizes_.end()) return known->second;
  const std::uint32_t size = 1 + subtreeNodes(count / 2) + subtreeNodes(count - count / 2);
  subtreeSizes_.emplace(count, size);
  return size;
}

// subtreeNodes for a count already seen by the constructor (read-only, so threads may share).
std::uint32_t TriangleBvh::subtreeSizes(std::uint32_t count) const {
  return count <= kLeafSize ? 1 : subtreeSizes_.at(count);
}

// Node `index` over tris_[first, first + count): a leaf's box holds its grown triangles; an
// inner node splits its run in half (left child at index + 1, right child after the left
// subtree) and its box is its children's union. Subtrees above kParallelCount are built
// concurrently.
void TriangleBvh::build(std::uint32_t index, std::uint32_t first, std::uint32_t count) {
  Node& node = nodes_[index];
  if (count <= kLeafSize) {  // a leaf; its subtree's other slots stay unused
    node.lo = Eigen::Vector3d::Constant(INFINITY);
    node.hi = Eigen::Vector3d::Constant(-INFINITY);
    for (std::uint32_t i = first; i < first + count; ++i) {
      const Tri& t = tris_[i];
      const Eigen::Vector3d m = t.a + (t.e1 + t.e2) / 3.0;
      for (const Eigen::Vector3d& corner :
           {t.a, Eigen::Vector3d(t.a + t.e1), Eigen::Vector3d(t.a + t.e2)}) {
        // The grown triangle's corner, a little further out for rounding.
        const Eigen::Vector3d v = m + (1 + 3 * kGrow + 1e-9) * (corner - m);
        node.lo = node.lo.cwiseMin(v);
        node.hi = node.hi.cwiseMax(v);
      }
    }
    node.first = first;
    node.count = count;
    return;
  }
  const std::uint32_t half = count / 2;
  const std::uint32_t left = index + 1, right = left + subtreeSizes(half);
  auto buildLeft = [&] { build(left, first, half); };
  auto buildRight = [&] { build(right, first + half, count - half); };
  if (count > kParallelCount) {
    tbb::parallel_invoke(buildLeft, buildRight);
  } else {
    buildLeft();
    buildRight();
  }
  node.lo = nodes_[left].lo.cwiseMin(nodes_[right].lo);
  node.hi = nodes_[left].hi.cwiseMax(nodes_[right].hi);
  node.first = left;
  node.right = right;
  node.count = 0;
}

}  // namespace pf::pointcloud
