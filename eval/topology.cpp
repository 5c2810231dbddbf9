#include "eval/topology.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

namespace pf::eval {

namespace {

using Vec = Eigen::Vector3d;

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }
  std::uint32_t find(std::uint32_t i) {
    while (parent_[i] != i) {
      parent_[i] = parent_[parent_[i]];
      i = parent_[i];
    }
    return i;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::uint32_t> parent_;
};

// Vertex ids after welding exactly coincident positions, in the order of first appearance.
std::vector<std::uint32_t> weld(const std::vector<Vec>& positions, std::size_t& count) {
  std::vector<std::uint32_t> order(positions.size());
  std::iota(order.begin(), order.end(), 0u);
  auto less = [&](std::uint32_t a, std::uint32_t b) {
    const Vec &p = positions[a], &q = positions[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    if (p.z() != q.z()) return p.z() < q.z();
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<std::uint32_t> representative(positions.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const bool same = i > 0 && positions[order[i]] == positions[order[i - 1]];
    representative[order[i]] = same ? representative[order[i - 1]] : order[i];
  }
  std::vector<std::uint32_t> id(positions.size(), UINT32_MAX);
  count = 0;
  for (std::size_t v = 0; v < positions.size(); ++v) {
    const std::uint32_t r = representative[v];
    if (id[r] == UINT32_MAX) id[r] = std::uint32_t(count++);
    id[v] = id[r];
  }
  return id;
}

// One directed use of an undirected edge by a face.
struct EdgeUse {
  std::uint64_t key;  // (smaller vertex << 32) | larger vertex
  std::uint32_t face;
  bool forward;  // the face runs from the smaller vertex to the larger one
};

// ---- Exact-enough intersection tests in double precision, with a tolerance `eps` in model
// units for "lies in the plane" (so that touching counts as touching, not as crossing noise).

// The interval where a triangle (projections p, signed plane distances d) meets the line of
// the two planes: the crossings of its edges and the vertices that lie on the other plane.
std::array<double, 2> lineInterval(const std::array<double, 3>& p, const std::array<double, 3>& d) {
  double lo = INFINITY, hi = -INFINITY;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    if (d[i] == 0.0) {
      lo = std::min(lo, p[i]);
      hi = std::max(hi, p[i]);
    }
    if ((d[i] < 0.0 && d[j] > 0.0) || (d[i] > 0.0 && d[j] < 0.0)) {
      const double t = p[i] + (p[j] - p[i]) * d[i] / (d[i] - d[j]);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
  }
  return {lo, hi};
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Closed 2D segments ab and cd meet.
bool segmentsMeet2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d) {
  const double d1 = cross2(b - a, c - a), d2 = cross2(b - a, d - a);
  const double d3 = cross2(d - c, a - c), d4 = cross2(d - c, b - c);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return true;
  auto onSegment = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                      const Eigen::Vector2d& r) {
    return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) &&
           std::min(p.y(), q.y()) <= r.y() && r.y() <= std::max(p.y(), q.y());
  };
  return (d1 == 0 && onSegment(a, b, c)) || (d2 == 0 && onSegment(a, b, d)) ||
         (d3 == 0 && onSegment(c, d, a)) || (d4 == 0 && onSegment(c, d, b));
}

bool insideTriangle2(const Eigen::Vector2d& p, const std::array<Eigen::Vector2d, 3>& t) {
  const double a = cross2(t[1] - t[0], p - t[0]), b = cross2(t[2] - t[1], p - t[1]),
               c = cross2(t[0] - t[2], p - t[2]);
  return (a >= 0 && b >= 0 && c >= 0) || (a <= 0 && b <= 0 && c <= 0);
}

// Drops the coordinate along the normal's largest component.
std::array<Eigen::Vector2d, 3> project(const std::array<Vec, 3>& t, const Vec& normal) {
  int axis = 0;
  normal.cwiseAbs().maxCoeff(&axis);
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  return {Eigen::Vector2d(t[0][u], t[0][v]), Eigen::Vector2d(t[1][u], t[1][v]),
          Eigen::Vector2d(t[2][u], t[2][v])};
}

bool coplanarTrianglesMeet(const std::array<Vec, 3>& a, const std::array<Vec, 3>& b,
                           const Vec& normal) {
  const auto p = project(a, normal), q = project(b, normal);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segmentsMeet2(p[i], p[(i + 1) % 3], q[j], q[(j + 1) % 3])) return true;
  return insideTriangle2(p[0], q) || insideTriangle2(q[0], p);
}

