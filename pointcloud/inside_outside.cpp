#include "pointcloud/inside_outside.h"

#include "pointcloud/cell_grid.h"
#include "pointcloud/fans.h"
#include "pointcloud/indexed_heap.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_reduce.h>
#include <oneapi/tbb/parallel_sort.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <utility>

namespace pf::pointcloud {

namespace {

// Band points farther than this many mean fan spokes (about sample spacings) from the other
// surface's nearest point are labelled from votes of their own (see classifyInsideOutside).
constexpr double kVoteSpacings = 2.0;
// The tree walk's shell near the other surface: points with a surface point within this many
// mean fan spokes (see classifyAlongSection3Tree).
constexpr double kShellSpokes = 1.0;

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

// Number of separate crossings of origin + t dir, t in [0, tmax], with the surface: hits closer
// than its merge distance along the line count once.
int crossings(const FanSurface& s, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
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

// The ray vote: rays in several fixed random directions, majority of the parities.
struct RayVote {
  RayVote(const std::vector<Eigen::Vector3d>& p, const FanSurface& s,
          const InsideOutsideOptions& options)
      : points(p), surface(s), rays(options.rays) {
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> gauss;
    for (int r = 0; r < options.rays; ++r) {
      Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
      directions.push_back(d.normalized());
    }
  }
  // Rays are cast until the majority is decided (4 of 7 agreeing), which gives the majority of
  // all of them at about 4/7 of the cost where they agree.
  std::uint8_t operator()(std::uint32_t point, std::vector<double>& scratch) {
    const int needed = rays / 2 + 1;
    int odd = 0, even = 0;
    for (const auto& d : directions) {
      (crossings(surface, points[point], d, INFINITY, scratch) & 1 ? odd : even) += 1;
      if (odd >= needed || even >= needed) break;
    }
    if (odd != 0 && even != 0) splitVotes.fetch_add(1, std::memory_order_relaxed);
    return std::uint8_t(odd >= needed);
  }
  const std::vector<Eigen::Vector3d>& points;
  const FanSurface& surface;
  const int rays;
  std::vector<Eigen::Vector3d> directions;
  std::atomic<std::size_t> splitVotes{0};
};

// The ring graph made symmetric (i and j joined when either holds the other in its ring), as
// a flat adjacency list sorted by index: Section 3's graph for the tree walk.
struct SymmetricRings {
  std::vector<std::uint64_t> offsets;
  std::vector<std::uint32_t> targets;
};

SymmetricRings symmetricRings(const Neighbourhoods& nb) {
  const std::size_t n = nb.size();
  SymmetricRings g;
  g.offsets.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t j : nb.ring(i))
      if (j != i) ++g.offsets[i + 1], ++g.offsets[j + 1];
  std::partial_sum(g.offsets.begin(), g.offsets.end(), g.offsets.begin());
  g.targets.resize(g.offsets[n]);
  std::vector<std::uint64_t> fill(g.offsets.begin(), g.offsets.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t j : nb.ring(i))
      if (j != i) g.targets[fill[i]++] = j, g.targets[fill[j]++] = std::uint32_t(i);
  // Sorted and without the duplicates of edges held by both rings.
  std::vector<std::uint64_t> kept(n + 1, 0);
  std::uint64_t w = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto first = g.targets.begin() + std::ptrdiff_t(g.offsets[i]);
    const auto last = g.targets.begin() + std::ptrdiff_t(g.offsets[i + 1]);
    std::sort(first, last);
    for (auto it = first; it != last; ++it)
      if (it == first || *it != *(it - 1)) g.targets[w++] = *it;
    kept[i + 1] = w;
  }
  g.targets.resize(w);
  g.offsets = std::move(kept);
  return g;
}

constexpr std::uint32_t kNoPoint = UINT32_MAX;

// Prim's order: least tentative weight first, ties by index (as in pointcloud/orientation.cpp).
struct LighterEdge {
  bool operator()(const HeapEntry<float>& a, const HeapEntry<float>& b) const {
    return a.key < b.key || (a.key == b.key && a.point < b.point);
  }
};

}  // namespace

