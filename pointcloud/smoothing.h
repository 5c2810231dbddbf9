#pragma once
// Section 4 of Linsen (2001): smoothing point clouds over their neighbourhoods. The paper's
// geometric operator (Guskov et al.'s second differences restricted to the triangle fan of a
// point, see ../shared/paper/READING.md for the repaired formulas), run with Taubin's
// lambda|mu steps, and the uniform Laplacian (Kobbelt) with and without them.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// The smoothing operators of Section 4.
enum class SmoothingOperator {
  Linsen,   ///< the paper's geometric operator p* = sum gamma_i q_i, with Taubin's lambda|mu steps
  Taubin,   ///< uniform Laplacian (centroid of the ring), lambda|mu steps (Taubin 1995)
  Laplace,  ///< uniform Laplacian, lambda steps only (shrinks)
  /// Geometry-aware and noise-removing, with Taubin's lambda|mu steps: along the ring's normal
  /// n (the vector area of the ring polygon, from the current positions) the uniform Laplacian,
  /// across it the paper's operator: p* - p = n n^T (c - p) + (I - n n^T) (p_linsen - p), with
  /// c the ring's centroid. On any planar ring both parts vanish (the normal part because c
  /// lies in the plane, the tangential one because the paper's operator reproduces planes), so
  /// irregular planes stay fixed and points do not slide within the surface; off the plane the
  /// uniform part removes the noise as Taubin's operator does, and lambda|mu keeps the volume.
  /// Boundary points (open rings) take the paper's operator alone (see smoothing.cpp).
  Geometric,
};

/// What happens to a boundary point (its ring does not close, Neighbourhoods::isBoundary).
enum class BoundaryPolicy {
  /// Smoothed like the others. The geometric operator uses only the fan edges with a complete
  /// rhombus: for an open ring q_1..q_k the edges (p, q_2) .. (p, q_{k-1}); the first and last
  /// edges lack their opposite vertex beyond the gap. The uniform operators use the centroid of
  /// the open ring, which pulls boundaries inwards.
  Smooth,
  Fixed,  ///< left where it is (bit-identical), still serving as a neighbour of others
};

/// The weights gamma of the geometric operator for one point and its ring.
struct RingWeights {
  /// gamma_i per ring member, in ring order; sum is 1 (up to rounding).
  std::vector<double> gamma;
  /// True when no usable rhombus was found (coincident points, zero-area triangles, fewer
  /// than three ring members) and gamma is the uniform 1/k instead.
  bool fallback = false;
  /// Fan edges whose rhombus entered the least-squares problem.
  int edgesUsed = 0;
};

/// The weights gamma_1..gamma_k of the paper's geometric operator (Linsen 2001, Section 4, with
/// the sign of c_l repaired as in READING.md) for point `p` and its ring `ring` (positions,
/// sorted by angle around p in either direction; `closed` false for a boundary ring whose gap
/// lies between the last and the first member).
///
/// For each fan edge e = (p, q_i) with a complete rhombus (q_{i-1}, p, q_i, q_{i+1}) — in
/// Guskov's letters i = q_{i-1}, j = p, k = q_i, l = q_{i+1} — l is rotated about the hinge
/// (j, k) into the plane of ijk on the side opposite i; with signed 2D areas A in that plane and
/// f = d_jk / d_il (d_il measured in the flattened rhombus) the second difference is
/// a_e = c_i i + c_j j + c_k k + c_l l with c_i = f A_lkj, c_j = -f A_kil, c_k = -f A_jli,
/// c_l = +f A_ijk (the coefficients sum to zero). p* minimises sum_e |a_e|^2 over p:
/// p* = -sum_e c_{e,j} (sum_{x != j} c_{e,x} x) / sum_e c_{e,j}^2 = sum_i gamma_i q_i, and
/// sum_i gamma_i = 1 follows from sum_x c_{e,x} = 0. On a regular ring gamma_i = 1/k; on any
/// planar configuration p* = p. Invariant to translation, rotation and scale. The smoothed
/// position with factor lambda is p + lambda (p* - p); lambda = 1 gives the detail-vector base
/// point p' of Section 5.1.
RingWeights linsenWeights(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& ring,
                          bool closed = true);

/// p* = sum gamma_i q_i of linsenWeights, evaluated as p + sum gamma_i (q_i - p) (which is the
/// same because sum gamma_i = 1, and loses nothing far from the origin). Empty ring: p.
Eigen::Vector3d linsenPoint(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& ring,
                            bool closed = true);

/// Taubin's (1995) factor of the smoothing step, the default lambda of every caller (the
/// command line, the Python module and its tiled driver read it from here).
inline constexpr double kTaubinLambda = 0.6307;
/// Taubin's factor of the un-shrinking step (mu < -lambda < 0), the default mu of every caller.
inline constexpr double kTaubinMu = -0.6732;

