// Section 6.3 of Linsen (2001): CSG of closed point clouds by spanning-tree propagation of
// inside/outside across the other cloud's triangle fans.

#include "pointcloud/csg.h"

#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/morton.h"
#include "pointcloud/neighbourhood.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_invoke.h>
#include <oneapi/tbb/parallel_reduce.h>
#include <oneapi/tbb/parallel_sort.h>
#include <oneapi/tbb/task_arena.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>

namespace pf::pointcloud {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// -------------------------------------------------------------------------------------------
// The fans of a cloud as a bounding-volume hierarchy of triangles.
//
// Why a BVH of our own: every tree edge of one cloud (10^5 - 10^6 of them) is tested against
// the fan triangles of the other, and the root votes cast rays through the whole cloud; brute
// force is O(edges x triangles). The core may not link Embree (STYLE.md: it belongs to eval/),
// and a uniform grid suits the short tree edges but not the long root rays nor scans of very
// uneven density. A BVH handles segments and rays alike in O(log n) each, and in double
// precision its hits agree with the exact triangle test.
//
// Built as a linear BVH: the triangles sorted by the Morton code of their centroids, each node
// splitting its run of that order in half. A half of a Morton run is a union of octree cells,
// so the split is spatial without looking at the triangles; the build is one sort and one
// pass (it was a median split along the longest axis, nth_element at every level: 2.6 s of
// one core for the 1.5 million fan triangles of 500,000 random sphere points, 0.25 s now,
// with the same edge-test and ray times).
class TriangleBvh {
 public:
  TriangleBvh(const std::vector<Eigen::Vector3d>& positions, const std::vector<Triangle>& tris,
              int threads) {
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

  bool empty() const { return tris_.empty(); }

  // Parameters t in [0, tmax] where origin + t dir meets a triangle, appended to `hits`.
  void hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmax,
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

 private:
  static constexpr std::uint32_t kLeafSize = 4;
  static constexpr double kGrow = 0.2;
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    std::uint32_t first = 0, count = 0;  // count 0: children at first and right
    std::uint32_t right = 0;
  };
  struct Tri {
    Eigen::Vector3d a, e1, e2;
  };

  static bool overlaps(const Node& n, const Eigen::Vector3d& o, const Eigen::Vector3d& inv,
                       double tmax) {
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

  // Moeller-Trumbore on the triangle grown by kGrow in barycentric terms (each vertex moved
  // away from the centroid by 3 kGrow of its distance). The fans of an irregular sample do not
  // cover the surface everywhere: a tree edge of a random sample slipped through a gap beside
  // a fan triangle (barycentric u + v = 1.08), which flips a whole subtree. The grown triangles
  // close such gaps; hits of overlapping grown triangles merge into one crossing downstream,
  // and a grown triangle still lies in its plane, so it is only met by edges that pass
  // through the surface there.
  static bool intersect(const Tri& tri, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        double tmax, double& t) {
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

  // Nodes of the subtree over `count` triangles (a node splits at count / 2 while it holds
  // more than kLeafSize); memoised, since a level has at most two distinct counts.
  std::uint32_t subtreeNodes(std::uint32_t count) {
    if (count <= kLeafSize) return 1;
    const auto known = subtreeSizes_.find(count);
    if (known != subtreeSizes_.end()) return known->second;
    const std::uint32_t size = 1 + subtreeNodes(count / 2) + subtreeNodes(count - count / 2);
    subtreeSizes_.emplace(count, size);
    return size;
  }

  // Node `index` over tris_[first, first + count): a leaf's box holds its grown triangles; an
  // inner node splits its run in half (left child at index + 1, right child after the left
  // subtree) and its box is its children's union. Subtrees above kParallelCount are built
  // concurrently.
  void build(std::uint32_t index, std::uint32_t first, std::uint32_t count) {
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

  // subtreeNodes for a count already seen by the constructor (read-only, so threads may share).
  std::uint32_t subtreeSizes(std::uint32_t count) const {
    return count <= kLeafSize ? 1 : subtreeSizes_.at(count);
  }

  static constexpr std::uint32_t kParallelCount = 1u << 15;
  std::map<std::uint32_t, std::uint32_t> subtreeSizes_;
  std::vector<Node> nodes_;
  std::vector<Tri> tris_;
};

// The other cloud's surface: its fans in a BVH, and the distance below which hits along a line
// are taken for one crossing. The fans of neighbouring points overlap (each point has its own
// fan over its ring), so one passage through the surface meets up to a few triangles at about
// the same place; Section 6.3 assumes a tree edge crosses the surface at most once, and hits
// closer together than the surface's sample spacing cannot be told apart from such copies.
struct Surface {
  std::unique_ptr<TriangleBvh> bvh;
  double mergeDistance = 0;                                // model units
  double longestEdge = 0;                                  // longest fan-triangle edge, model units
  const std::vector<Eigen::Vector3d>* vertices = nullptr;  // the surface's points
  std::size_t triangles = 0;
};

Surface buildSurface(const std::vector<Eigen::Vector3d>& positions, const Neighbourhoods& nb,
                     int threads) {
  Surface s;
  const FanTriangles fans = fanTriangles(nb, positions, threads);
  s.triangles = fans.triangles.size();
  // Sum of the spokes and the longest edge; a deterministic reduction, so that the merge
  // distance (and with it the classification) does not depend on the thread count.
  const auto [sum, longest] = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, fans.triangles.size(), 1 << 14),
      std::pair<double, double>(0.0, 0.0),
      [&](const tbb::blocked_range<std::size_t>& range, std::pair<double, double> acc) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const Triangle& t = fans.triangles[i];
          const double e0 = (positions[t[1]] - positions[t[0]]).norm();
          const double e1 = (positions[t[2]] - positions[t[0]]).norm();
          const double e2 = (positions[t[2]] - positions[t[1]]).norm();
          acc.first += e0 + e1;
          acc.second = std::max({acc.second, e0, e1, e2});
        }
        return acc;
      },
      [](std::pair<double, double> a, std::pair<double, double> b) {
        return std::pair<double, double>(a.first + b.first, std::max(a.second, b.second));
      });
  s.longestEdge = longest;
  s.vertices = &positions;
  s.mergeDistance = fans.triangles.empty() ? 0 : sum / double(2 * fans.triangles.size());
  s.bvh = std::make_unique<TriangleBvh>(positions, fans.triangles, threads);
  return s;
}

