#pragma once
// Fairing along the normals with some points held fixed: the movable points slide along their
// plane-fit normals (never tangentially) to the minimum of a discrete thin-plate energy, the
// sum over the points of the squared normal component of the uniform Laplacian over their k
// nearest neighbours. Used by the spectrum filters (spectrum.cpp) to smooth the chordal facets
// that points reinserted without their details form between the points kept.
//
// Why this energy: its minimiser is biharmonic between the fixed points, and quadrics are
// biharmonic, so a sphere sampled between fixed points keeps its radius (a Laplacian flow
// would shrink it onto the membrane of the fixed points and leave spikes at them), a plane
// stays a plane, and kinks of any scale up to the spacing of the fixed points are removed.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// Options of fairAlongNormals.
struct NormalFairingOptions {
  int neighbours = 8;       ///< k of the Laplacian and of the plane-fit normals
  int maxIterations = 200;  ///< conjugate-gradient iterations at most
  /// Stop once the energy's gradient is below this fraction of its first value.
  double tolerance = 1e-3;
  int threads = 0;  ///< 0 = the enclosing task arena's
};

/// What fairAlongNormals did.
struct NormalFairingResult {
  std::size_t movable = 0;  ///< points that were free to move
  int iterations = 0;       ///< conjugate-gradient iterations run
  /// The energy (sum of squared normal Laplacians over the points whose Laplacian involves a
  /// movable point, model units squared) before and after.
  double energyBefore = 0, energyAfter = 0;
};

/// Moves every point i with movable[i] != 0 along its plane-fit normal (least-squares plane of
/// itself and its k nearest neighbours, computed once before moving) to minimise
/// sum_i (n_i . (mean of its k nearest - p_i))^2 over all points, the others fixed, by
/// conjugate gradients on the least-squares problem (CGLS). Neighbours and normals are those of
/// the positions given. Fewer than 3 points or none movable: nothing moves. Results do not
/// depend on the thread count. Throws InputError when `movable` has the wrong size or a
/// coordinate is not finite.
NormalFairingResult fairAlongNormals(std::vector<Eigen::Vector3d>& positions,
                                     const std::vector<std::uint8_t>& movable,
                                     const NormalFairingOptions& options = {});

}  // namespace pf::pointcloud
