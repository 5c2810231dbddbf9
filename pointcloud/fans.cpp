#include "pointcloud/fans.h"

#include "pointcloud/fan_cover.h"
#include "pointcloud/fan_selection.h"
#include "pointcloud/knn.h"
#include "pointcloud/morton.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Geometry>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <numeric>
#include <string>

namespace pf::pointcloud {

namespace {

// Whether the fan of `c` holds the triangle {c, a, b}: a and b successive in c's ring (in
// either order), the wrap-around pair only for a closed ring.
bool fanHolds(const Neighbourhoods& nb, std::uint32_t c, std::uint32_t a, std::uint32_t b) {
  const IndexRange ring = nb.ring(c);
  const std::size_t m = ring.size();
  if (m < 2) return false;
  const bool closed = !nb.isBoundary(c) && m >= 3;
  for (std::size_t j = 0; j < m; ++j) {
    if (ring[j] != a) continue;
    if (j + 1 < m ? ring[j + 1] == b : (closed && ring[0] == b)) return true;
    if (j > 0 ? ring[j - 1] == b : (closed && ring[m - 1] == b)) return true;
    return false;  // a ring holds each point once
  }
  return false;
}

// A triangle whose corners are collinear to this relative precision (sine of its angle at p)
// has no area and no normal: it is left out. Rings never hold two points in one direction, so
// this happens only where a ring spans a straight angle (points on a line).
constexpr double kCollinearSine = 1e-12;

bool collinear(const std::vector<Eigen::Vector3d>& x, std::uint32_t p, std::uint32_t a,
               std::uint32_t b) {
  const Eigen::Vector3d u = x[a] - x[p], v = x[b] - x[p];
  return u.cross(v).squaredNorm() <=
         kCollinearSine * kCollinearSine * u.squaredNorm() * v.squaredNorm();
}

// Visits the fan triangles of p that p keeps (it is their smallest producing corner); returns
// how many triangles p's fan has in all. With `positions`, collinear triangles are skipped (by
// every producer alike, so the deduplication stays exact).
template <typename Emit>
std::size_t visitKeptTriangles(const Neighbourhoods& nb, const std::vector<Eigen::Vector3d>* x,
                               std::uint32_t p, Emit&& emit) {
  const IndexRange ring = nb.ring(p);
  const std::size_t m = ring.size();
  if (m < 2) return 0;
  const bool closed = !nb.isBoundary(p) && m >= 3;
  const std::size_t count = closed ? m : m - 1;
  std::size_t all = 0;
  for (std::size_t j = 0; j < count; ++j) {
    const std::uint32_t a = ring[j], b = ring[(j + 1) % m];
    if (x && collinear(*x, p, a, b)) continue;
    ++all;
    if (a < p && fanHolds(nb, a, p, b)) continue;
    if (b < p && fanHolds(nb, b, p, a)) continue;
    emit(Triangle{p, a, b});
  }
  return all;
}

FanTriangles fanTrianglesOf(const Neighbourhoods& nb, const std::vector<Eigen::Vector3d>* x,
                            int threads);

// v[s] = v_old[order[s]] (forward) or v[order[s]] = v_old[s] (backward), gathered into a new
// array in parallel. (Following the permutation's cycles in place saves that array, but is
// serial and jumps through memory: 0.4 s of the 10^6-point pipeline; the copy is made where
// it does not raise the peak, at the start and after the neighbourhoods are freed.)
template <typename T>
void permuteArray(std::vector<T>& v, const std::vector<std::uint32_t>& order, bool forward,
                  tbb::task_arena& arena) {
  if (v.size() != order.size()) return;
  std::vector<T> out(v.size());
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 1 << 14),
                      [&](const auto& range) {
                        for (std::size_t s = range.begin(); s != range.end(); ++s) {
                          if (forward)
                            out[s] = std::move(v[order[s]]);
                          else
                            out[order[s]] = std::move(v[s]);
                        }
                      });
  });
  v = std::move(out);
}