// Number of separate crossings of origin + t dir, t in [0, tmax], with the surface.
int crossings(const Surface& s, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
              double tmax, std::vector<double>& scratch) {
  scratch.clear();
  s.bvh->hits(origin, dir, tmax, scratch);
  if (scratch.empty()) return 0;
  std::sort(scratch.begin(), scratch.end());
  const double gap = s.mergeDistance / dir.norm();  // in units of t
  int count = 1;
  for (std::size_t i = 1; i < scratch.size(); ++i)
    if (scratch[i] - scratch[i - 1] > gap) ++count;
  return count;
}

// The points of a cloud bucketed in cubic cells of one size, for two questions of classify
// about a point q and the other cloud's surface points: is any of them in q's cell or its 26
// neighbours (then q is "near"), and is any within a radius no larger than the cell (then q is
// not "clear")? Cells are keyed by their integer coordinates, packed exactly (no collisions),
// in an open-addressing hash table.
//
// Why not the kd-tree of the surface: the clear test asks its nearest point for ~10^5 band
// points, and that search (with the tree's build on first use) was 1-2 s of one core on 500,000
// random sphere points; this grid answers from 27 cells of a few points each, 10x faster. The
// near test used to look up 27 cell keys per point in a sorted array (0.7 s of one core); the
// grid marks the neighbours of occupied cells once, and a point asks for its own cell.
class CellGrid {
 public:
  /// `markNear`: answer nearCells (costs a table of up to 27 slots per occupied cell).
  CellGrid(const std::vector<Eigen::Vector3d>& points, double cell, bool markNear) {
    if (points.empty() || !(cell > 0) || !std::isfinite(cell)) return;
    lo_ = hi_ = points[0];
    for (const auto& p : points) lo_ = lo_.cwiseMin(p), hi_ = hi_.cwiseMax(p);
    // At most 2^20 cells a side (keys of 21 bits per axis, with a margin of one cell on each
    // side): a coarser cell keeps both answers right (the near test only grows, the clear test
    // looks at every point of the 27 cells around q, and those hold the ball of the radius).
    cell_ = std::max(cell, (hi_ - lo_).maxCoeff() / double(1 << 20));
    inv_ = 1.0 / cell_;
    const std::size_t n = points.size();
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i)
        keyed[i] = {pack(coordinates(points[i])), std::uint32_t(i)};
    });
    tbb::parallel_sort(keyed.begin(), keyed.end());
    points_.resize(n);
    for (std::size_t i = 0; i < n; ++i) points_[i] = points[keyed[i].second];
    std::size_t cells = 0;
    for (std::size_t i = 0; i < n; ++i) cells += i == 0 || keyed[i].first != keyed[i - 1].first;
    std::size_t slots = 16;
    while (slots < 2 * (markNear ? 27 : 1) * cells) slots *= 2;  // room for the near marks
    slots_.assign(slots, Slot{});
    for (std::size_t i = 0; i < n;) {
      std::size_t j = i;
      while (j < n && keyed[j].first == keyed[i].first) ++j;
      Slot& slot = find(keyed[i].first);
      slot.key = keyed[i].first;
      slot.first = std::uint32_t(i);
      slot.count = std::uint32_t(j - i);
      i = j;
    }
    // The near marks: every cell next to an occupied one (itself included).
    for (std::size_t i = 0; i < n && markNear; ++i) {
      if (i > 0 && keyed[i].first == keyed[i - 1].first) continue;
      const Eigen::Vector3i c = unpack(keyed[i].first);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const std::uint64_t key = pack(c + Eigen::Vector3i(dx, dy, dz));
            Slot& slot = find(key);
            slot.key = key;
            slot.near = 1;
          }
    }
  }

  /// Whether a point lies in q's cell or one of its 26 neighbours.
  bool nearCells(const Eigen::Vector3d& q) const {
    if (slots_.empty()) return false;
    const Eigen::Vector3i c = coordinates(q);
    if (!inside(c)) return false;
    const Slot& slot = find(pack(c));
    return slot.key != kEmpty && slot.near;
  }

  /// Whether a point lies within `radius` (<= the cell size) of q.
  bool anyWithin(const Eigen::Vector3d& q, double radius) const {
    if (slots_.empty()) return false;
    const Eigen::Vector3i c = coordinates(q);
    const double r2 = radius * radius;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const Eigen::Vector3i d = c + Eigen::Vector3i(dx, dy, dz);
          if (!inside(d)) continue;
          const Slot& slot = find(pack(d));
          if (slot.key == kEmpty) continue;
          for (std::uint32_t i = slot.first; i < slot.first + slot.count; ++i)
            if ((points_[i] - q).squaredNorm() <= r2) return true;
        }
    return false;
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  static constexpr int kSide = 1 << 21;  // cell coordinates in [0, kSide), margin included
  struct Slot {
    std::uint64_t key = kEmpty;
    std::uint32_t first = 0, count = 0;  // the cell's points in points_ (count 0: none)
    std::uint8_t near = 0;               // the cell or a neighbour holds a point
  };

  // Cell coordinates, shifted by one so that the neighbours of every point's cell are >= 0;
  // far outside the box they are clamped to -1 or kSide (outside, no neighbours).
  Eigen::Vector3i coordinates(const Eigen::Vector3d& p) const {
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a) {
      const double x = std::floor((p[a] - lo_[a]) * inv_) + 1;
      c[a] = int(std::clamp(x, -2.0, double(kSide) + 1));
    }
    return c;
  }
  static bool inside(const Eigen::Vector3i& c) {
    return (c.array() >= 0).all() && (c.array() < kSide).all();
  }
  static std::uint64_t pack(const Eigen::Vector3i& c) {
    return std::uint64_t(c[0]) | std::uint64_t(c[1]) << 21 | std::uint64_t(c[2]) << 42;
  }
  static Eigen::Vector3i unpack(std::uint64_t key) {
    const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
    return Eigen::Vector3i(int(key & mask), int(key >> 21 & mask), int(key >> 42 & mask));
  }
  static std::size_t hash(std::uint64_t key) {
    key ^= key >> 33;
    key *= 0xff51afd7ed558ccdULL;
    key ^= key >> 33;
    return std::size_t(key);
  }
  // The slot holding `key`, or the empty slot where it would go (linear probing).
  const Slot& find(std::uint64_t key) const {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t s = hash(key) & mask;; s = (s + 1) & mask)
      if (slots_[s].key == key || slots_[s].key == kEmpty) return slots_[s];
  }
  Slot& find(std::uint64_t key) {
    return const_cast<Slot&>(static_cast<const CellGrid&>(*this).find(key));
  }

  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = Eigen::Vector3d::Zero();
  double cell_ = 0, inv_ = 0;
  std::vector<Eigen::Vector3d> points_;  // sorted by cell
  std::vector<Slot> slots_;
};

