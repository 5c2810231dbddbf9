// Per-tile entry points of the distributed driver (python/pointfan/distributed.py).
//
// A tile is the points of one cell of the tiling ("own") plus every point within the halo
// around it, sorted by global index, so that the kNN tie rule (smaller index first) and
// therefore every neighbourhood ring is the same as on one machine wherever the tile holds the
// whole neighbourhood. Each entry point computes on all tile points, returns results for the
// caller to keep for its own points only, and verifies that the halo was wide enough:
//
//   * a point is *exact* when the ball through its k'-th nearest tile point (k' = candidates
//     of the angle criterion) lies strictly inside the tile's extended box (own box + halo):
//     every point of the cloud in that ball is then in the tile, so its candidates, plane,
//     normal and ring are the single-machine ones;
//   * normals need every own point exact; fans need that too and that no inexact point could
//     have an own point among its candidates (its candidate ball does not reach the own box),
//     so that every triangle with an own corner is produced exactly as on one machine;
//   * smoothing (S Jacobi steps) needs every point within S - 1 ring hops of an own point
//     exact; reduction needs the own points' k-nearest balls inside the extended box.
//
// `halo_failures` counts the points that break the rule; the driver widens the halo and runs
// the tile again when it is not 0.

#include "common.h"

#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/normals.h"
#include "pointcloud/orientation.h"
#include "pointcloud/reduction.h"
#include "pointcloud/smoothing.h"

#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

namespace pf::python {

namespace {

using namespace pointcloud;
using Box = std::array<double, 3>;

/// tile_reduce runs the deletion to this share of keep * (tile points), below the own target
/// (own points are about the same share of the tile's points as kept ones, and the halo border
/// keeps a few more), then takes back the own points deleted last: the result is exactly
/// round(keep * own) own points unless the border kept more than 1 / 0.8 of its share.
constexpr double kReduceOvershoot = 0.8;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The points and boxes of one tile, checked.
struct Tile {
  PointCloud cloud;
  std::vector<bool> own;
  Box extLo{}, extHi{}, ownLo{}, ownHi{};
  std::size_t ownCount = 0;
};

Tile makeTile(const py::object& positions, const py::object& own, const Box& extLo,
              const Box& extHi, const Box& ownLo, const Box& ownHi) {
  Tile t;
  t.cloud.positions = rowsFromNumpy<double>(positions, "tile positions");
  t.own = maskFromPython(own, t.cloud.size(), "tile own mask");
  if (t.own.empty()) t.own.assign(t.cloud.size(), true);
  t.extLo = extLo;
  t.extHi = extHi;
  t.ownLo = ownLo;
  t.ownHi = ownHi;
  t.ownCount = std::size_t(std::count(t.own.begin(), t.own.end(), true));
  for (std::size_t i = 0; i < t.cloud.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      const double v = t.cloud.positions[i][a];
      if (!std::isfinite(v))
        throw InputError("tile positions: point " + std::to_string(i) +
                         ": coordinate is not finite");
      if (v < extLo[a] || v > extHi[a])
        throw InputError("tile positions: point " + std::to_string(i) +
                         " lies outside the tile's extended box");
    }
  return t;
}

/// Distance from p (inside the extended box) to the nearest face of the box that has space
/// beyond it; infinite where the box is unbounded on every side.
double distanceToOutside(const Eigen::Vector3d& p, const Tile& t) {
  double d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::isfinite(t.extLo[a])) d = std::min(d, p[a] - t.extLo[a]);
    if (std::isfinite(t.extHi[a])) d = std::min(d, t.extHi[a] - p[a]);
  }
  return d;
}

/// Euclidean distance from p to the own box (0 inside it).
double distanceToOwnBox(const Eigen::Vector3d& p, const Tile& t) {
  double s = 0;
  for (int a = 0; a < 3; ++a) {
    const double below = t.ownLo[a] - p[a], above = p[a] - t.ownHi[a];
    const double d = std::max({0.0, below, above});
    s += d * d;
  }
  return std::sqrt(s);
}

/// Which tile points are exact (the ball through the k-th nearest other tile point lies strictly
/// inside the extended box), and per point a radius: the k-th distance itself for the points
/// that are not exact (infinite when the tile has fewer than k others), an upper bound on it for
/// the exact ones.
struct Verification {
  std::vector<std::uint8_t> exact;
  std::vector<double> radius;
};

