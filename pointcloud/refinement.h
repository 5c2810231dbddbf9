#pragma once
// Section 5.3 of Linsen (2001): refining a point cloud without detail information, by inserting
// points where the information content is highest.

#include "pointcloud/information.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/reduction.h"

#include <cmath>
#include <cstddef>

namespace pf::pointcloud {

/// Options of refinePointCloud.
struct RefinementOptions {
  /// Points of the result over points of the input, in [1, 10] (the paper shows 1000 %).
  double factor = 2.0;
  InformationWeights weights;    ///< alpha of M (Section 5.1)
  int k = 8;                     ///< neighbours per point (>= 2)
  double maxAngle = M_PI / 2.0;  ///< gap limit of the rings, radians
  /// The neighbourhood of every point and of each inserted point (reduction.h ReductionRings,
  /// names and parsing shared with `reduce`): Angle = the Section 3 angle-criterion ring chosen
  /// from the 3k nearest present points (k >= kMinNeighbours), Nearest = the k nearest sorted by
  /// angle in the plane of the 2k nearest.
  ReductionRings rings = ReductionRings::Angle;
  ProgressCallback progress;  ///< stage "refinement"
};

/// What refinePointCloud did.
struct RefinementResult {
  /// The input points first, unchanged with every attribute, then the inserted points. Inserted
  /// points get a normal where the input has normals (their ring's plane normal, turned to the
  /// side of p's normal), the M-weighted mean colour of p, q, r where it has colours, and p's scan
  /// id and scalar values otherwise.
  PointCloud cloud;
  std::size_t inserted = 0;  ///< points inserted
  /// Points retired because their candidate s nearly coincided with an existing point or their ring
  /// had fewer than two members (they are never chosen again as p).
  std::size_t retired = 0;
  std::size_t ringUpdates = 0;         ///< rings recomputed after insertions (s included)
  std::size_t informationUpdates = 0;  ///< M values recomputed after insertions
};

/// Refines `cloud` (Linsen 2001, Section 5.3) until it has round(factor * n) points: take the
/// point p of highest M (ties: smaller index), its ring neighbour q of highest M, and r, the
/// predecessor or successor of q in p's ring with the higher M; insert
/// s = (M(p) p + M(q) q + M(r) r) / (M(p) + M(q) + M(r)) (the plain mean when the sum is 0), then
/// move s along its ring's plane normal by the normal component of the geometric operator at
/// lambda = 1 (linsenPoint of pointcloud/smoothing.h), where the ring of s closes (on a one-sided
/// ring p* is an extrapolation and s stays in the triangle p q r). Rings are of the kind
/// options.rings asks for, chosen from each point's candidates (its 2k or 3k nearest present
/// points). After each insertion the candidates, rings and normals of s and of every point whose
/// candidates now include s are recomputed (the points whose candidate ball holds s, found in a
/// grid of those balls), and M of those points and of every point whose ring holds one of them:
/// the result is exactly the one a recomputation of every ring, normal and M from scratch after
/// each insertion gives (pinned by a test). p's M falls because s came near it, so the next
/// insertion goes elsewhere (repeated insertion at one place is thereby avoided; a candidate s
/// that would come within a twentieth of p's ring reach of an existing point retires p). Throws
/// InputError for an empty cloud, fewer than three points, a non-finite coordinate (naming the
/// point), factor outside [1, 10], k < 2, or k < kMinNeighbours with angle rings; Cancelled when
/// progress asks.
RefinementResult refinePointCloud(const PointCloud& cloud, const RefinementOptions& options = {});

}  // namespace pf::pointcloud