struct ClassifyStats {
  std::size_t components = 0;     // pieces classified by a ray vote
  std::size_t crossingEdges = 0;  // tree edges that cross the surface
  std::size_t splitVotes = 0;     // votes whose rays disagreed
  std::size_t bandVotes = 0;      // groups of band points clear of the surface, one vote each
};

// Band points farther than this many mean fan spokes (about sample spacings) from the other
// surface's nearest point are labelled from votes of their own (see classify).
constexpr double kVoteSpacings = 2.0;

struct Edge {
  double length2;
  std::uint32_t a, b;
  bool operator<(const Edge& o) const {
    if (length2 != o.length2) return length2 < o.length2;
    if (a != o.a) return a < o.a;
    return b < o.b;
  }
};

std::uint32_t findRoot(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// The points' inside/outside of `surface` (Section 6.3). The tree is the Euclidean minimal
// spanning tree of the ring graph (i joined to every member of its ring): the paper's tree of
// Section 3 is weighted by normal agreement for orientation, but here short edges matter, since
// the method assumes an edge crosses the other surface at most once.
std::vector<std::uint8_t> classify(const std::vector<Eigen::Vector3d>& points,
                                   const Neighbourhoods& nb, const Surface& surface,
                                   const CsgOptions& options, ClassifyStats& stats) {
  const std::size_t n = points.size();
  std::vector<std::uint8_t> inside(n, 0);
  if (n == 0) return inside;
  if (!surface.bvh || surface.bvh->empty()) {  // no surface: nothing is inside
    return inside;
  }
  // Kruskal over the ring edges, each once: i - j from i's ring when i < j, or when j's ring
  // does not hold i (most ring edges are in both rings; sorting them twice cost more than the
  // look into j's ring).
  std::vector<Edge> edges;
  edges.reserve(nb.indices.size() * 3 / 5);
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t j : nb.ring(i)) {
      if (j == i) continue;
      if (j < i) {
        const auto ring = nb.ring(j);
        if (std::find(ring.begin(), ring.end(), std::uint32_t(i)) != ring.end()) continue;
      }
      const std::uint32_t a = std::min<std::uint32_t>(std::uint32_t(i), j);
      const std::uint32_t b = std::max<std::uint32_t>(std::uint32_t(i), j);
      edges.push_back({(points[a] - points[b]).squaredNorm(), a, b});
    }
  tbb::parallel_sort(edges.begin(), edges.end());
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> tree;
  tree.reserve(n);
  for (const Edge& e : edges) {
    const std::uint32_t ra = findRoot(parent, e.a), rb = findRoot(parent, e.b);
    if (ra == rb) continue;
    parent[ra] = rb;
    tree.emplace_back(e.a, e.b);
  }
  std::vector<Edge>().swap(edges);

  // Every tree edge tested against the surface, in parallel.
  std::vector<std::uint8_t> flips(tree.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tree.size(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      std::vector<double> scratch;
                      for (std::size_t e = range.begin(); e != range.end(); ++e) {
                        const Eigen::Vector3d& p = points[tree[e].first];
                        const Eigen::Vector3d d = points[tree[e].second] - p;
                        flips[e] = std::uint8_t(crossings(surface, p, d, 1.0, scratch) & 1);
                      }
                    });
  for (std::uint8_t f : flips) stats.crossingEdges += f;

  // Adjacency of the tree (flat), then a breadth-first walk from each component's first point.
  std::vector<std::uint32_t> offsets(n + 1, 0);
  for (const auto& e : tree) ++offsets[e.first + 1], ++offsets[e.second + 1];
  for (std::size_t i = 0; i < n; ++i) offsets[i + 1] += offsets[i];
  std::vector<std::uint32_t> adjacent(offsets[n]), adjacentEdge(offsets[n]);
  {
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::uint32_t e = 0; e < tree.size(); ++e) {
      const auto [a, b] = tree[e];
      adjacent[fill[a]] = b, adjacentEdge[fill[a]++] = e;
      adjacent[fill[b]] = a, adjacentEdge[fill[b]++] = e;
    }
  }

  // Robustness. In the paper every edge test is trusted, and one edge that slips through a gap
  // of irregular fans flips its whole subtree (measured on random sphere samples: up to 70 %
  // of a cloud wrong). A tree edge can only meet the surface where it comes within the reach
  // of a fan triangle of a surface point, so away from the surface the tree needs no tests:
  // its pieces there are each classified by a ray vote, and the inside/outside is propagated
  // along the tree, with the edge tests of Section 6.3, only through the band near the other
  // surface. A failed edge test then affects only band points downstream of it.
  const double grownEdge = (1 + 3 * 0.2) * surface.longestEdge;  // TriangleBvh::kGrow = 0.2
  // Which points are far from the surface, by a grid of its points with cells of the reach: a
  // point whose cell and 26 neighbour cells hold no surface point is farther than one cell.
  // (A conservative test in O(1) per point; exact nearest-point distances cost 10x more.)
  double longestTreeEdge = 0;
  for (const auto& [a, b] : tree)
    longestTreeEdge = std::max(longestTreeEdge, (points[a] - points[b]).norm());
  const double cell = grownEdge + longestTreeEdge;
  std::vector<std::uint8_t> far(n, 0);
  if (cell > 0 && std::isfinite(cell)) {
    const CellGrid grid(*surface.vertices, cell, /*markNear=*/true);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t i = range.begin(); i != range.end(); ++i)
                          far[i] = grid.nearCells(points[i]) ? 0 : 1;
                      });
  }
  // An edge is safe when both ends are far: no triangle comes within its reach.
  std::vector<std::uint8_t> safe(tree.size(), 0);
  for (std::size_t e = 0; e < tree.size(); ++e) safe[e] = far[tree[e].first] & far[tree[e].second];
  // Pieces joined by safe edges; a piece holding a point beyond reach gets a ray vote there.
  std::vector<std::uint32_t> piece(n, UINT32_MAX);
  std::vector<std::uint32_t> anchors;  // the voting point of each piece, or UINT32_MAX
  std::vector<std::uint32_t> queue;
  queue.reserve(n);
  for (std::uint32_t start = 0; start < n; ++start) {
    if (piece[start] != UINT32_MAX) continue;
    const std::uint32_t c = std::uint32_t(anchors.size());
    anchors.push_back(UINT32_MAX);
    piece[start] = c;
    queue.assign(1, start);
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::uint32_t p = queue[head];
      if (anchors[c] == UINT32_MAX && far[p]) anchors[c] = p;
      for (std::uint32_t x = offsets[p]; x < offsets[p + 1]; ++x) {
        const std::uint32_t q = adjacent[x];
        if (!safe[adjacentEdge[x]] || piece[q] != UINT32_MAX) continue;
        piece[q] = c;
        queue.push_back(q);
      }
    }
  }

  // The ray vote: rays in several fixed random directions, majority of the parities.
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> gauss;
  std::vector<Eigen::Vector3d> directions;
  for (int r = 0; r < options.rays; ++r) {
    Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    directions.push_back(d.normalized());
  }
  std::atomic<std::size_t> splitVotes{0};
  // Rays are cast until the majority is decided (4 of 7 agreeing), which gives the majority of
  // all of them at about 4/7 of the cost where they agree.
  auto vote = [&](std::uint32_t point, std::vector<double>& scratch) {
    const int needed = options.rays / 2 + 1;
    int odd = 0, even = 0;
    for (const auto& d : directions) {
      (crossings(surface, points[point], d, INFINITY, scratch) & 1 ? odd : even) += 1;
      if (odd >= needed || even >= needed) break;
    }
    if (odd != 0 && even != 0) splitVotes.fetch_add(1, std::memory_order_relaxed);
    return std::uint8_t(odd >= needed);
  };
  std::vector<std::uint8_t> pieceInside(anchors.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, anchors.size(), 64),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      std::vector<double> scratch;
                      for (std::size_t c = range.begin(); c != range.end(); ++c)
                        if (anchors[c] != UINT32_MAX) pieceInside[c] = vote(anchors[c], scratch);
                    });
  // Band points still well clear of the surface (farther than kVoteSpacings mean spokes from
  // its nearest point) are labelled apart from the rest of the band. Without this one failed
  // edge test near the surface flipped every band point behind it, up to the band's outer
  // edge, which the longest fan edge sets: on uniformly random spheres 193 of 10^6 points came
  // out wrong as far as 16 spacings from the other surface. The clear points form groups
  // joined by tree edges between clear points (edges that stay away from the surface, so
  // their tests are clean); each group is seeded by one ray vote and labelled along its own
  // edges. Only the thin shell around the surface then depends on edge tests near it.
  std::vector<std::uint8_t> clearLabelled(n, 0);
  std::vector<std::uint32_t> clearQueue;
  std::size_t clearGroups = 0;
  {
    const double clearance = kVoteSpacings * surface.mergeDistance;
    std::vector<std::uint32_t> band;
    for (std::uint32_t i = 0; i < n; ++i)
      if (anchors[piece[i]] == UINT32_MAX) band.push_back(i);
    std::vector<std::uint8_t> clear(n, 0);
    if (!band.empty() && clearance > 0 && std::isfinite(clearance)) {
      // Clear: no surface point within the clearance (band points have surface points near).
      const CellGrid grid(*surface.vertices, clearance, /*markNear=*/false);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, band.size(), 1024),
                        [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t b = range.begin(); b != range.end(); ++b)
                            clear[band[b]] = !grid.anyWithin(points[band[b]], clearance);
                        });
    }
    std::vector<double> scratch;
    for (const std::uint32_t start : band) {
      if (!clear[start] || clearLabelled[start]) continue;
      ++clearGroups;
      inside[start] = vote(start, scratch);
      clearLabelled[start] = 1;
      const std::size_t head0 = clearQueue.size();
      clearQueue.push_back(start);
      for (std::size_t h = head0; h < clearQueue.size(); ++h) {
        const std::uint32_t p = clearQueue[h];
        for (std::uint32_t x = offsets[p]; x < offsets[p + 1]; ++x) {
          const std::uint32_t q = adjacent[x];
          if (!clear[q] || clearLabelled[q] || anchors[piece[q]] != UINT32_MAX) continue;
          clearLabelled[q] = 1;
          inside[q] = inside[p] ^ flips[adjacentEdge[x]];
          clearQueue.push_back(q);
        }
      }
    }
  }
  // Labels: the voted pieces and band points, then breadth-first along the tree through the
  // rest of the band, flipping at every edge that crosses the surface. A tree component
  // entirely in the band is seeded by a vote at its first point.
  std::vector<std::uint8_t> labelled(n, 0);
  queue.clear();
  for (std::uint32_t i = 0; i < n; ++i)
    if (anchors[piece[i]] != UINT32_MAX || clearLabelled[i]) {
      if (!clearLabelled[i]) inside[i] = pieceInside[piece[i]];
      labelled[i] = 1;
      queue.push_back(i);
    }
  std::vector<double> scratch;
  std::size_t head = 0;
  for (std::uint32_t seed = 0;; ++seed) {
    for (; head < queue.size(); ++head) {
      const std::uint32_t p = queue[head];
      for (std::uint32_t x = offsets[p]; x < offsets[p + 1]; ++x) {
        const std::uint32_t q = adjacent[x];
        if (labelled[q]) continue;
        labelled[q] = 1;
        inside[q] = inside[p] ^ flips[adjacentEdge[x]];
        queue.push_back(q);
      }
    }
    while (seed < n && labelled[seed]) ++seed;
    if (seed >= n) break;
    inside[seed] = vote(seed, scratch);
    labelled[seed] = 1;
    queue.push_back(seed);
    ++stats.components;  // counted below with the voted pieces
  }
  for (std::uint32_t a : anchors) stats.components += a != UINT32_MAX ? 1 : 0;
  stats.bandVotes = clearGroups;
  stats.splitVotes = splitVotes.load();
  return inside;
}