FanSurface buildFanSurface(const std::vector<Eigen::Vector3d>& positions, const Neighbourhoods& nb,
                           int threads) {
  FanSurface s;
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

InsideOutside classifyInsideOutside(const std::vector<Eigen::Vector3d>& points,
                                    const Neighbourhoods& nb, const FanSurface& surface,
                                    const InsideOutsideOptions& options) {
  InsideOutside result;
  const std::size_t n = points.size();
  std::vector<std::uint8_t>& inside = result.inside;
  inside.assign(n, 0);
  if (n == 0) return result;
  if (!surface.bvh || surface.bvh->empty()) return result;  // no surface: nothing is inside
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
  for (std::uint8_t f : flips) result.crossingEdges += f;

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
  const double grownEdge = (1 + 3 * TriangleBvh::kGrow) * surface.longestEdge;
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

  RayVote ray(points, surface, options);
  auto vote = [&](std::uint32_t point, std::vector<double>& scratch) {
    return ray(point, scratch);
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
    ++result.components;  // counted below with the voted pieces
  }
  for (std::uint32_t a : anchors) result.components += a != UINT32_MAX ? 1 : 0;
  result.bandVotes = clearGroups;
  result.splitVotes = ray.splitVotes.load();
  return result;
}

InsideOutside classifyAlongSection3Tree(const std::vector<Eigen::Vector3d>& points,
                                        const Neighbourhoods& nb, const FanSurface& surface,
                                        const InsideOutsideOptions& options) {
  InsideOutside result;
  const std::size_t n = points.size();
  std::vector<std::uint8_t>& inside = result.inside;
  inside.assign(n, 0);
  if (n == 0) return result;
  if (!surface.bvh || surface.bvh->empty()) return result;  // no surface: nothing is inside
  const SymmetricRings graph = symmetricRings(nb);

  // The surface's box, grown by the reach of its grown triangles: no triangle lies outside it.
  Eigen::Vector3d lo = surface.vertices->front(), hi = lo;
  for (const Eigen::Vector3d& v : *surface.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const double reach = (1 + 3 * TriangleBvh::kGrow) * surface.longestEdge;
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  lo.array() -= reach;
  hi.array() += reach;

  // Connected components of the ring graph, each seeded at its point farthest from the centre
  // of the surface's box (ties: the smaller index), the point most likely outside.
  std::vector<std::uint32_t> seeds;
  {
    std::vector<std::uint8_t> seen(n, 0);
    std::vector<std::uint32_t> queue;
    for (std::uint32_t start = 0; start < n; ++start) {
      if (seen[start]) continue;
      seen[start] = 1;
      queue.assign(1, start);
      std::uint32_t best = start;
      double bestD = (points[start] - centre).squaredNorm();
      for (std::size_t h = 0; h < queue.size(); ++h) {
        const std::uint32_t p = queue[h];
        const double d = (points[p] - centre).squaredNorm();
        if (d > bestD || (d == bestD && p < best)) best = p, bestD = d;
        for (std::uint64_t e = graph.offsets[p]; e < graph.offsets[p + 1]; ++e)
          if (!seen[graph.targets[e]])
            seen[graph.targets[e]] = 1, queue.push_back(graph.targets[e]);
      }
      seeds.push_back(best);
    }
  }
  result.components = seeds.size();

  // Section 3's tree: Prim's algorithm over the ring graph with Hoppe's weight 1 - |n_i . n_j|
  // (the plane normals need no orientation for it), as orientByMinimalSpanningTree grows it
  // (pointcloud/orientation.h), but from the seeds above; with ties broken by index the minimal
  // spanning tree is the same whatever the root. `order` lists every point after its parent.
  std::vector<std::uint32_t> parent(n, kNoPoint), order;
  order.reserve(n);
  {
    std::vector<float> key(n, std::numeric_limits<float>::infinity());
    std::vector<std::uint8_t> done(n, 0);
    IndexedHeap<float, LighterEdge> heap(n);
    for (const std::uint32_t seed : seeds) {
      key[seed] = 0;
      heap.set(seed, 0.0f);
      while (!heap.empty()) {
        const std::uint32_t u = heap.pop();
        done[u] = 1;
        order.push_back(u);
        const Eigen::Vector3f nu = nb.planeNormals[u];
        for (std::uint64_t e = graph.offsets[u]; e < graph.offsets[u + 1]; ++e) {
          const std::uint32_t v = graph.targets[e];
          if (done[v]) continue;
          const float w = 1.0f - std::abs(nu.dot(nb.planeNormals[v]));
          if (w < key[v]) key[v] = w, parent[v] = u, heap.set(v, w);
        }
      }
    }
  }

  // Robustness (unless options.everyEdge). The fans of neighbouring points overlap: near the
  // surface they are a few copies of it, a sag apart (the chords of each ring). A tree point
  // that lies between two copies sees one crossing on the way in and one more on the way on,
  // where the surface is crossed once, and every point below it in the tree is flipped: on a
  // near-uniform torus sampled at 40,000 points, 10 edges of a sphere's tree that met the fans
  // had an end within 1e-4 of the torus (its fans' sag: 1.2e-4), and 4,769 points of the
  // sphere as far as 19 spacings from it came out wrong (bench/csg). So a passage through the
  // shell near the surface is counted once: a point clear of the shell (no surface point
  // within kShellSpokes mean spokes) takes the side of its last clear ancestor, flipped by the
  // parity of the separate crossings (hits merged within the merge distance) of the segment
  // between them. Parity, not the paper's "any hit": a passage is longer than an edge and may
  // go through a thin part (the torus's tube: 214 points wrong, up to 112 spacings away, when
  // any hit flipped). Points in the shell follow their parents edge by edge, as in the paper,
  // and errors there stay in the shell. Why one spoke: with two, shell points came out wrong
  // up to 2.4 spacings from the other surface (random spheres), beyond the band of the tests.
  // What this does not cure: a passage through a hole of the fans (a gap of a random sample)
  // misses its crossing and flips the subtree beyond (the bunny with a sphere in bench/csg: 41
  // points, up to 20 spacings away). Tried and dropped: a shell of 1.5 spokes (1,057 points
  // wrong on random spheres of 200,000 points), and each passage decided by the majority of
  // the segments from and to the clear ring neighbours of its ends (52 wrong on random spheres
  // of 50,000, where one segment had none). The ray classifier has no such failure.
  std::vector<std::uint8_t> clear(n, 1);
  const double clearance = kShellSpokes * surface.mergeDistance;
  if (!options.everyEdge && clearance > 0 && std::isfinite(clearance)) {
    const CellGrid grid(*surface.vertices, clearance, /*markNear=*/false);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i)
        clear[i] = !grid.anyWithin(points[i], clearance);
    });
  }
  // The last clear ancestor of each point (itself when clear; kNoPoint above a seed in the
  // shell), and the one a clear point is joined to across the shell.
  std::vector<std::uint32_t> lastClear(n, kNoPoint), from(n, kNoPoint);
  for (const std::uint32_t q : order) {
    const std::uint32_t p = parent[q];
    if (p != kNoPoint) from[q] = clear[q] ? lastClear[p] : p;
    if (from[q] == kNoPoint) from[q] = p;  // no clear ancestor: edge by edge
    lastClear[q] = clear[q] ? q : (p == kNoPoint ? kNoPoint : lastClear[p]);
  }
  // Every tree edge (or passage) from -> q against the surface, in parallel. Section 6.3 flips
  // where the edge meets the neighbourhoods of the other cloud at all: it assumes an edge
  // crosses the surface at most once, since overlapping fans cannot tell a second crossing
  // from a copy of the first. A passage across the shell may be longer and cross twice
  // (through a thin part): its separate crossings count by parity. Tree edges meeting the
  // surface at separate places are counted (multipleCrossingEdges) to show how often the
  // paper's assumption is tested.
  std::vector<std::uint8_t> flip(n, 0);
  std::atomic<std::size_t> multiple{0}, passages{0};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
    std::vector<double> scratch;
    std::size_t many = 0, across = 0;
    for (std::size_t q = range.begin(); q != range.end(); ++q) {
      if (from[q] == kNoPoint) continue;
      const Eigen::Vector3d& p = points[from[q]];
      const int c = crossings(surface, p, points[q] - p, 1.0, scratch);
      if (from[q] == parent[q]) {
        flip[q] = c > 0 ? 1 : 0;
        many += c > 1 ? 1 : 0;
      } else {
        flip[q] = std::uint8_t(c & 1);
        ++across;
      }
    }
    multiple.fetch_add(many, std::memory_order_relaxed);
    passages.fetch_add(across, std::memory_order_relaxed);
  });
  for (std::uint8_t f : flip) result.crossingEdges += f;
  result.multipleCrossingEdges = multiple.load();
  result.bandVotes = 0;
  result.passages = passages.load();

  // The seeds: outside the surface's box a point is outside; otherwise a ray vote decides.
  RayVote ray(points, surface, options);
  std::vector<double> scratch;
  for (const std::uint32_t seed : seeds) {
    const bool outOfBox =
        (points[seed].array() < lo.array()).any() || (points[seed].array() > hi.array()).any();
    inside[seed] = outOfBox ? 0 : ray(seed, scratch);
    result.seedVotes += outOfBox ? 0 : 1;
  }
  // The walk: each point takes the side of the point it was tested from, flipped where their
  // edge (or passage) met the surface.
  for (const std::uint32_t q : order)
    if (from[q] != kNoPoint) inside[q] = inside[from[q]] ^ flip[q];
  result.splitVotes = ray.splitVotes.load();
  return result;
}

}  // namespace pf::pointcloud
