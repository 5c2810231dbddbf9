// Exact k-nearest distances of a few queries in a large point set (query_distances.h).

#include "pointcloud/query_distances.h"

#include "pointcloud/kd_tree.h"
#include "pointcloud/knn.h"
#include "pointcloud/parallel.h"
#include "pointcloud/progress.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace pf::pointcloud {

namespace {

// Every kSubsample-th point goes into the tree that bounds the k-th distances.
constexpr std::size_t kSubsample = 16;
// Points per grid cell on average: a query's bound reaches some 16 k points (its k-th nearest
// among a sixteenth of them), so a few dozen cells.
constexpr std::size_t kPointsPerCell = 16;

// The points binned in a uniform grid of cubic cells over their bounding box: ids lists the
// points cell by cell (cell c holds ids[start[c] .. start[c + 1])).
class Grid {
 public:
  Grid(const Eigen::Vector3d* points, std::size_t n) {
    lo_ = hi_ = points[0];
    for (std::size_t i = 0; i < n; ++i) {
      lo_ = lo_.cwiseMin(points[i]);
      hi_ = hi_.cwiseMax(points[i]);
    }
    chooseCellSize(std::max<std::size_t>(1, n / kPointsPerCell));
    const std::size_t cells = std::size_t(dims_[0] * dims_[1] * dims_[2]);
    std::vector<std::uint32_t> cellOf(n);
    start_.assign(cells + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = points[i];
      cellOf[i] = std::uint32_t(flat(cell(p.x(), 0), cell(p.y(), 1), cell(p.z(), 2)));
      ++start_[cellOf[i] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    ids_.resize(n);
    std::vector<std::uint32_t> next(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) ids_[next[cellOf[i]]++] = std::uint32_t(i);
  }

  // visit(i) for every point i within sqrt(r2) of q, and for some points a little beyond it:
  // the cells whose box (widened by a millionth of a cell) is within sqrt(r2) of q, over index
  // ranges one cell wider on each side than the reach (what rounding could move is far less).
  template <typename Visit>
  void near(const Eigen::Vector3d& q, double r2, Visit&& visit) const {
    const double r = std::sqrt(r2);
    auto range = [&](int a, double reach, std::int64_t& first, std::int64_t& last) {
      first = std::max<std::int64_t>(0, cell(q[a] - reach, a) - 1);
      last = std::min<std::int64_t>(dims_[a] - 1, cell(q[a] + reach, a) + 1);
    };
    std::int64_t x0, x1, y0, y1, z0, z1;
    range(0, r, x0, x1);
    for (std::int64_t ix = x0; ix <= x1; ++ix) {
      const double dx = gap(q.x(), ix, 0), rx = r2 - dx * dx;
      if (rx < 0) continue;
      range(1, std::sqrt(rx), y0, y1);
      for (std::int64_t iy = y0; iy <= y1; ++iy) {
        const double dy = gap(q.y(), iy, 1), ry = rx - dy * dy;
        if (ry < 0) continue;
        range(2, std::sqrt(ry), z0, z1);
        for (std::int64_t iz = z0; iz <= z1; ++iz) {
          const double dz = gap(q.z(), iz, 2);
          if (ry - dz * dz < 0) continue;
          const std::size_t c = std::size_t(flat(ix, iy, iz));
          for (std::uint32_t s = start_[c]; s < start_[c + 1]; ++s) visit(ids_[s]);
        }
      }
    }
  }

 private:
  // The largest cube size (in 60 halvings of the search interval) that makes at least `cells`
  // cells over the box, each axis at least one cell: a flat or thin cloud gets cells of its
  // own scale, not of its thickness.
  void chooseCellSize(std::size_t cells) {
    const Eigen::Vector3d extent = hi_ - lo_;
    const double longest = extent.maxCoeff();
    if (!(longest > 0)) {
      h_ = 1;
      dims_ = {1, 1, 1};
      return;
    }
    auto count = [&](double h) {
      double c = 1;
      for (int a = 0; a < 3; ++a) c *= std::floor(extent[a] / h) + 1;
      return c;
    };
    double small = longest / double(cells), large = 2 * longest;  // count(small) > cells
    for (int step = 0; step < 60; ++step) {
      const double mid = std::sqrt(small * large);
      (count(mid) >= double(cells) ? small : large) = mid;
    }
    h_ = small;
    for (int a = 0; a < 3; ++a) dims_[a] = std::int64_t(std::floor(extent[a] / h_)) + 1;
  }
  // The cell along axis a holding coordinate v (clamped to the grid; v may lie outside).
  std::int64_t cell(double v, int a) const {
    const double c = std::floor((v - lo_[a]) / h_);
    return std::int64_t(std::clamp(c, 0.0, double(dims_[a] - 1)));
  }
  std::int64_t flat(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
    return (ix * dims_[1] + iy) * dims_[2] + iz;
  }
  // Distance along axis a from v to cell i's interval, widened by a millionth of a cell.
  double gap(double v, std::int64_t i, int a) const {
    const double slack = h_ * 1e-6;
    const double first = lo_[a] + double(i) * h_ - slack,
                 last = lo_[a] + double(i + 1) * h_ + slack;
    return v < first ? first - v : (v > last ? v - last : 0.0);
  }

  Eigen::Vector3d lo_, hi_;
  double h_ = 1;
  std::array<std::int64_t, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> start_, ids_;
};

void requireFinite(const Eigen::Vector3d* rows, std::size_t n, const char* what) {
  for (std::size_t i = 0; i < n; ++i)
    if (!rows[i].allFinite())
      throw InputError(std::string(what) + " " + std::to_string(i) + ": coordinate not finite");
}

}  // namespace

std::vector<double> queryNeighbourDistances(const Eigen::Vector3d* points, std::size_t n,
                                            const std::vector<Eigen::Vector3d>& queries, int k,
                                            int threads) {
  if (k < 1) throw InputError("k: must be at least 1, got " + std::to_string(k));
  requireFinite(points, n, "point");
  requireFinite(queries.data(), queries.size(), "query");
  const std::size_t kk = std::size_t(k);
  std::vector<double> out(queries.size() * kk, std::numeric_limits<double>::infinity());
  if (n == 0 || queries.empty()) return out;
  if (n < kSubsample * std::max<std::size_t>(kk, 64) || queries.size() > n / 64) {
    const std::vector<Eigen::Vector3d> copy(points, points + n);
    const KnnIndex index(copy, threads);
    parallelFor(
        queries.size(), threads,
        [&](std::size_t i) {
          const auto found = index.nearest(queries[i], k);
          for (std::size_t j = 0; j < found.size(); ++j)
            out[i * kk + j] = std::sqrt(found[j].squaredDistance);
        },
        16);
    return out;
  }
  std::vector<Eigen::Vector3d> sample;
  sample.reserve(n / kSubsample + 1);
  for (std::size_t i = 0; i < n; i += kSubsample) sample.push_back(points[i]);
  const KdTree<double> tree(sample);
  const Grid grid(points, n);
  parallelFor(
      queries.size(), threads,
      [&](std::size_t i) {
        thread_local std::vector<std::uint32_t> ids;
        thread_local std::vector<double> bounds, found;
        const Eigen::Vector3d& q = queries[i];
        ids.resize(kk);
        bounds.resize(kk);
        tree.nearest(q, kk, ids.data(), bounds.data());  // the sample has at least 64 k points
        // The tree's sums and squaredNorm's may differ in the last bits: the bound is widened by
        // far more (the k sample points, all points, are then certainly within it).
        const double r2 = bounds[kk - 1] * (1 + 1e-9) + std::numeric_limits<double>::min();
        found.clear();
        grid.near(q, r2, [&](std::uint32_t p) {
          const double d2 = (points[p] - q).squaredNorm();
          if (d2 <= r2) found.push_back(d2);
        });
        const std::size_t m = std::min(kk, found.size());
        std::partial_sort(found.begin(), found.begin() + std::ptrdiff_t(m), found.end());
        for (std::size_t j = 0; j < m; ++j) out[i * kk + j] = std::sqrt(found[j]);
      },
      16);
  return out;
}

}  // namespace pf::pointcloud