void checkOptions(const CsgOptions& o) {
  if (o.k < 3) throw InputError("csg: k = " + std::to_string(o.k) + " must be at least 3");
  if (o.rays < 1 || o.rays % 2 == 0)
    throw InputError("csg: rays = " + std::to_string(o.rays) + " must be odd and positive");
  if (!(o.maxBoundaryFraction >= 0 && o.maxBoundaryFraction <= 1))
    throw InputError("csg: maxBoundaryFraction must be in [0, 1]");
}

// The rings of `points` (over a kNN index of their own).
Neighbourhoods neighbourhoodsOf(const std::vector<Eigen::Vector3d>& points, const CsgOptions& o) {
  if (points.size() < 3) {  // no fan: every point alone
    Neighbourhoods nb;
    nb.offsets.assign(points.size() + 1, 0);
    nb.boundary.assign(points.size(), 1);
    nb.planeNormals.assign(points.size(), Eigen::Vector3f::UnitZ());
    return nb;
  }
  NeighbourhoodOptions no;
  no.k = o.k;
  no.maxAngle = o.maxAngle;
  no.threads = o.threads;
  return computeNeighbourhoods(KnnIndex(points, o.threads), points, no);
}

// Per point, 1 where it lies on an open rim: its ring does not close (a boundary point of
// Section 3) and every member of its ring lies within 30 degrees of its plane. Why the second
// condition: at the fold of a thin part (an ear, a horn, the tip of a tail) the nearest points
// include the part's other side, a thickness below; projected into the plane it falls on the
// same side as the near one, so the ring has a gap there although the surface goes on. Those
// points are not a rim: counted as one, samples of 7 of CGAL's 55 closed demo meshes (cow,
// camel, elk, hand, man, cheese, mpi_triang; 300,000 points each) had runs of 16-84 boundary
// points and were refused as open. On a real rim the ring's members follow the surface, whose
// bend over a ring is far below 30 degrees.
std::vector<std::uint8_t> rimPoints(const Neighbourhoods& nb,
                                    const std::vector<Eigen::Vector3d>& positions) {
  const double sin30 = 0.5;
  std::vector<std::uint8_t> rim(nb.size(), 0);
  for (std::size_t i = 0; i < nb.size(); ++i) {
    if (!nb.isBoundary(i)) continue;
    const Eigen::Vector3d n = nb.planeNormals[i].cast<double>();
    bool folded = false;
    for (std::uint32_t j : nb.ring(i)) {
      const Eigen::Vector3d d = positions[j] - positions[i];
      folded = folded || std::abs(d.dot(n)) > sin30 * d.norm();
    }
    rim[i] = folded ? 0 : 1;
  }
  return rim;
}