// Signed distances of `points` to the plane through t with unit normal n, snapped to 0 within eps.
std::array<double, 3> planeDistances(const std::array<Vec, 3>& points, const Vec& origin,
                                     const Vec& n, double eps) {
  std::array<double, 3> d;
  for (int i = 0; i < 3; ++i) {
    d[i] = n.dot(points[i] - origin);
    if (std::abs(d[i]) <= eps) d[i] = 0.0;
  }
  return d;
}

bool sameStrictSide(const std::array<double, 3>& d) {
  return (d[0] > 0 && d[1] > 0 && d[2] > 0) || (d[0] < 0 && d[1] < 0 && d[2] < 0);
}

// Moeller, A Fast Triangle-Triangle Intersection Test (1997): the planes separate, or the
// intervals where each triangle meets the planes' common line overlap.
bool trianglesMeet(const std::array<Vec, 3>& a, const std::array<Vec, 3>& b, double eps) {
  const Vec na = (a[1] - a[0]).cross(a[2] - a[0]).normalized();
  const Vec nb = (b[1] - b[0]).cross(b[2] - b[0]).normalized();
  const auto db = planeDistances(b, a[0], na, eps);
  if (sameStrictSide(db)) return false;
  const auto da = planeDistances(a, b[0], nb, eps);
  if (sameStrictSide(da)) return false;
  if (db[0] == 0 && db[1] == 0 && db[2] == 0) return coplanarTrianglesMeet(a, b, na);
  const Vec line = na.cross(nb);
  int axis = 0;
  line.cwiseAbs().maxCoeff(&axis);
  const auto ia = lineInterval({a[0][axis], a[1][axis], a[2][axis]}, da);
  const auto ib = lineInterval({b[0][axis], b[1][axis], b[2][axis]}, db);
  return ia[0] <= ib[1] && ib[0] <= ia[1];
}

// The closed segment pq meets triangle t (not coplanar with it).
bool segmentMeetsTriangle(const Vec& p, const Vec& q, const std::array<Vec, 3>& t, double eps) {
  const Vec n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
  double dp = n.dot(p - t[0]), dq = n.dot(q - t[0]);
  if (std::abs(dp) <= eps) dp = 0;
  if (std::abs(dq) <= eps) dq = 0;
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0)) return false;
  if (dp == 0 && dq == 0) {
    const auto s = project(t, n);
    const auto seg = project({p, q, q}, n);
    for (int j = 0; j < 3; ++j)
      if (segmentsMeet2(seg[0], seg[1], s[j], s[(j + 1) % 3])) return true;
    return insideTriangle2(seg[0], s);
  }
  const Vec x = p + (q - p) * (dp / (dp - dq));
  const auto s = project(t, n);
  const auto px = project({x, x, x}, n);
  return insideTriangle2(px[0], s);
}

// Faces that share vertices meet there by construction: they intersect only if they also meet
// elsewhere. `sa`, `sb` give the shared vertices first (count `shared`).
bool sharingTrianglesMeet(const std::array<Vec, 3>& a, const std::array<Vec, 3>& b, int shared,
                          double eps) {
  const Vec na = (a[1] - a[0]).cross(a[2] - a[0]);
  if (shared == 3) return true;  // the same face twice
  if (shared == 2) {
    // Faces on one edge a0 a1 meet beyond it only when they fold onto each other: coplanar,
    // with their third vertices on the same side of the edge.
    if (std::abs(na.normalized().dot(b[2] - a[0])) > eps) return false;
    const Vec e = a[1] - a[0];
    return e.cross(a[2] - a[0]).dot(e.cross(b[2] - a[0])) > 0.0;
  }
  // One shared vertex a0 = b0.
  const bool coplanar = std::abs(na.normalized().dot(b[1] - a[0])) <= eps &&
                        std::abs(na.normalized().dot(b[2] - a[0])) <= eps;
  if (coplanar) {
    // Two wedges at the shared vertex overlap in area when a ray of one lies strictly inside
    // the other, or they coincide.
    const auto p = project(a, na), q = project(b, na);
    const Eigen::Vector2d u0 = p[1] - p[0], u1 = p[2] - p[0], w0 = q[1] - q[0], w1 = q[2] - q[0];
    auto strictlyInside = [](const Eigen::Vector2d& r, const Eigen::Vector2d& e0,
                             const Eigen::Vector2d& e1) {
      const double s = cross2(e0, e1);
      return s != 0 && cross2(e0, r) * s > 0 && cross2(r, e1) * s > 0;
    };
    auto sameRay = [](const Eigen::Vector2d& r, const Eigen::Vector2d& s) {
      return cross2(r, s) == 0 && r.dot(s) > 0;
    };
    if (strictlyInside(w0, u0, u1) || strictlyInside(w1, u0, u1) || strictlyInside(u0, w0, w1) ||
        strictlyInside(u1, w0, w1))
      return true;
    return (sameRay(u0, w0) && sameRay(u1, w1)) || (sameRay(u0, w1) && sameRay(u1, w0));
  }
  // The planes' common line passes through the shared vertex; the faces overlap beyond it
  // exactly when the edge opposite the shared vertex of one face meets the other face.
  return segmentMeetsTriangle(b[1], b[2], a, eps) || segmentMeetsTriangle(a[1], a[2], b, eps);
}

