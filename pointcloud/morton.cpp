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

MortonFrame MortonFrame::of(const std::vector<Eigen::Vector3d>& positions) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : positions) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return ofBox(lo, hi);
}

MortonFrame MortonFrame::ofBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  MortonFrame frame;
  if (!(hi.array() >= lo.array()).all()) return frame;  // no finite point
  frame.lo = lo;
  const double extent = (hi - lo).maxCoeff();
  // One scale for all axes keeps the cells cubic; subtracting the box corner in double before
  // scaling is what keeps survey coordinates resolvable.
  frame.scale = extent > 0 ? double((1u << kBits) - 1) / extent : 0.0;
  return frame;
}

Eigen::Matrix<std::uint32_t, 3, 1> MortonFrame::cell(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = ((p - lo) * scale).cwiseMax(0.0).cwiseMin(double((1u << kBits) - 1));
  return {std::uint32_t(q.x()), std::uint32_t(q.y()), std::uint32_t(q.z())};
}

std::uint64_t MortonFrame::code(const Eigen::Matrix<std::uint32_t, 3, 1>& c) {
  return spreadBits(c.x()) | spreadBits(c.y()) << 1 | spreadBits(c.z()) << 2;
}

std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions, int threads) {
  return mortonOrder(positions, MortonFrame::of(positions), threads);
}

std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions,
                                       const MortonFrame& frame, int threads) {
  const std::size_t n = positions.size();
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        const Eigen::Vector3d& p = positions[i];
        const std::uint64_t code = p.allFinite() ? MortonFrame::code(frame.cell(p)) : 0;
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