// The largest set of rim points connected through their rings.
std::size_t largestRun(const Neighbourhoods& nb, const std::vector<std::uint8_t>& rim) {
  const std::size_t n = nb.size();
  std::vector<std::uint8_t> seen(n, 0);
  std::vector<std::uint32_t> stack;
  std::size_t largest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!rim[i] || seen[i]) continue;
    std::size_t size = 0;
    seen[i] = 1;
    stack.assign(1, std::uint32_t(i));
    while (!stack.empty()) {
      const std::uint32_t x = stack.back();
      stack.pop_back();
      ++size;
      for (std::uint32_t j : nb.ring(x))
        if (rim[j] && !seen[j]) seen[j] = 1, stack.push_back(j);
    }
    largest = std::max(largest, size);
  }
  return largest;
}

// The closedness check; returns the warning (empty when closed), throws without allowOpen.
std::string checkClosed(const std::string& name, std::size_t boundary, std::size_t run,
                        std::size_t n, const CsgOptions& o) {
  const bool many = double(boundary) > o.maxBoundaryFraction * double(n);
  const bool rim = n >= 3 && run >= o.maxBoundaryRun;
  if (n == 0 || (!many && !rim)) return {};
  std::ostringstream msg;
  msg.precision(3);
  msg << name << ": " << boundary << " of " << n << " points (" << 100.0 * double(boundary) / n
      << " %) are boundary points";
  if (many) msg << ", more than " << 100.0 * o.maxBoundaryFraction << " %";
  if (rim) msg << ", " << run << " of them in one connected run (a rim)";
  msg << ": the cloud is not closed, and CSG needs closed surfaces";
  if (!o.allowOpen)
    throw InputError(msg.str() + " (to take it anyway: --allow-open, CsgOptions::allowOpen)");
  return msg.str() + " (taken anyway: inside/outside may be wrong)";
}

