#include "baselines/mesh_repair.h"

#include "pointcloud/knn.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <queue>
#include <unordered_map>
#include <utility>
#include <vector>

namespace pf::baselines {

using pointcloud::PointCloud;
using pointcloud::Triangle;
using pointcloud::TriangleMesh;

namespace {

// A face whose doubled area is below this fraction of its longest edge squared is degenerate
// (three nearly collinear points, as greedy projection makes on a grid): its orientation means
// nothing, so it is dropped.
constexpr double kDegenerateFace = 1e-12;

Eigen::Vector3d areaNormal(const TriangleMesh& mesh, const Triangle& f) {
  const auto& p = mesh.vertices.positions;
  return 0.5 * (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
}

}  // namespace

void cleanMesh(TriangleMesh& mesh, double tolerance) {
  auto& positions = mesh.vertices.positions;
  std::vector<std::uint32_t> representative(positions.size());
  if (tolerance > 0) {
    // Hash grid with cells of the tolerance: a vertex's partner lies in one of the 27 cells.
    struct KeyHash {
      std::size_t operator()(const std::array<std::int64_t, 3>& k) const {
        return std::size_t(k[0] * 73856093) ^ std::size_t(k[1] * 19349663) ^
               std::size_t(k[2] * 83492791);
      }
    };
    std::unordered_map<std::array<std::int64_t, 3>, std::vector<std::uint32_t>, KeyHash> grid;
    grid.reserve(positions.size());
    const double squared = tolerance * tolerance;
    for (std::uint32_t i = 0; i < positions.size(); ++i) {
      const std::array<std::int64_t, 3> key{std::int64_t(std::floor(positions[i].x() / tolerance)),
                                            std::int64_t(std::floor(positions[i].y() / tolerance)),
                                            std::int64_t(std::floor(positions[i].z() / tolerance))};
      std::uint32_t found = i;
      for (int dx = -1; dx <= 1 && found == i; ++dx) {
        for (int dy = -1; dy <= 1 && found == i; ++dy) {
          for (int dz = -1; dz <= 1 && found == i; ++dz) {
            const auto it = grid.find({key[0] + dx, key[1] + dy, key[2] + dz});
            if (it == grid.end()) continue;
            for (std::uint32_t j : it->second) {
              if ((positions[j] - positions[i]).squaredNorm() <= squared) {
                found = j;
                break;
              }
            }
          }
        }
      }
      representative[i] = found;
      if (found == i) grid[key].push_back(i);
    }
  } else {
    std::iota(representative.begin(), representative.end(), 0u);
  }

  std::vector<Triangle> faces;
  faces.reserve(mesh.faces.size());
  std::vector<std::array<std::uint32_t, 3>> seen;
  seen.reserve(mesh.faces.size());
  for (const Triangle& f : mesh.faces) {
    if (f[0] >= positions.size() || f[1] >= positions.size() || f[2] >= positions.size()) continue;
    const Triangle t{representative[f[0]], representative[f[1]], representative[f[2]]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    const Eigen::Vector3d e0 = positions[t[1]] - positions[t[0]],
                          e1 = positions[t[2]] - positions[t[0]];
    const double longest = std::max({e0.squaredNorm(), e1.squaredNorm(), (e1 - e0).squaredNorm()});
    if (e0.cross(e1).norm() <= kDegenerateFace * longest) continue;
    faces.push_back(t);
  }
  // Faces on the same three vertices (either orientation): keep the first.
  std::vector<std::size_t> order(faces.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto key = [&](std::size_t i) {
    std::array<std::uint32_t, 3> k{faces[i][0], faces[i][1], faces[i][2]};
    std::sort(k.begin(), k.end());
    return k;
  };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto ka = key(a), kb = key(b);
    return ka != kb ? ka < kb : a < b;
  });
  std::vector<bool> keepFace(faces.size(), true);
  for (std::size_t i = 1; i < order.size(); ++i) {
    if (key(order[i]) == key(order[i - 1])) keepFace[order[i]] = false;
  }

  std::vector<bool> used(positions.size(), false);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (!keepFace[i]) continue;
    for (std::uint32_t v : faces[i]) used[v] = true;
  }
  std::vector<std::uint32_t> newIndex(positions.size(), 0);
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < positions.size(); ++v) {
    if (used[v]) newIndex[v] = next++;
  }
  mesh.vertices = pointcloud::selectPoints(mesh.vertices, used);
  mesh.faces.clear();
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (!keepFace[i]) continue;
    mesh.faces.push_back({newIndex[faces[i][0]], newIndex[faces[i][1]], newIndex[faces[i][2]]});
  }
}