/// Options of smoothPointCloud.
struct SmoothingOptions {
  SmoothingOperator op = SmoothingOperator::Linsen;
  /// Iterations; one iteration of Linsen and Taubin is a lambda step and a mu step, of
  /// Laplace one lambda step.
  int iterations = 10;
  double lambda = kTaubinLambda;  ///< factor of the smoothing step (> 0, dimensionless)
  double mu = kTaubinMu;          ///< factor of the un-shrinking step (Taubin: mu < -lambda < 0)
  /// Neighbourhoods are recomputed from the current positions before every rebuildEvery-th
  /// iteration; 0 = computed once at the start (or the given ones kept throughout).
  int rebuildEvery = 0;
  /// Which points move: empty = all, else one entry per point. Unmasked points keep their
  /// positions (and normals) bit-identical but still serve as neighbours of the others.
  std::vector<bool> mask;
  BoundaryPolicy boundary = BoundaryPolicy::Smooth;
  /// Linsen, Geometric: recompute the geometric weights from the current positions before every
  /// step (true), or only when the neighbourhoods are built (false: Guskov et al.'s choice, weights
  /// of the input geometry; the operator is then linear between rebuilds).
  bool updateWeights = false;
  /// Linsen: scale each point's step by 2 / (1 + sum_i |gamma_i|) where that is below 1, so
  /// that Taubin's lambda|mu steps stay stable with weights of both signs (see smoothing.cpp).
  /// Geometric: the same scale on the tangential part only (the normal part has convex weights).
  bool normaliseSteps = true;
  /// When the input has normals: refit them on the smoothed positions (plane normals of
  /// fresh neighbourhoods, each flipped to agree with the point's input normal). When false,
  /// or when the input has none, the result has no normals (the old ones would be stale).
  bool updateNormals = true;
  int threads = 0;  ///< worker threads, 0 = all cores; the result does not depend on it
  /// Reports stages "neighbourhoods" and "smoothing"; returning false throws Cancelled.
  ProgressCallback progress;
  /// k (neighbours per point, default 8), candidates and the angle limit of the rings;
  /// its threads and progress are replaced by the ones above.
  NeighbourhoodOptions neighbourhood;
};

/// What smoothPointCloud did.
struct SmoothingResult {
  /// The smoothed cloud: every attribute of the input kept (colours, scalars, scan ids, range
  /// grid); normals as SmoothingOptions::updateNormals says.
  PointCloud cloud;
  int iterations = 0;              ///< iterations run
  double meanDisplacement = 0;     ///< mean |p_out - p_in| over the masked points, model units
  double maxDisplacement = 0;      ///< max |p_out - p_in| over the masked points, model units
  std::size_t smoothedPoints = 0;  ///< points the mask let move
  /// Points whose geometric weights fell back to uniform 1/k in at least one step (Linsen,
  /// Geometric).
  std::size_t fallbacks = 0;
  std::size_t neighbourhoodBuilds = 0;  ///< computeNeighbourhoods calls (incl. normals refit)
  double secondsNeighbourhoods = 0;     ///< computing neighbourhoods, incl. the normals refit
  double secondsSmoothing = 0;  ///< everything else: the steps, their Morton layout, the copies
};

/// Throws InputError when `options` are out of range, naming the option as the command line
/// and the Python module both call it and its value: the neighbourhood options (see
/// validate(const NeighbourhoodOptions&)), then "iterations = -1: must be >= 0", "lambda = 0:
/// must be a finite number > 0", "mu = inf: must be finite", "rebuild every = -1: must be >= 0
/// (0 = once at the start)". The mask's size is checked against the cloud by smoothPointCloud.
/// O(1); smoothPointCloud calls it first, the CLI and the Python module before they read input.
void validate(const SmoothingOptions& options);

/// Smooths `cloud` (Linsen 2001, Section 4) with neighbourhoods computed by
/// computeNeighbourhoods. Each step is a Jacobi update: every point moves from the previous
/// positions of its ring, in parallel over points, so the result is bit-identical for any
/// thread count. Throws InputError for options that validate() refuses, an empty cloud or one
/// with fewer than k + 1 points, a non-finite coordinate (naming the point), or a mask of the
/// wrong size. Throws Cancelled when progress asks.
///
/// Degenerate clouds are smoothed, not refused, with these outcomes (smoothing_test.cpp):
/// - all points equal: every candidate is a copy of the point, so every ring is empty (see
///   computeNeighbourhoods) and no point moves; the cloud comes back bit-identical, with
///   displacements 0 and no fallbacks.
/// - collinear points: no ring can close under the angle criterion, so every point is a
///   boundary point whose ring is its nearest neighbour on either side along the line (one at
///   the ends). No rhombus has an area, so Linsen's operator falls back to the uniform weights
///   (every point with a ring counts as a fallback) and the points move along the line,
///   never off it; BoundaryPolicy::Fixed leaves them all where they are.
SmoothingResult smoothPointCloud(const PointCloud& cloud, const SmoothingOptions& options = {});

/// As above, with precomputed neighbourhoods of `cloud` (e.g. computed once for a merge and
/// reused to smooth only the overlap through the mask). They are used until the first
/// rebuild (SmoothingOptions::rebuildEvery; 0 = throughout). Throws InputError when they do not
/// belong to the cloud (size, index out of range).
SmoothingResult smoothPointCloud(const PointCloud& cloud, const Neighbourhoods& neighbourhoods,
                                 const SmoothingOptions& options);

}  // namespace pf::pointcloud
