#include "pointcloud/morton.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace pf::pointcloud {

namespace {

// Spreads the low 21 bits of x so that there are two zero bits between consecutive bits.
std::uint64_t spreadBits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

}  // namespace

std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions, int threads) {
  const std::size_t n = positions.size();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : positions) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (n == 0 || !(hi.array() >= lo.array()).all()) ? 0.0 : (hi - lo).maxCoeff();
  // One scale for all axes keeps the cells cubic; subtracting the box corner in double before
  // scaling is what keeps survey coordinates resolvable.
  const double scale = extent > 0 ? double((1u << 21) - 1) / extent : 0.0;

  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        const Eigen::Vector3d& p = positions[i];
        std::uint64_t code = 0;
        if (p.allFinite()) {
          const Eigen::Vector3d q =
              ((p - lo) * scale).cwiseMax(0.0).cwiseMin(double((1u << 21) - 1));
          code = spreadBits(std::uint64_t(q.x())) | spreadBits(std::uint64_t(q.y())) << 1 |
                 spreadBits(std::uint64_t(q.z())) << 2;
        }
        keyed[i] = {code, static_cast<std::uint32_t>(i)};
      }
    });
    // Pairs compare by code, then index: a total order, so the result is the same whatever
    // the scheduling.
    tbb::parallel_sort(keyed.begin(), keyed.end());
  });
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
  return order;
}

}  // namespace pf::pointcloud
