#include "pointcloud/cell_grid.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace pf::pointcloud {

// The small helpers are inline (defined first, used only here): as out-of-line calls they
// cost instructions in every query (callgrind, csg of bunny 100k and sphere 60k).

// Cell coordinates, shifted by one so that the neighbours of every point's cell are >= 0;
// far outside the box they are clamped to -1 or kSide (outside, no neighbours).
inline Eigen::Vector3i CellGrid::coordinates(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double x = std::floor((p[a] - lo_[a]) * inv_) + 1;
    c[a] = int(std::clamp(x, -2.0, double(kSide) + 1));
  }
  return c;
}

inline bool CellGrid::inside(const Eigen::Vector3i& c) {
  return (c.array() >= 0).all() && (c.array() < kSide).all();
}

inline std::uint64_t CellGrid::pack(const Eigen::Vector3i& c) {
  return std::uint64_t(c[0]) | std::uint64_t(c[1]) << 21 | std::uint64_t(c[2]) << 42;
}

inline Eigen::Vector3i CellGrid::unpack(std::uint64_t key) {
  const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
  return Eigen::Vector3i(int(key & mask), int(key >> 21 & mask), int(key >> 42 & mask));
}

inline std::size_t CellGrid::hash(std::uint64_t key) {
  key ^= key >> 33;
  key *= 0xff51afd7ed558ccdULL;
  key ^= key >> 33;
  return std::size_t(key);
}

// The slot holding `key`, or the empty slot where it would go (linear probing).
inline const CellGrid::Slot& CellGrid::find(std::uint64_t key) const {
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t s = hash(key) & mask;; s = (s + 1) & mask)
    if (slots_[s].key == key || slots_[s].key == kEmpty) return slots_[s];
}

inline CellGrid::Slot& CellGrid::find(std::uint64_t key) {
  return const_cast<Slot&>(static_cast<const CellGrid&>(*this).find(key));
}

CellGrid::CellGrid(const std::vector<Eigen::Vector3d>& points, double cell, bool markNear) {
  if (points.empty() || !(cell > 0) || !std::isfinite(cell)) return;
  lo_ = hi_ = points[0];
  for (const auto& p : points) lo_ = lo_.cwiseMin(p), hi_ = hi_.cwiseMax(p);
  // At most 2^20 cells a side (keys of 21 bits per axis, with a margin of one cell on each
  // side): a coarser cell keeps both answers right (the near test only grows, the clear test
  // looks at every point of the 27 cells around q, and those hold the ball of the radius).
  cell_ = std::max(cell, (hi_ - lo_).maxCoeff() / double(1 << 20));
  inv_ = 1.0 / cell_;
  const std::size_t n = points.size();
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      keyed[i] = {pack(coordinates(points[i])), std::uint32_t(i)};
  });
  tbb::parallel_sort(keyed.begin(), keyed.end());
  points_.resize(n);
  for (std::size_t i = 0; i < n; ++i) points_[i] = points[keyed[i].second];
  std::size_t cells = 0;
  for (std::size_t i = 0; i < n; ++i) cells += i == 0 || keyed[i].first != keyed[i - 1].first;
  std::size_t slots = 16;
  while (slots < 2 * (markNear ? 27 : 1) * cells) slots *= 2;  // room for the near marks
  slots_.assign(slots, Slot{});
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && keyed[j].first == keyed[i].first) ++j;
    Slot& slot = find(keyed[i].first);
    slot.key = keyed[i].first;
    slot.first = std::uint32_t(i);
    slot.count = std::uint32_t(j - i);
    i = j;
  }
  // The near marks: every cell next to an occupied one (itself included).
  for (std::size_t i = 0; i < n && markNear; ++i) {
    if (i > 0 && keyed[i].first == keyed[i - 1].first) continue;
    const Eigen::Vector3i c = unpack(keyed[i].first);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const std::uint64_t key = pack(c + Eigen::Vector3i(dx, dy, dz));
          Slot& slot = find(key);
          slot.key = key;
          slot.near = 1;
        }
  }
}

bool CellGrid::nearCells(const Eigen::Vector3d& q) const {
  if (slots_.empty()) return false;
  const Eigen::Vector3i c = coordinates(q);
  if (!inside(c)) return false;
  const Slot& slot = find(pack(c));
  return slot.key != kEmpty && slot.near;
}

bool CellGrid::anyWithin(const Eigen::Vector3d& q, double radius) const {
  if (slots_.empty()) return false;
  const Eigen::Vector3i c = coordinates(q);
  const double r2 = radius * radius;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const Eigen::Vector3i d = c + Eigen::Vector3i(dx, dy, dz);
        if (!inside(d)) continue;
        const Slot& slot = find(pack(d));
        if (slot.key == kEmpty) continue;
        for (std::uint32_t i = slot.first; i < slot.first + slot.count; ++i)
          if ((points_[i] - q).squaredNorm() <= r2) return true;
      }
  return false;
}

}  // namespace pf::pointcloud