void canonicalOrder(TriangleMesh& mesh) {
  const auto& p = mesh.vertices.positions;
  std::vector<std::uint32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (p[a].x() != p[b].x()) return p[a].x() < p[b].x();
    if (p[a].y() != p[b].y()) return p[a].y() < p[b].y();
    if (p[a].z() != p[b].z()) return p[a].z() < p[b].z();
    return a < b;
  });
  std::vector<std::uint32_t> newIndex(p.size());
  for (std::uint32_t i = 0; i < order.size(); ++i) newIndex[order[i]] = i;
  PointCloud sorted;
  sorted.positions.reserve(p.size());
  for (std::uint32_t i : order) sorted.positions.push_back(p[i]);
  // The method's vertices carry positions only (attributes would need the same permutation).
  mesh.vertices = std::move(sorted);
  for (Triangle& f : mesh.faces) {
    for (auto& v : f) v = newIndex[v];
  }
  for (Triangle& f : mesh.faces) {
    const int first = int(std::min_element(f.begin(), f.end()) - f.begin());
    std::rotate(f.begin(), f.begin() + first, f.end());
  }
  std::sort(mesh.faces.begin(), mesh.faces.end());
}

void orientByNormals(TriangleMesh& mesh, const PointCloud& reference) {
  const pointcloud::KnnIndex tree(reference.positions);
  std::vector<Eigen::Vector3d> normalOf(mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    normalOf[v] =
        reference.normals[tree.nearest(mesh.vertices.positions[v], 1).front().index].cast<double>();
  }
  for (Triangle& f : mesh.faces) {
    const Eigen::Vector3d n = normalOf[f[0]] + normalOf[f[1]] + normalOf[f[2]];
    if (areaNormal(mesh, f).dot(n) < 0) std::swap(f[1], f[2]);
  }
}

std::size_t keepLargestComponent(TriangleMesh& mesh) {
  std::vector<std::uint32_t> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Triangle& f : mesh.faces) {
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  std::unordered_map<std::uint32_t, std::size_t> count;
  for (const Triangle& f : mesh.faces) ++count[find(f[0])];
  std::uint32_t best = 0;
  std::size_t bestCount = 0;
  for (const auto& [root, n] : count) {
    if (n > bestCount || (n == bestCount && root < best)) {
      best = root;
      bestCount = n;
    }
  }
  const std::size_t pieces = count.size();
  std::vector<Triangle> kept;
  kept.reserve(bestCount);
  for (const Triangle& f : mesh.faces) {
    if (find(f[0]) == best) kept.push_back(f);
  }
  mesh.faces = std::move(kept);
  cleanMesh(mesh, 0);
  return pieces;
}

void orientOutward(TriangleMesh& mesh, const PointCloud* reference) {
  const std::size_t nf = mesh.faces.size();
  struct HalfEdge {
    std::uint32_t a, b;  // a < b
    std::uint32_t face;
    bool forward;  // the face runs a -> b
  };
  std::vector<HalfEdge> edges;
  edges.reserve(3 * nf);
  for (std::uint32_t f = 0; f < nf; ++f) {
    for (int j = 0; j < 3; ++j) {
      const std::uint32_t u = mesh.faces[f][j], v = mesh.faces[f][(j + 1) % 3];
      edges.push_back({std::min(u, v), std::max(u, v), f, u < v});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
  });
  // Neighbours across manifold edges: (other face, whether the pair already agrees).
  std::vector<std::vector<std::pair<std::uint32_t, bool>>> adjacent(nf);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
    if (j - i == 2) {
      const bool agree = edges[i].forward != edges[i + 1].forward;
      adjacent[edges[i].face].push_back({edges[i + 1].face, agree});
      adjacent[edges[i + 1].face].push_back({edges[i].face, agree});
    }
    i = j;
  }

  std::unique_ptr<pointcloud::KnnIndex> tree;
  if (reference && reference->hasNormals())
    tree = std::make_unique<pointcloud::KnnIndex>(reference->positions);

  std::vector<int> flip(nf, -1);  // -1 unvisited, else 0/1 relative to the piece's seed
  std::vector<std::uint32_t> piece;
  for (std::uint32_t seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    piece.clear();
    flip[seed] = 0;
    std::queue<std::uint32_t> queue;
    queue.push(seed);
    while (!queue.empty()) {
      const std::uint32_t f = queue.front();
      queue.pop();
      piece.push_back(f);
      for (const auto& [g, agree] : adjacent[f]) {
        if (flip[g] >= 0) continue;  // a non-orientable piece keeps its first choice
        flip[g] = agree ? flip[f] : 1 - flip[f];
        queue.push(g);
      }
    }
    for (std::uint32_t f : piece) {
      if (flip[f]) std::swap(mesh.faces[f][1], mesh.faces[f][2]);
    }
    double vote = 0;
    if (tree) {
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        const auto& p = mesh.vertices.positions;
        const Eigen::Vector3d centroid = (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
        const auto nearest = tree->nearest(centroid, 1);
        vote += areaNormal(mesh, t).dot(reference->normals[nearest.front().index].cast<double>());
      }
    } else {
      Eigen::Vector3d center = Eigen::Vector3d::Zero();
      double area = 0;
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        const auto& p = mesh.vertices.positions;
        const double a = areaNormal(mesh, t).norm();
        center += a * (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
        area += a;
      }
      if (area > 0) center /= area;
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        vote += areaNormal(mesh, t).dot(mesh.vertices.positions[t[0]] - center);
      }
    }
    if (vote < 0) {
      for (std::uint32_t f : piece) std::swap(mesh.faces[f][1], mesh.faces[f][2]);
    }
  }
}

}  // namespace pf::baselines