template <typename F>
auto inArena(int threads, F&& work) {
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  return arena.execute(std::forward<F>(work));
}

// A and B's kept points, attributes kept where both clouds have them.
PointCloud mergeKept(const PointCloud& a, const std::vector<bool>& keepA, const PointCloud& b,
                     const std::vector<bool>& keepB, bool flipB) {
  PointCloud pa = selectPoints(a, keepA), pb = selectPoints(b, keepB);
  PointCloud out;
  out.positions = std::move(pa.positions);
  out.positions.insert(out.positions.end(), pb.positions.begin(), pb.positions.end());
  const bool normals = a.hasNormals() && b.hasNormals();
  const bool colors = a.hasColors() && b.hasColors();
  if (normals) {
    out.normals = std::move(pa.normals);
    for (const auto& nrm : pb.normals) out.normals.push_back(flipB ? Eigen::Vector3f(-nrm) : nrm);
  }
  if (colors) {
    out.colors = std::move(pa.colors);
    out.colors.insert(out.colors.end(), pb.colors.begin(), pb.colors.end());
  }
  for (const ScalarField& fa : pa.scalars) {
    const ScalarField* fb = pb.scalar(fa.name);
    if (!fb || fb->plyType != fa.plyType) continue;
    ScalarField f = fa;
    f.values.insert(f.values.end(), fb->values.begin(), fb->values.end());
    out.scalars.push_back(std::move(f));
  }
  return out;
}