constexpr int kCellBits = 21;  // per axis, packed into one 64-bit key

std::uint64_t cellKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  return (std::uint64_t(x) << (2 * kCellBits)) | (std::uint64_t(y) << kCellBits) | std::uint64_t(z);
}

std::size_t countSelfIntersections(const std::vector<Vec>& positions,
                                   const std::vector<std::array<std::uint32_t, 3>>& faces,
                                   const std::vector<std::array<std::uint32_t, 3>>& welded,
                                   const TopologyOptions& options) {
  const std::size_t nf = faces.size();
  if (nf < 2) return 0;
  std::vector<Eigen::AlignedBox3d> boxes(nf);
  Eigen::AlignedBox3d all;
  double extentSum = 0.0;
  for (std::size_t f = 0; f < nf; ++f) {
    for (std::uint32_t v : faces[f]) boxes[f].extend(positions[v]);
    all.extend(boxes[f]);
    extentSum += boxes[f].sizes().maxCoeff();
  }
  const double diagonal = all.sizes().norm();
  // Relative to the model's size: far below any feature, far above rounding.
  const double eps = 1e-12 * diagonal;
  // Cells about as large as a face: each face falls into a few cells, each cell holds a few.
  double cell = extentSum / double(nf);
  cell = std::max({cell, all.sizes().maxCoeff() / double((1 << kCellBits) - 2), 1e-300});
  auto cellOf = [&](const Vec& p) {
    Eigen::Matrix<std::int64_t, 3, 1> c;
    for (int i = 0; i < 3; ++i) {
      c[i] = std::clamp<std::int64_t>(std::int64_t(std::floor((p[i] - all.min()[i]) / cell)), 0,
                                      (std::int64_t(1) << kCellBits) - 1);
    }
    return c;
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> entries;
  entries.reserve(nf * 4);
  for (std::size_t f = 0; f < nf; ++f) {
    const auto lo = cellOf(boxes[f].min()), hi = cellOf(boxes[f].max());
    for (auto x = lo[0]; x <= hi[0]; ++x)
      for (auto y = lo[1]; y <= hi[1]; ++y)
        for (auto z = lo[2]; z <= hi[2]; ++z)
          entries.emplace_back(cellKey(x, y, z), std::uint32_t(f));
  }
  tbb::parallel_sort(entries.begin(), entries.end());
  std::vector<std::size_t> runs;
  for (std::size_t i = 0; i < entries.size(); ++i)
    if (i == 0 || entries[i].first != entries[i - 1].first) runs.push_back(i);
  runs.push_back(entries.size());

  // Faces of zero area (distinct but collinear vertices) have no plane to cut: left out.
  std::vector<char> flat(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Vec& p = positions[faces[f][0]];
    flat[f] = (positions[faces[f][1]] - p).cross(positions[faces[f][2]] - p).squaredNorm() == 0.0;
  }
  std::vector<std::atomic<unsigned char>> hit(nf);
  for (auto& h : hit) h.store(0, std::memory_order_relaxed);
  ProgressCounter counter(options.progress, "self-intersections", runs.size() - 1);
  auto tri = [&](std::uint32_t f) {
    return std::array<Vec, 3>{positions[faces[f][0]], positions[faces[f][1]],
                              positions[faces[f][2]]};
  };
  auto body = [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t r = range.begin(); r != range.end(); ++r) {
      const std::uint64_t key = entries[runs[r]].first;
      for (std::size_t i = runs[r]; i < runs[r + 1]; ++i) {
        const std::uint32_t f = entries[i].second;
        for (std::size_t j = i + 1; j < runs[r + 1]; ++j) {
          const std::uint32_t g = entries[j].second;
          if (flat[f] || flat[g] || !boxes[f].intersects(boxes[g])) continue;
          // Each pair once: in the first cell that both boxes' cell ranges share.
          const auto lo = cellOf(boxes[f].min().cwiseMax(boxes[g].min()));
          if (cellKey(lo[0], lo[1], lo[2]) != key) continue;
          if (hit[f].load(std::memory_order_relaxed) && hit[g].load(std::memory_order_relaxed))
            continue;
          // Put the shared vertices first, in the same order in both faces.
          std::array<int, 3> pf{}, pg{};
          int shared = 0;
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
              if (welded[f][a] == welded[g][b]) {
                pf[shared] = a;
                pg[shared] = b;
                ++shared;
              }
          for (int a = 0, k = shared; a < 3; ++a)
            if (std::find(pf.begin(), pf.begin() + shared, a) == pf.begin() + shared) pf[k++] = a;
          for (int b = 0, k = shared; b < 3; ++b)
            if (std::find(pg.begin(), pg.begin() + shared, b) == pg.begin() + shared) pg[k++] = b;
          const auto tf = tri(f), tg = tri(g);
          const std::array<Vec, 3> a{tf[pf[0]], tf[pf[1]], tf[pf[2]]};
          const std::array<Vec, 3> b{tg[pg[0]], tg[pg[1]], tg[pg[2]]};
          const bool meet =
              shared == 0 ? trianglesMeet(a, b, eps) : sharingTrianglesMeet(a, b, shared, eps);
          if (meet) {
            hit[f].store(1, std::memory_order_relaxed);
            hit[g].store(1, std::memory_order_relaxed);
          }
        }
      }
      counter.add(1);
    }
  };
  const tbb::blocked_range<std::size_t> range(0, runs.size() - 1, 64);
  if (options.threads > 0) {
    tbb::task_arena arena(options.threads);
    arena.execute([&] { tbb::parallel_for(range, body); });
  } else {
    tbb::parallel_for(range, body);
  }
  std::size_t count = 0;
  for (const auto& h : hit) count += h.load(std::memory_order_relaxed);
  return count;
}

}  // namespace

