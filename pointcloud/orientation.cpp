#include "pointcloud/orientation.h"

#include "pointcloud/indexed_heap.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace pf::pointcloud {

namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

bool ringHolds(const Neighbourhoods& nb, std::uint32_t owner, std::uint32_t member) {
  for (std::uint32_t q : nb.ring(owner))
    if (q == member) return true;
  return false;
}

// The edges j -> i for which i is in j's ring but j is not in i's: with the rings themselves
// they make the symmetric graph, at a fraction of the memory of a full adjacency list.
struct ReverseEdges {
  std::vector<std::uint64_t> offsets;
  std::vector<std::uint32_t> targets;
};

ReverseEdges reverseEdges(const Neighbourhoods& nb, int threads) {
  const std::size_t n = nb.size();
  // Which ring entries i -> j lack their reverse: the ring scans in parallel (they were 0.24 s
  // of the 10^6-point pipeline on one thread), then a cheap serial count and fill.
  std::vector<std::uint8_t> oneWay(nb.indices.size(), 0);
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 12), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i)
        for (std::uint64_t e = nb.offsets[i]; e < nb.offsets[i + 1]; ++e)
          oneWay[e] = ringHolds(nb, nb.indices[e], std::uint32_t(i)) ? 0 : 1;
    });
  });
  ReverseEdges rev;
  rev.offsets.assign(n + 1, 0);
  for (std::size_t e = 0; e < oneWay.size(); ++e)
    if (oneWay[e]) ++rev.offsets[nb.indices[e] + 1];
  std::partial_sum(rev.offsets.begin(), rev.offsets.end(), rev.offsets.begin());
  rev.targets.resize(rev.offsets[n]);
  std::vector<std::uint64_t> cursor(rev.offsets.begin(), rev.offsets.end() - 1);
  // Filled in index order, so each list is sorted and the tree does not depend on scheduling.
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint64_t e = nb.offsets[i]; e < nb.offsets[i + 1]; ++e)
      if (oneWay[e]) rev.targets[cursor[nb.indices[e]]++] = std::uint32_t(i);
  return rev;
}

std::uint32_t findRoot(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// Prim's order: least tentative edge weight first, ties by index, which keeps the tree
// independent of the insertion history.
struct LighterEdge {
  bool operator()(const HeapEntry<float>& a, const HeapEntry<float>& b) const {
    return a.key < b.key || (a.key == b.key && a.point < b.point);
  }
};

}  // namespace

std::size_t orientByMinimalSpanningTree(const std::vector<Eigen::Vector3d>& positions,
                                        const Neighbourhoods& nb,
                                        std::vector<Eigen::Vector3f>& normals, int threads) {
  const std::size_t n = nb.size();
  if (n == 0) return 0;
  const ReverseEdges rev = reverseEdges(nb, threads);

  // Components (union-find over the ring edges) and each one's seed: largest z, then smallest
  // index.
  std::vector<std::uint32_t> root(n);
  std::iota(root.begin(), root.end(), 0u);
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t j : nb.ring(i)) {
      const std::uint32_t a = findRoot(root, std::uint32_t(i)), b = findRoot(root, j);
      if (a != b) root[std::max(a, b)] = std::min(a, b);
    }
  std::vector<std::uint32_t> seedOf(n, kNone);  // per component root
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t r = findRoot(root, std::uint32_t(i));
    std::uint32_t& seed = seedOf[r];
    if (seed == kNone || positions[i].z() > positions[seed].z()) seed = std::uint32_t(i);
  }
  std::vector<std::uint32_t>().swap(root);

  std::vector<float> key(n, std::numeric_limits<float>::infinity());
  std::vector<std::uint32_t> parent(n, kNone);
  std::vector<std::uint8_t> done(n, 0);
  IndexedHeap<float, LighterEdge> heap(n);
  std::size_t components = 0;
  for (std::size_t r = 0; r < n; ++r) {
    const std::uint32_t seed = seedOf[r];
    if (seed == kNone) continue;
    ++components;
    if (normals[seed].z() < 0) normals[seed] = -normals[seed];
    key[seed] = 0;
    heap.set(seed, 0.0f);
    while (!heap.empty()) {
      const std::uint32_t u = heap.pop();
      done[u] = 1;
      if (parent[u] != kNone && normals[u].dot(normals[parent[u]]) < 0) normals[u] = -normals[u];
      const Eigen::Vector3f nu = normals[u];
      auto relax = [&](std::uint32_t v) {
        if (done[v]) return;
        const float w = 1.0f - std::abs(nu.dot(normals[v]));
        if (w < key[v]) {
          key[v] = w;
          parent[v] = u;
          heap.set(v, w);
        }
      };
      for (std::uint32_t v : nb.ring(u)) relax(v);
      for (std::uint64_t e = rev.offsets[u]; e < rev.offsets[u + 1]; ++e) relax(rev.targets[e]);
    }
  }
  return components;
}

void orientTowardsScanners(const PointCloud& cloud, std::vector<Eigen::Vector3f>& normals) {
  if (cloud.scanners.empty())
    throw InputError("orientation towards the scanner: the cloud has no scanner positions");
  const bool perScan = cloud.hasScanIds();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t scan = perScan ? cloud.scanIds[i] : 0;
    if (scan >= cloud.scanners.size())
      throw InputError("point " + std::to_string(i) + ": scan id " + std::to_string(scan) +
                       " has no scanner position (" + std::to_string(cloud.scanners.size()) +
                       " given)");
    const Eigen::Vector3d towards = cloud.scanners[scan] - cloud.positions[i];
    if (normals[i].cast<double>().dot(towards) < 0) normals[i] = -normals[i];
  }
}

void alignRingsWithNormals(Neighbourhoods& nb, const std::vector<Eigen::Vector3f>& normals,
                           int threads) {
  const std::size_t n = nb.size();
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        if (nb.planeNormals[i].dot(normals[i]) >= 0) continue;
        // Reversing [r0 .. rm-1] puts a boundary gap (rm-1 -> r0) at r0 -> rm-1, i.e. again
        // from the last entry to the first.
        std::reverse(nb.indices.begin() + std::ptrdiff_t(nb.offsets[i]),
                     nb.indices.begin() + std::ptrdiff_t(nb.offsets[i + 1]));
        nb.planeNormals[i] = -nb.planeNormals[i];
      }
    });
  });
}

}  // namespace pf::pointcloud