/// Most points of a tile lie deep inside it, where exactness needs no search: on a grid of cell
/// h, the 27 cells around a point's cell lie within 2 sqrt(3) h of it, so when they hold k + 1
/// points (itself and k others) its k-th distance is at most that, and it is exact when that is
/// less than its distance to the outside. Only the points this leaves undecided (near the
/// outside, or in sparse parts) are queried in a kd-tree. On a 10^6-point terrain tile that is
/// a few per cent of the points, and the verification fell from 3.3 s (a kNN query for every
/// point, bench/python/bench_distributed.py) to a fraction of that.
Verification verifyTile(const Tile& t, int k, int threads) {
  const auto& positions = t.cloud.positions;
  const std::size_t n = positions.size();
  Verification v;
  v.exact.assign(n, 0);
  v.radius.assign(n, std::numeric_limits<double>::infinity());
  std::vector<double> outside(n);
  for (std::size_t i = 0; i < n; ++i) outside[i] = distanceToOutside(positions[i], t);
  std::vector<std::uint8_t> decided(n, 0);
  if (k >= 1 && n > std::size_t(k)) {
    // Cell size: twice the mean spacing of a surface through the tile's box (its two largest
    // extents), so that a block of 3 x 3 cells across the surface holds about 36 points.
    Eigen::Vector3d lo = positions[0], hi = positions[0];
    for (const auto& p : positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    Eigen::Vector3d extent = hi - lo;
    std::sort(extent.data(), extent.data() + 3);
    double h = 2.0 * std::sqrt(extent[2] * extent[1] / double(n));
    // Cell coordinates must fit 21 bits each.
    h = std::max(h, extent[2] / double((1 << 21) - 2));
    if (std::isfinite(h) && h > 0) {
      auto cell = [&](const Eigen::Vector3d& p) {
        std::uint64_t key = 0;
        for (int a = 0; a < 3; ++a)
          key = (key << 21) | std::uint64_t(std::floor((p[a] - lo[a]) / h) + 1);
        return key;
      };
      std::unordered_map<std::uint64_t, std::uint32_t> count, block;
      count.reserve(n / 4 + 1);
      std::vector<std::uint64_t> keys(n);
      for (std::size_t i = 0; i < n; ++i) ++count[keys[i] = cell(positions[i])];
      block.reserve(count.size());
      const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
      for (const auto& [key, c] : count) {
        std::uint32_t sum = 0;
        const std::int64_t x = std::int64_t(key >> 42), y = std::int64_t((key >> 21) & mask),
                           z = std::int64_t(key & mask);
        for (std::int64_t dx = -1; dx <= 1; ++dx)
          for (std::int64_t dy = -1; dy <= 1; ++dy)
            for (std::int64_t dz = -1; dz <= 1; ++dz) {
              const auto it = count.find((std::uint64_t(x + dx) << 42) |
                                         (std::uint64_t(y + dy) << 21) | std::uint64_t(z + dz));
              if (it != count.end()) sum += it->second;
            }
        block.emplace(key, sum);
      }
      const double bound = 2.0 * std::sqrt(3.0) * h;
      for (std::size_t i = 0; i < n; ++i)
        if (block[keys[i]] >= std::uint32_t(k) + 1 && bound < outside[i]) {
          v.exact[i] = decided[i] = 1;
          v.radius[i] = bound;
        }
    }
    if (std::count(decided.begin(), decided.end(), 0) > 0) {
      const KnnIndex index(positions, threads);
      KnnScratch scratch;
      std::vector<Neighbour> found;
      for (std::size_t i = 0; i < n; ++i) {
        if (decided[i]) continue;
        index.nearestOfPoint(std::uint32_t(i), k, found, scratch);
        if (found.size() == std::size_t(k)) v.radius[i] = std::sqrt(found.back().squaredDistance);
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!decided[i]) v.exact[i] = (std::isinf(outside[i]) || v.radius[i] < outside[i]) ? 1 : 0;
  return v;
}

std::size_t ownNotExact(const Tile& t, const std::vector<std::uint8_t>& exact) {
  std::size_t failures = 0;
  for (std::size_t i = 0; i < exact.size(); ++i)
    if (t.own[i] && !exact[i]) ++failures;
  return failures;
}

/// Connected components of the symmetric ring graph (the graph the MST orientation runs on,
/// so each component was oriented on its own): a label per point, 0 .. components - 1 in the
/// order of each component's smallest index.
std::vector<std::int32_t> componentLabels(const Neighbourhoods& nbh) {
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

int candidateCount(const NeighbourhoodOptions& o) {
  return o.candidates > 0 ? o.candidates : 3 * o.k;
}

/// Normals with the per-tile MST orientation, their exactness and component labels.
struct TileNormals {
  NormalResult normals;
  std::vector<std::uint8_t> exact;
  std::vector<double> radius;
  std::vector<std::int32_t> labels;
  double secondsKnn = 0;
};

TileNormals tileNormalsImpl(const Tile& t, const NeighbourhoodOptions& nopts) {
  TileNormals out;
  auto start = std::chrono::steady_clock::now();
  Verification verification = verifyTile(t, candidateCount(nopts), nopts.threads);
  out.radius = std::move(verification.radius);
  out.exact = std::move(verification.exact);
  out.secondsKnn = secondsSince(start);
  NormalOptions options;
  options.neighbourhood = nopts;
  options.orientation = Orientation::MinimalSpanningTree;
  out.normals = computeOrientedNormals(t.cloud, options);
  out.labels = componentLabels(out.normals.neighbourhoods);
  return out;
}

py::dict normalsDict(TileNormals& tn, std::size_t failures) {
  py::dict out;
  const auto n = static_cast<py::ssize_t>(tn.exact.size());
  out["halo_failures"] = failures;
  out["components"] = tn.normals.components;
  out["seconds"] = py::dict(py::arg("verification") = tn.secondsKnn,
                            py::arg("neighbourhoods") = tn.normals.secondsNeighbourhoods,
                            py::arg("normals") = tn.normals.secondsNormals,
                            py::arg("orientation") = tn.normals.secondsOrientation);
  out["boundary"] = moveToNumpy<std::uint8_t>(std::move(tn.normals.neighbourhoods.boundary), {n});
  out["normals"] = moveRowsToNumpy<float>(std::move(tn.normals.normals));
  out["exact"] = moveToNumpy<std::uint8_t>(std::move(tn.exact), {n});
  out["labels"] = moveToNumpy<std::int32_t>(std::move(tn.labels), {n});
  return out;
}

}  // namespace

void registerTiles(py::module_& m) {
  static const char* kTileArgs =
      " positions: (m, 3) float64 of the tile's points sorted by global index; own: (m,) bool, "
      "true for the points of the tile's cell; ext_lo/ext_hi: the extended box (own box + halo, "
      "+-inf where unbounded); own_lo/own_hi: the own box.";

  m.def(
      "tile_normals",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi, int k,
         int candidates, double maxAngleDeg, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        const auto nopts = neighbourhoodOptions(k, candidates, maxAngleDeg, threads);
        TileNormals tn;
        std::size_t failures = 0;
        {
          py::gil_scoped_release release;
          tn = tileNormalsImpl(t, nopts);
          failures = ownNotExact(t, tn.exact);
        }
        return normalsDict(tn, failures);
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      (std::string("Normals of one tile, MST-oriented inside the tile: dict with normals (m, 3), "
                   "exact (m,) uint8, labels (m,) int32 (the tile's connected components, "
                   "oriented separately; the driver flips whole components to agree across "
                   "tiles), boundary, components, halo_failures, seconds.") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_fans",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi, int k,
         int candidates, double maxAngleDeg, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        const auto nopts = neighbourhoodOptions(k, candidates, maxAngleDeg, threads);
        TileNormals tn;
        std::size_t failures = 0, beforeDedup = 0;
        std::vector<Triangle> kept;
        double secondsFans = 0;
        {
          py::gil_scoped_release release;
          tn = tileNormalsImpl(t, nopts);
          failures = ownNotExact(t, tn.exact);
          for (std::size_t i = 0; i < t.cloud.size(); ++i)
            if (!tn.exact[i] && distanceToOwnBox(t.cloud.positions[i], t) <= tn.radius[i])
              ++failures;
          const auto start = std::chrono::steady_clock::now();
          FanTriangles fans = fanTriangles(tn.normals.neighbourhoods, threads);
          // Local order is global order, so the smallest local corner is the smallest global
          // index: the tile owning it emits the triangle, every other tile drops it.
          for (const Triangle& tri : fans.triangles) {
            const std::uint32_t smallest = std::min({tri[0], tri[1], tri[2]});
            if (t.own[smallest]) kept.push_back(tri);
          }
          // Copies counted per producing point, for the own points only, so that the tiles'
          // counts add up to the single-machine beforeDedup.
          const auto& nbh = tn.normals.neighbourhoods;
          for (std::size_t i = 0; i < t.cloud.size(); ++i) {
            if (!t.own[i]) continue;
            const std::size_t ring = nbh.ring(i).size();
            if (ring < 2) continue;  // the same count as fanTriangles makes per point
            beforeDedup += (!nbh.isBoundary(i) && ring >= 3) ? ring : ring - 1;
          }
          secondsFans = secondsSince(start);
        }
        py::dict out = normalsDict(tn, failures);
        out["seconds"]["fans"] = secondsFans;
        out["triangles_before_dedup"] = beforeDedup;
        const auto count = static_cast<py::ssize_t>(kept.size());
        out["triangles"] = moveToNumpy<std::uint32_t>(std::move(kept), {count, 3});
        return out;
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      (std::string("Fans of one tile: tile_normals plus triangles (t, 3) uint32 in local "
                   "indices, only those whose smallest corner is an own point (each triangle "
                   "emitted by exactly one tile), counter-clockwise about the tile's normals, "
                   "and triangles_before_dedup of the own points' fans.") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_smooth",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi,
         const std::string& op, int iterations, double lambda, double mu, int k, int candidates,
         double maxAngleDeg, const std::string& boundary, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        SmoothingOptions options;
        if (op == "linsen")
          options.op = SmoothingOperator::Linsen;
        else if (op == "taubin")
          options.op = SmoothingOperator::Taubin;
        else if (op == "laplace")
          options.op = SmoothingOperator::Laplace;
        else if (op == "geometric")
          options.op = SmoothingOperator::Geometric;
        else
          throw InputError("operator: '" + op +
                           "' is not one of linsen, taubin, laplace, geometric");
        if (boundary != "smooth" && boundary != "fixed")
          throw InputError("boundary: '" + boundary + "' is not one of smooth, fixed");
        options.boundary = boundary == "fixed" ? BoundaryPolicy::Fixed : BoundaryPolicy::Smooth;
        options.iterations = iterations;
        options.lambda = lambda;
        options.mu = mu;
        options.updateNormals = false;
        options.threads = threads;
        options.neighbourhood = neighbourhoodOptions(k, candidates, maxAngleDeg, threads);
        validate(options);  // before the tile's verification
        const int steps = options.op == SmoothingOperator::Laplace ? iterations : 2 * iterations;
        std::size_t failures = 0;
        SmoothingResult r;
        double secondsVerification = 0, secondsNeighbourhoods = 0;
        {
          py::gil_scoped_release release;
          auto start = std::chrono::steady_clock::now();
          const auto exact = verifyTile(t, candidateCount(options.neighbourhood), threads).exact;
          secondsVerification = secondsSince(start);
          start = std::chrono::steady_clock::now();
          const Neighbourhoods nbh =
              computeNeighbourhoods(t.cloud.positions, options.neighbourhood);
          secondsNeighbourhoods = secondsSince(start);
          // good[i] after s rounds: point i's position after s steps is the single-machine one.
          std::vector<std::uint8_t> good(t.cloud.size(), 1), next(t.cloud.size());
          for (int s = 0; s < steps; ++s) {
            for (std::size_t i = 0; i < t.cloud.size(); ++i) {
              bool g = exact[i] != 0;
              for (std::uint32_t j : nbh.ring(i)) g = g && good[j];
              next[i] = g ? 1 : 0;
            }
            std::swap(good, next);
          }
          for (std::size_t i = 0; i < t.cloud.size(); ++i)
            if (t.own[i] && !good[i]) ++failures;
          r = smoothPointCloud(t.cloud, nbh, options);
        }
        py::dict out;
        out["halo_failures"] = failures;
        out["positions"] = moveRowsToNumpy<double>(std::move(r.cloud.positions));
        out["fallbacks"] = r.fallbacks;
        out["seconds"] = py::dict(py::arg("verification") = secondsVerification,
                                  py::arg("neighbourhoods") = secondsNeighbourhoods,
                                  py::arg("smoothing") = r.secondsSmoothing);
        return out;
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("operator") = "linsen",
      py::arg("iterations") = SmoothingOptions{}.iterations, py::arg("lambda_") = kTaubinLambda,
      py::arg("mu") = kTaubinMu, py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("boundary") = "smooth",
      py::arg("threads") = 1,
      (std::string("Smoothing of one tile with neighbourhoods computed once (rebuild_every 0) "
                   "and without the normal refit: positions (m, 3) after all steps; the own "
                   "rows equal the single-machine ones when halo_failures is 0 (the halo holds "
                   "every point within 2 * iterations ring hops, no exchange between "
                   "iterations).") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_reduce",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi,
         py::object normals, py::object colors, double keep, py::object weights, int k,
         double maxAngleDeg, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        if (!normals.is_none()) t.cloud.normals = rowsFromNumpy<float>(normals, "tile normals");
        if (!colors.is_none()) t.cloud.colors = rowsFromNumpy<float>(colors, "tile colours");
        pointcloud::checkConsistent(t.cloud);
        ReductionOptions options;
        if (!weights.is_none())
          options.weights = parseInformationWeights(weights.cast<std::string>());
        options.k = k;
        options.maxAngle = maxAngleDeg * M_PI / 180.0;
        options.keepFraction = keep;  // the fraction of the own points, checked like reduce's
        validate(options);
        // Every tile point takes part in the deletion, so that the density around the own
        // points thins out as it does on one machine (a halo kept whole makes the own points
        // next to it look redundant and empties a band along every tile border); the output
        // holds own points only, so a tile never removes a point it does not own.
        const std::size_t ownKeep = std::max<std::size_t>(
            t.ownCount ? 1 : 0, std::size_t(std::llround(keep * double(t.ownCount))));
        options.targetPoints =
            std::max<std::size_t>(1, std::size_t(kReduceOvershoot * keep * double(t.cloud.size())));
        options.recordDetails = false;
        options.threads = threads;
        std::size_t failures = 0;
        ReductionResult r;
        double secondsVerification = 0;
        {
          py::gil_scoped_release release;
          auto start = std::chrono::steady_clock::now();
          failures = ownNotExact(t, verifyTile(t, k, threads).exact);
          secondsVerification = secondsSince(start);
          if (!t.cloud.empty()) r = reducePointCloud(t.cloud, options);
        }
        // The run went past the own target; the own points deleted last are the ones the
        // sequential deletion still held when exactly ownKeep own points were left.
        std::vector<std::uint32_t> keptOwn;
        for (std::uint32_t i : r.keptIds)
          if (t.own[i]) keptOwn.push_back(i);
        for (auto it = r.deletionOrder.rbegin();
             it != r.deletionOrder.rend() && keptOwn.size() < ownKeep; ++it)
          if (t.own[*it]) keptOwn.push_back(*it);
        std::sort(keptOwn.begin(), keptOwn.end());
        py::dict out;
        out["halo_failures"] = failures;
        const auto count = static_cast<py::ssize_t>(keptOwn.size());
        out["kept"] = moveToNumpy<std::uint32_t>(std::move(keptOwn), {count});
        out["seconds"] = py::dict(py::arg("verification") = secondsVerification,
                                  py::arg("neighbourhoods") = r.secondsNeighbourhoods,
                                  py::arg("reduction") = r.secondsReduction);
        return out;
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("normals") = py::none(), py::arg("colors") = py::none(),
      py::arg("keep") = 0.5, py::arg("weights") = py::none(), py::arg("k") = ReductionOptions{}.k,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      (std::string("Reduction of one tile (Section 5.1): all tile points take part in the "
                   "deletion (the halo thins out like the own points, as on one machine), "
                   "run until round(keep * own) own points are left; kept = local indices of "
                   "those own points, ascending. Only own points are output, so no tile "
                   "removes another tile's point.") +
       kTileArgs)
          .c_str());
}

}  // namespace pf::python