MeshTopology meshTopology(const pointcloud::TriangleMesh& mesh, const TopologyOptions& options) {
  const auto& positions = mesh.vertices.positions;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (std::uint32_t v : mesh.faces[f]) {
      if (v >= positions.size()) {
        throw InputError("topology: face " + std::to_string(f) + " uses vertex " +
                         std::to_string(v) + " of " + std::to_string(positions.size()));
      }
      if (!positions[v].allFinite()) {
        throw InputError("topology: vertex " + std::to_string(v) + " is not finite");
      }
    }
  }
  MeshTopology t;
  std::size_t weldedCount = 0;
  const std::vector<std::uint32_t> id = weld(positions, weldedCount);

  // Faces that remain, by original vertex (for geometry) and by welded vertex (for topology).
  std::vector<std::array<std::uint32_t, 3>> faces, welded;
  for (const auto& face : mesh.faces) {
    const std::array<std::uint32_t, 3> w{id[face[0]], id[face[1]], id[face[2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
      ++t.degenerateFaces;
      continue;
    }
    faces.push_back({face[0], face[1], face[2]});
    welded.push_back(w);
  }
  const std::size_t nf = welded.size();
  t.faces = nf;
  std::vector<char> used(weldedCount, 0);
  for (const auto& w : welded)
    for (std::uint32_t v : w) used[v] = 1;
  t.vertices = std::size_t(std::count(used.begin(), used.end(), 1));

  std::vector<EdgeUse> uses;
  uses.reserve(3 * nf);
  for (std::uint32_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = welded[f][k], b = welded[f][(k + 1) % 3];
      uses.push_back({(std::uint64_t(std::min(a, b)) << 32) | std::max(a, b), f, a < b});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });

  UnionFind faceSets(nf), boundarySets(weldedCount);
  std::vector<char> onBoundary(weldedCount, 0);
  // Manifold edges as (face, face, same direction) for the orientation walk.
  std::vector<std::array<std::uint32_t, 3>> adjacent;
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    const std::size_t n = j - i;
    ++t.edges;
    if (n == 1) {
      ++t.boundaryEdges;
      const auto a = std::uint32_t(uses[i].key >> 32), b = std::uint32_t(uses[i].key);
      boundarySets.unite(a, b);
      onBoundary[a] = onBoundary[b] = 1;
    } else {
      if (n == 2) {
        const bool same = uses[i].forward == uses[i + 1].forward;
        if (same) t.consistentlyOriented = false;
        adjacent.push_back({uses[i].face, uses[i + 1].face, same ? 1u : 0u});
      } else {
        ++t.nonmanifoldEdges;
      }
      for (std::size_t k = i + 1; k < j; ++k) faceSets.unite(uses[i].face, uses[k].face);
    }
    i = j;
  }
  for (std::uint32_t f = 0; f < nf; ++f) t.components += faceSets.find(f) == f;
  for (std::uint32_t v = 0; v < weldedCount; ++v)
    t.boundaryLoops += onBoundary[v] && boundarySets.find(v) == v;
  t.euler = (long long)t.vertices - (long long)t.edges + (long long)t.faces;

  // Orientability: walk the faces across manifold edges, flipping a face whenever it runs an
  // edge in the same direction as its neighbour; a face reached with both flips means none.
  {
    std::vector<std::uint32_t> offsets(nf + 1, 0);
    for (const auto& e : adjacent) {
      ++offsets[e[0] + 1];
      ++offsets[e[1] + 1];
    }
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> links(offsets.back());
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (const auto& e : adjacent) {
      links[fill[e[0]]++] = {e[1], e[2]};
      links[fill[e[1]]++] = {e[0], e[2]};
    }
    std::vector<signed char> flip(nf, -1);
    std::vector<std::uint32_t> stack;
    for (std::uint32_t start = 0; start < nf && t.orientable; ++start) {
      if (flip[start] >= 0) continue;
      flip[start] = 0;
      stack.push_back(start);
      while (!stack.empty() && t.orientable) {
        const std::uint32_t f = stack.back();
        stack.pop_back();
        for (std::uint32_t k = offsets[f]; k < offsets[f + 1]; ++k) {
          const auto [g, same] = links[k];
          const auto want = static_cast<signed char>(flip[f] ^ same);
          if (flip[g] < 0) {
            flip[g] = want;
            stack.push_back(g);
          } else if (flip[g] != want) {
            t.orientable = false;
            break;
          }
        }
      }
      stack.clear();
    }
  }

  // Non-manifold vertices: the faces around a vertex, joined through the edges at the vertex
  // they share, form more than one fan.
  {
    std::vector<std::uint32_t> offsets(weldedCount + 1, 0);
    for (const auto& w : welded)
      for (std::uint32_t v : w) ++offsets[v + 1];
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    std::vector<std::uint32_t> around(offsets.back()), fill(offsets.begin(), offsets.end() - 1);
    for (std::uint32_t f = 0; f < nf; ++f)
      for (std::uint32_t v : welded[f]) around[fill[v]++] = f;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> spokes;  // (other vertex, local face)
    std::vector<std::uint32_t> parent;
    for (std::uint32_t v = 0; v < weldedCount; ++v) {
      const std::uint32_t begin = offsets[v], d = offsets[v + 1] - begin;
      if (d < 2) continue;
      spokes.clear();
      for (std::uint32_t k = 0; k < d; ++k)
        for (std::uint32_t w : welded[around[begin + k]])
          if (w != v) spokes.emplace_back(w, k);
      std::sort(spokes.begin(), spokes.end());
      parent.resize(d);
      std::iota(parent.begin(), parent.end(), 0u);
      auto find = [&](std::uint32_t i) {
        while (parent[i] != i) i = parent[i] = parent[parent[i]];
        return i;
      };
      std::uint32_t groups = d;
      for (std::size_t k = 1; k < spokes.size(); ++k) {
        if (spokes[k].first != spokes[k - 1].first) continue;
        const std::uint32_t a = find(spokes[k].second), b = find(spokes[k - 1].second);
        if (a != b) {
          parent[std::max(a, b)] = std::min(a, b);
          --groups;
        }
      }
      t.nonmanifoldVertices += groups > 1;
    }
  }

  if (t.closed() && t.manifold() && t.orientable) {
    t.genus = (2 * (long long)t.components - t.euler) / 2;
  }
  if (options.selfIntersections) {
    t.selfIntersectingFaces = countSelfIntersections(positions, faces, welded, options);
    t.selfIntersectingShare = nf ? double(*t.selfIntersectingFaces) / double(nf) : 0.0;
  }
  return t;
}

}  // namespace pf::eval
