#include "pointcloud/tile_pipeline.h"

#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/morton.h"
#include "pointcloud/neighbourhood_where.h"
#include "pointcloud/orientation.h"
#include "pointcloud/progress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace pf::pointcloud {

namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Distance from p (inside the box) to the nearest face of the box with space beyond it;
// infinite where the box is unbounded on every side.
double distanceToOutside(const Eigen::Vector3d& p, const TileBox& box) {
  double d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::isfinite(box.lo[a])) d = std::min(d, p[a] - box.lo[a]);
    if (std::isfinite(box.hi[a])) d = std::min(d, box.hi[a] - p[a]);
  }
  return d;
}

// Euclidean distance from p to the box (0 inside it).
double distanceToBox(const Eigen::Vector3d& p, const TileBox& box) {
  double s = 0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max({0.0, box.lo[a] - p[a], p[a] - box.hi[a]});
    s += d * d;
  }
  return std::sqrt(s);
}

// Connected pieces of the symmetric ring graph: a label per point, 0 .. pieces - 1 in the
// order of each piece's smallest index.
std::vector<std::int32_t> pieceLabels(const Neighbourhoods& nbh) {
  const std::size_t n = nbh.size();
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t j : nbh.ring(i)) {
      const std::uint32_t a = find(std::uint32_t(i)), b = find(j);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<std::int32_t> label(n, -1);
  std::int32_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t root = find(std::uint32_t(i));
    if (label[root] < 0) label[root] = next++;
    label[i] = label[root];
  }
  return label;
}

}  // namespace

TileFanResult computeTileFans(const std::vector<Eigen::Vector3d>& positions,
                              const std::vector<std::uint8_t>& own, const TileFanOptions& options) {
  validate(options.neighbourhood);
  const std::size_t n = positions.size();
  if (own.size() != n)
    throw InputError("tile own mask: " + std::to_string(own.size()) + " entries for " +
                     std::to_string(n) + " points");
  requireFinitePositions(positions);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      if (positions[i][a] < options.extended.lo[a] || positions[i][a] > options.extended.hi[a])
        throw InputError("tile positions: point " + std::to_string(i) +
                         " lies outside the tile's extended box");
  const int threads = options.neighbourhood.threads;
  TileFanResult result;
  result.normals.assign(n, Eigen::Vector3f::UnitZ());
  result.exact.assign(n, 0);
  result.computed.assign(n, 0);
  result.boundary.assign(n, 1);
  result.labels.assign(n, -1);
  if (n == 0) return result;

  // Everything runs in Morton order, as computeFans does: the rings, the tree and the fans
  // walk neighbours, which in the tile's order (by global index) lie anywhere in memory.
  auto start = std::chrono::steady_clock::now();
  const std::vector<std::uint32_t> order = mortonOrder(positions, threads);
  std::vector<Eigen::Vector3d> sorted(n);
  for (std::size_t s = 0; s < n; ++s) sorted[s] = positions[order[s]];
  result.secondsSort = secondsSince(start);

  start = std::chrono::steady_clock::now();
  // A point's ring holds only its candidates, so only the own points and the points whose
  // candidate ball reaches the own cell can have an own point in their rings, and only their
  // rings make triangles with an own corner. The rest of the halo is there to be found as
  // candidates: searched, for their k'-th distance (is the halo wide enough?), not ringed.
  // Normals alone need no halo ring but those that can be compared with their owners' (the
  // exact ones): an inexact halo ring would only be thrown away.
  auto wanted = [&](std::uint32_t s, double kth) {
    if (own[order[s]] != 0) return true;
    if (kth < distanceToBox(sorted[s], options.own)) return false;
    return options.fans || kth < distanceToOutside(sorted[s], options.extended);
  };
  std::vector<double> kth;
  Neighbourhoods nbh;
  {
    const KnnIndex index(sorted, threads);
    nbh = computeNeighbourhoodsWhere(index, sorted, options.neighbourhood, wanted, kth);
  }
  std::vector<std::uint8_t> computed(n), exact(n);
  for (std::size_t s = 0; s < n; ++s) {
    computed[s] = wanted(std::uint32_t(s), kth[s]) ? 1 : 0;
    const double outside = distanceToOutside(sorted[s], options.extended);
    exact[s] = (std::isinf(outside) || kth[s] < outside) ? 1 : 0;
    const bool isOwn = own[order[s]] != 0;
    if (!exact[s] && (isOwn || (options.fans && computed[s]))) ++result.haloFailures;
  }
  result.secondsNeighbourhoods = secondsSince(start);

  start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3f> normals = nbh.planeNormals;
  // The spanning tree over the computed points only, with the edges to the others left out:
  // those have no plane, and a path through one would carry an arbitrary sign.
  std::vector<std::uint32_t> sub(n, kNone);
  std::vector<std::uint32_t> members;
  for (std::size_t s = 0; s < n; ++s)
    if (computed[s]) {
      sub[s] = std::uint32_t(members.size());
      members.push_back(std::uint32_t(s));
    }
  const std::size_t m = members.size();
  Neighbourhoods graph;
  graph.offsets.assign(m + 1, 0);
  graph.boundary.resize(m);
  graph.planeNormals.resize(m);
  graph.indices.reserve(nbh.indices.size());
  std::vector<Eigen::Vector3d> subPositions(m);
  std::vector<Eigen::Vector3f> subNormals(m);
  for (std::size_t c = 0; c < m; ++c) {
    const std::uint32_t s = members[c];
    for (std::uint32_t q : nbh.ring(s))
      if (sub[q] != kNone) graph.indices.push_back(sub[q]);
    graph.offsets[c + 1] = graph.indices.size();
    graph.boundary[c] = nbh.boundary[s];
    graph.planeNormals[c] = nbh.planeNormals[s];
    subPositions[c] = sorted[s];
    subNormals[c] = normals[s];
  }
  result.components = orientByMinimalSpanningTree(subPositions, graph, subNormals, threads);
  const std::vector<std::int32_t> pieces = pieceLabels(graph);
  for (std::size_t c = 0; c < m; ++c) normals[members[c]] = subNormals[c];
  alignRingsWithNormals(nbh, normals, threads);
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t i = order[s];
    result.normals[i] = normals[s];
    result.exact[i] = exact[s];
    result.computed[i] = computed[s];
    result.boundary[i] = nbh.boundary[s];
    result.labels[i] = sub[s] == kNone ? -1 : pieces[sub[s]];
  }
  result.secondsOrientation = secondsSince(start);

  if (!options.fans) return result;
  start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3f>().swap(nbh.planeNormals);
  const FanTriangles fans = fanTriangles(nbh, threads);
  // The tile owning a triangle's smallest global corner emits it; every other tile drops it.
  for (const Triangle& t : fans.triangles) {
    const Triangle local{order[t[0]], order[t[1]], order[t[2]]};
    if (own[std::min({local[0], local[1], local[2]})]) result.triangles.push_back(local);
  }
  // Copies counted per producing point, for the own points only, so that the tiles' counts add
  // up to the whole cloud's.
  for (std::size_t s = 0; s < n; ++s) {
    if (!own[order[s]]) continue;
    const std::size_t ring = nbh.ring(s).size();
    if (ring < 2) continue;  // the count fanTriangles makes per point
    result.trianglesBeforeDedup += (!nbh.isBoundary(s) && ring >= 3) ? ring : ring - 1;
  }
  result.secondsFans = secondsSince(start);
  return result;
}

}  // namespace pf::pointcloud