// Every per-point attribute of `cloud` permuted as permuteArray says; the range grid's pixels
// are relabelled to follow their points.
void permuteCloud(PointCloud& cloud, const std::vector<std::uint32_t>& order, bool forward,
                  int threads) {
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  permuteArray(cloud.positions, order, forward, arena);
  permuteArray(cloud.normals, order, forward, arena);
  permuteArray(cloud.colors, order, forward, arena);
  permuteArray(cloud.scanIds, order, forward, arena);
  for (auto& field : cloud.scalars) permuteArray(field.values, order, forward, arena);
  if (cloud.rangeGrid) {
    // Pixel -> point: forward, point order[s] becomes s; backward, s becomes order[s].
    std::vector<std::uint32_t> slotOf;
    if (forward) {
      slotOf.resize(order.size());
      for (std::size_t s = 0; s < order.size(); ++s) slotOf[order[s]] = std::uint32_t(s);
    }
    for (auto& p : cloud.rangeGrid->pixelToPoint)
      if (p >= 0)
        p = forward ? std::int64_t(slotOf[std::size_t(p)]) : std::int64_t(order[std::size_t(p)]);
  }
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

FanTriangles fanTriangles(const Neighbourhoods& nb, int threads) {
  return fanTrianglesOf(nb, nullptr, threads);
}

FanTriangles fanTriangles(const Neighbourhoods& nb, const std::vector<Eigen::Vector3d>& positions,
                          int threads) {
  if (positions.size() != nb.size())
    throw InputError("fans: " + std::to_string(positions.size()) + " positions for " +
                     std::to_string(nb.size()) + " neighbourhoods");
  return fanTrianglesOf(nb, &positions, threads);
}

namespace {

FanTriangles fanTrianglesOf(const Neighbourhoods& nb, const std::vector<Eigen::Vector3d>* x,
                            int threads) {
  const std::size_t n = nb.size();
  constexpr std::size_t kBlock = 4096;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  // Two passes (count, then write at known offsets) so that the triangles are stored once and
  // in point order whatever the thread count. The first pass also notes, per point, which of
  // its ring's triangles it keeps (a bit per ring position, for rings of up to 15 triangles:
  // with k = 8 nearly all), so that the second pass only writes them out instead of testing
  // again (it was half of the step).
  constexpr std::uint16_t kTestAgain = 0x8000;
  constexpr std::size_t kMaskedTriangles = 15;
  std::vector<std::uint16_t> keptMask(n, kTestAgain);
  std::vector<std::uint64_t> kept(blocks + 1, 0), all(blocks, 0);
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        std::uint64_t keptHere = 0, allHere = 0;
        for (std::size_t p = b * kBlock; p < std::min(n, (b + 1) * kBlock); ++p) {
          const IndexRange ring = nb.ring(p);
          const bool masked = ring.size() <= kMaskedTriangles;
          std::uint16_t mask = 0;
          allHere += visitKeptTriangles(nb, x, std::uint32_t(p), [&](const Triangle& t) {
            ++keptHere;
            // t = (p, ring[j], ring[j + 1]): a ring holds each point once, so t[1] names j.
            if (masked)
              mask |=
                  std::uint16_t(1u << (std::find(ring.begin(), ring.end(), t[1]) - ring.begin()));
          });
          if (masked) keptMask[p] = mask;
        }
        kept[b + 1] = keptHere;
        all[b] = allHere;
      }
    });
  });
  std::partial_sum(kept.begin(), kept.end(), kept.begin());
  FanTriangles result;
  result.beforeDedup = std::accumulate(all.begin(), all.end(), std::uint64_t{0});
  result.triangles.resize(kept[blocks]);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b) {
        Triangle* out = result.triangles.data() + kept[b];
        for (std::size_t p = b * kBlock; p < std::min(n, (b + 1) * kBlock); ++p) {
          const std::uint16_t mask = keptMask[p];
          if (mask == kTestAgain) {
            visitKeptTriangles(nb, x, std::uint32_t(p), [&](const Triangle& t) { *out++ = t; });
            continue;
          }
          const IndexRange ring = nb.ring(p);
          for (std::size_t j = 0; j < ring.size(); ++j)
            if (mask & (1u << j))
              *out++ = Triangle{std::uint32_t(p), ring[j], ring[(j + 1) % ring.size()]};
        }
      }
    });
  });
  return result;
}

}  // namespace

const char* fanTriangleSetName(FanTriangleSet set) {
  switch (set) {
    case FanTriangleSet::kSelected:
      return "select";
    case FanTriangleSet::kCovered:
      return "cover";
    case FanTriangleSet::kAll:
      return "all";
  }
  return "select";
}