// A cloud's positions in Morton order, and that order (slot -> caller index). CSG runs on
// these copies: the rings, fans, tree walks and grids all look at neighbours, and in the
// caller's order (random, say) every such look missed the cache: 500,000 random sphere points
// each took 6.6 s in the caller's order, against 5.1 s in near-Morton order.
struct MortonCopy {
  std::vector<std::uint32_t> order;
  std::vector<Eigen::Vector3d> positions;
};

MortonCopy inMortonOrder(const std::vector<Eigen::Vector3d>& points, int threads) {
  MortonCopy copy;
  copy.order = mortonOrder(points, threads);
  copy.positions.resize(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1 << 14),
                    [&](const auto& range) {
                      for (std::size_t s = range.begin(); s != range.end(); ++s)
                        copy.positions[s] = points[copy.order[s]];
                    });
  return copy;
}

// Per-slot labels back in the caller's order.
std::vector<std::uint8_t> inCallerOrder(const std::vector<std::uint8_t>& labels,
                                        const std::vector<std::uint32_t>& order) {
  std::vector<std::uint8_t> out(labels.size());
  for (std::size_t s = 0; s < labels.size(); ++s) out[order[s]] = labels[s];
  return out;
}

void checkFinite(const std::vector<Eigen::Vector3d>& points, const std::string& name) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      throw InputError(name + ": point " + std::to_string(i) +
                       " has a coordinate that is not "
                       "finite");
}

}  // namespace

CsgOperation parseCsgOperation(const std::string& name) {
  if (name == "union") return CsgOperation::Union;
  if (name == "intersection") return CsgOperation::Intersection;
  if (name == "difference") return CsgOperation::Difference;
  throw InputError("--op " + name + ": must be union, intersection or difference");
}

