#pragma once
// Points bucketed in cubic cells of one size, for the nearness questions of the inside/outside
// tests of Section 6.3 (pointcloud/inside_outside.h).

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// The points of a cloud bucketed in cubic cells of one size, for two questions about a point
/// q: is any of them in q's cell or its 26 neighbours (then q is "near"), and is any within a
/// radius no larger than the cell (then q is not "clear")? Cells are keyed by their integer
/// coordinates, packed exactly (no collisions), in an open-addressing hash table.
///
/// Why not a kd-tree: the clear test asks for ~10^5 band points whether the other surface has
/// a point within the radius, and the kd-tree's nearest-point search (with the tree's build on
/// first use) was 1-2 s of one core on 500,000 random sphere points; this grid answers from 27
/// cells of a few points each, 10x faster. The near test used to look up 27 cell keys per point
/// in a sorted array (0.7 s of one core); the grid marks the neighbours of occupied cells once,
/// and a point asks for its own cell.
class CellGrid {
 public:
  /// The grid of `points` with cells of side `cell` (model units; coarsened so that the box
  /// spans at most 2^20 cells a side). No points, or a cell that is not positive and finite,
  /// give an empty grid, which answers false. `markNear`: answer nearCells (costs a table of up
  /// to 27 slots per occupied cell).
  CellGrid(const std::vector<Eigen::Vector3d>& points, double cell, bool markNear);

  /// Whether a point lies in q's cell or one of its 26 neighbours (needs markNear).
  bool nearCells(const Eigen::Vector3d& q) const;

  /// Whether a point lies within `radius` (<= the cell size) of q.
  bool anyWithin(const Eigen::Vector3d& q, double radius) const;

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  static constexpr int kSide = 1 << 21;  // cell coordinates in [0, kSide), margin included
  struct Slot {
    std::uint64_t key = kEmpty;
    std::uint32_t first = 0, count = 0;  // the cell's points in points_ (count 0: none)
    std::uint8_t near = 0;               // the cell or a neighbour holds a point
  };

  Eigen::Vector3i coordinates(const Eigen::Vector3d& p) const;
  static bool inside(const Eigen::Vector3i& c);
  static std::uint64_t pack(const Eigen::Vector3i& c);
  static Eigen::Vector3i unpack(std::uint64_t key);
  static std::size_t hash(std::uint64_t key);
  const Slot& find(std::uint64_t key) const;
  Slot& find(std::uint64_t key);

  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = Eigen::Vector3d::Zero();
  double cell_ = 0, inv_ = 0;
  std::vector<Eigen::Vector3d> points_;  // sorted by cell
  std::vector<Slot> slots_;
};

}  // namespace pf::pointcloud