FanTriangleSet fanTriangleSetOf(const std::string& name) {
  for (FanTriangleSet set :
       {FanTriangleSet::kSelected, FanTriangleSet::kCovered, FanTriangleSet::kAll})
    if (name == fanTriangleSetName(set)) return set;
  throw InputError("triangles = \"" + name + "\": must be select, cover or all");
}

FanResult computeFans(PointCloud cloud, const FanOptions& options) {
  FanResult result;
  // Everything runs in Morton order (see computeOrientedNormalsInMortonOrder for why). The
  // cloud is ours: its attributes are permuted and back again at the end, so that no second
  // copy of the positions is held through the computation (peak memory per point).
  validate(options.normals.neighbourhood);  // before any work, like every entry point
  // Named by the caller's index, before the points are reordered.
  requireFinitePositions(cloud.positions);
  std::vector<Eigen::Vector3f>().swap(cloud.normals);  // replaced by the computed ones
  const std::vector<std::uint32_t> order =
      mortonOrder(cloud.positions, options.normals.neighbourhood.threads);
  const std::size_t n = cloud.size();
  permuteCloud(cloud, order, /*forward=*/true, options.normals.neighbourhood.threads);
  NormalResult normals = computeOrientedNormalsInGivenOrder(cloud, options.normals);
  result.secondsNeighbourhoods = normals.secondsNeighbourhoods;
  result.secondsNormals = normals.secondsNormals;
  result.secondsOrientation = normals.secondsOrientation;
  result.components = normals.components;
  const auto& boundary = normals.neighbourhoods.boundary;
  result.boundaryPoints = std::size_t(std::count(boundary.begin(), boundary.end(), 1));

  const auto start = std::chrono::steady_clock::now();
  reportProgress(options.normals.neighbourhood.progress, "fans", 0.0);
  std::vector<Eigen::Vector3f>().swap(normals.neighbourhoods.planeNormals);
#ifdef __GLIBC__
  // The neighbourhood step's per-thread blocks were freed into glibc's per-thread arenas, which
  // keep them resident; handing them back before the triangles are allocated took the peak of
  // 10^6 points from ~240 to ~190 bytes per point.
  malloc_trim(0);
#endif
  FanTriangles fans =
      fanTriangles(normals.neighbourhoods, cloud.positions, options.normals.neighbourhood.threads);
  normals.neighbourhoods = Neighbourhoods();
  result.trianglesBeforeCover = fans.triangles.size();
  // Still in Morton order: the stars the selection and the cover walk lie together in memory.
  const auto selectStart = std::chrono::steady_clock::now();
  if (options.triangles == FanTriangleSet::kCovered) {
    FanCoverOptions coverOptions;
    coverOptions.threads = options.normals.neighbourhood.threads;
    FanCover cover = fanCover(cloud.positions, normals.normals, fans.triangles, coverOptions);
    fans.triangles = std::move(cover.triangles);  // frees the full fans' storage
    result.coverDroppedByTwo = cover.droppedByTwo;
    result.coverDroppedSlivers = cover.droppedSlivers;
    result.secondsCover = secondsSince(selectStart);
  } else if (options.triangles == FanTriangleSet::kSelected) {
    FanSelectionOptions selectOptions;
    selectOptions.threads = options.normals.neighbourhood.threads;
    FanSelection selection =
        selectFanTriangles(cloud.positions, normals.normals, fans.triangles, selectOptions);
    fans.triangles = std::move(selection.triangles);
    result.selectionGreedy = selection.greedy;
    result.selectionFilled = selection.filled;
    result.selectionFolded = selection.folded;
    result.selectionPasses = selection.passes;
    result.secondsCover = secondsSince(selectStart);
  }
  for (Triangle& t : fans.triangles)
    for (auto& corner : t) corner = order[corner];
  cloud.normals = std::move(normals.normals);
  permuteCloud(cloud, order, /*forward=*/false, options.normals.neighbourhood.threads);
  result.trianglesBeforeDedup = fans.beforeDedup;
  result.mesh.faces = std::move(fans.triangles);
  result.mesh.vertices = std::move(cloud);
  reportProgress(options.normals.neighbourhood.progress, "fans", 1.0);
  result.secondsFans = secondsSince(start);
  (void)n;
  return result;
}

}  // namespace pf::pointcloud