std::vector<std::uint8_t> classifyInside(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector3d>& surface,
                                         const CsgOptions& options) {
  checkOptions(options);
  checkFinite(points, options.nameA);
  checkFinite(surface, options.nameB);
  return inArena(options.threads, [&] {
    const MortonCopy p = inMortonOrder(points, options.threads);
    const MortonCopy q = inMortonOrder(surface, options.threads);
    const Neighbourhoods nbPoints = neighbourhoodsOf(p.positions, options);
    const Neighbourhoods nbSurface = neighbourhoodsOf(q.positions, options);
    const Surface s = buildSurface(q.positions, nbSurface, options.threads);
    ClassifyStats stats;
    reportProgress(options.progress, "classification", 0.0);
    const auto inside = classify(p.positions, nbPoints, s, options, stats);
    reportProgress(options.progress, "classification", 1.0);
    return inCallerOrder(inside, p.order);
  });
}

CsgResult csg(const PointCloud& a, const PointCloud& b, CsgOperation operation,
              const CsgOptions& options) {
  checkOptions(options);
  checkFinite(a.positions, options.nameA);
  checkFinite(b.positions, options.nameB);
  CsgResult result;
  inArena(options.threads, [&] {
    auto start = std::chrono::steady_clock::now();
    reportProgress(options.progress, "neighbourhoods", 0.0);
    // Everything below runs on Morton-ordered copies (see MortonCopy).
    const MortonCopy ma = inMortonOrder(a.positions, options.threads);
    const MortonCopy mb = inMortonOrder(b.positions, options.threads);
    const Neighbourhoods nbA = neighbourhoodsOf(ma.positions, options);
    const Neighbourhoods nbB = neighbourhoodsOf(mb.positions, options);
    reportProgress(options.progress, "neighbourhoods", 1.0);
    const std::vector<std::uint8_t> rimA = rimPoints(nbA, ma.positions);
    const std::vector<std::uint8_t> rimB = rimPoints(nbB, mb.positions);
    result.boundaryA = std::size_t(std::count(rimA.begin(), rimA.end(), std::uint8_t(1)));
    result.boundaryB = std::size_t(std::count(rimB.begin(), rimB.end(), std::uint8_t(1)));
    result.boundaryRunA = largestRun(nbA, rimA);
    result.boundaryRunB = largestRun(nbB, rimB);
    const std::string warnA =
        checkClosed(options.nameA, result.boundaryA, result.boundaryRunA, a.size(), options);
    const std::string warnB =
        checkClosed(options.nameB, result.boundaryB, result.boundaryRunB, b.size(), options);
    result.warning = warnA + (warnA.empty() || warnB.empty() ? "" : "; ") + warnB;
    result.secondsNeighbourhoods = secondsSince(start);

    start = std::chrono::steady_clock::now();
    reportProgress(options.progress, "fans", 0.0);
    // The two surfaces (and below the two classifications) are independent: run side by side,
    // their serial parts (the BVH's top levels, Kruskal's union-find, the breadth-first
    // walks) overlap.
    Surface surfaceA, surfaceB;
    tbb::parallel_invoke([&] { surfaceA = buildSurface(ma.positions, nbA, options.threads); },
                         [&] { surfaceB = buildSurface(mb.positions, nbB, options.threads); });
    result.trianglesA = surfaceA.triangles;
    result.trianglesB = surfaceB.triangles;
    reportProgress(options.progress, "fans", 1.0);
    result.secondsFans = secondsSince(start);

    start = std::chrono::steady_clock::now();
    ClassifyStats statsA, statsB;
    reportProgress(options.progress, "classification", 0.0);
    tbb::parallel_invoke(
        [&] {
          result.aInsideB =
              inCallerOrder(classify(ma.positions, nbA, surfaceB, options, statsA), ma.order);
        },
        [&] {
          result.bInsideA =
              inCallerOrder(classify(mb.positions, nbB, surfaceA, options, statsB), mb.order);
        });
    reportProgress(options.progress, "classification", 1.0);
    result.componentsA = statsA.components;
    result.componentsB = statsB.components;
    result.crossingsA = statsA.crossingEdges;
    result.crossingsB = statsB.crossingEdges;
    result.splitVotes = statsA.splitVotes + statsB.splitVotes;
    result.bandVotes = statsA.bandVotes + statsB.bandVotes;
    result.secondsClassification = secondsSince(start);
  });

  // Which side of the other solid each operation keeps.
  const bool keepAInside = operation == CsgOperation::Intersection;
  const bool keepBInside = operation != CsgOperation::Union;
  std::vector<bool> keepA(a.size()), keepB(b.size());
  for (std::size_t i = 0; i < a.size(); ++i) keepA[i] = (result.aInsideB[i] != 0) == keepAInside;
  for (std::size_t i = 0; i < b.size(); ++i) keepB[i] = (result.bInsideA[i] != 0) == keepBInside;
  result.keptA = std::size_t(std::count(keepA.begin(), keepA.end(), true));
  result.keptB = std::size_t(std::count(keepB.begin(), keepB.end(), true));
  result.cloud = mergeKept(a, keepA, b, keepB, operation == CsgOperation::Difference);
  return result;
}

}  // namespace pf::pointcloud
