#pragma once
// A spatially coherent order of points along a Morton (Z-order) curve, so that work done point
// after point (kd-tree queries, neighbourhoods) touches memory that is already in cache.

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// The quantisation behind mortonOrder: coordinates relative to the bounding box's low corner,
/// scaled so that its longest side spans 2^21 - 1 steps (the same scale on every axis, so the
/// cells of every depth are cubes). Points in one cell of depth d (the code's top 3d bits) are
/// contiguous in Morton order.
struct MortonFrame {
  static constexpr int kBits = 21;  ///< bits per axis
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  double scale = 0;  ///< steps per model unit (0 for an empty or one-point box)

  /// The frame of the finite points' bounding box.
  static MortonFrame of(const std::vector<Eigen::Vector3d>& positions);
  /// The frame of the box [lo, hi] (no frame, scale 0, when lo > hi on some axis).
  static MortonFrame ofBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  /// The point's cell coordinates at depth kBits (each in [0, 2^21)).
  Eigen::Matrix<std::uint32_t, 3, 1> cell(const Eigen::Vector3d& p) const;
  /// The interleaved code of cell coordinates (x in bit 0, y in bit 1, z in bit 2, upwards);
  /// code(cell(p)) is p's Morton code, and code(cell(p) >> s) == code(cell(p)) >> 3s.
  static std::uint64_t code(const Eigen::Matrix<std::uint32_t, 3, 1>& cell);
};

/// The point indices sorted by the Morton code of their coordinates, quantised to 21 bits per
/// axis over the bounding box (so coordinates far from the origin, e.g. survey data at 10^6 m,
/// are ordered as well as those near it). Ties (equal codes) keep the index order, so the
/// result is a permutation that does not depend on the thread count. Non-finite coordinates
/// are ordered first; callers reject them before. `threads` 0 = all cores.
std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions,
                                       int threads = 0);

/// mortonOrder in a frame the caller already has (MortonFrame::of(positions)).
std::vector<std::uint32_t> mortonOrder(const std::vector<Eigen::Vector3d>& positions,
                                       const MortonFrame& frame, int threads = 0);

}  // namespace pf::pointcloud
