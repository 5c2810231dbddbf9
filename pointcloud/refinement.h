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
  /// angle in the plane of the 2k nearest. The angle rings by default, chosen by measuring both
  /// (`pointfan refine IN --factor F --rings R`, k = 8; against the reference surface S: rms =
  /// RMS distance of the inserted points to S; cover = mean distance from 300,000 samples of S
  /// (those within 5 input spacings of the input) to the nearest point of the result, the
  /// input's own in brackets; spread = 95th percentile / median of the result's nearest-neighbour
  /// distances; CPU seconds of the whole process; 2026-12-20):
  ///
  ///   input (points), S                 factor  rings    rms      cover              spread  CPU s
  ///   bunny00.off vertices (37,706),    2       nearest  9.54e-5  2.85e-3 (3.96e-3)  1.60    2.2
  ///     bunny00.off                     2       angle    1.44e-4  2.39e-3            1.46    3.2
  ///                                     4       nearest  8.13e-5  2.44e-3            1.92    7.8
  ///                                     4       angle    1.33e-4  1.70e-3            1.50    12.9
  ///   armadillo.off vertices (26,002),  2       nearest  0.0624   0.408 (0.522)      1.56    2.1
  ///     armadillo.off                   2       angle    0.103    0.374              1.48    2.9
  ///                                     4       nearest  0.0494   0.343              1.92    6.6
  ///                                     4       angle    0.0863   0.271              1.54    8.7
  ///   bun000.ply scan (40,256),         2       nearest  1.64e-4  4.34e-4 (4.98e-4)  1.46    3.2
  ///     bun_zipper.ply                  2       angle    2.14e-4  3.79e-4            1.43    4.1
  ///                                     4       nearest  1.41e-4  4.02e-4            1.94    8.3
  ///                                     4       angle    1.74e-4  3.27e-4            1.51    11.6
  ///   bunny00.off sampled, 4,000 random 10      nearest  1.63e-3  8.89e-3 (1.21e-2)  2.20    1.9
  ///     points (Figure 11), bunny00.off 10      angle    3.34e-3  4.07e-3            1.62    3.3
  ///
  /// The angle rings put their inserted points 1.2-2.1 times farther from S (their triangles p q
  /// r are larger: the ring reaches across the gaps the k nearest leave, the paper's Figure 1),
  /// but cover S better (cover 8-54 % lower than the nearest rings', its 95th percentile 16-67 %
  /// lower) and spread the points more evenly (1.43-1.62 against 1.46-2.20): the k nearest keep
  /// inserting where points already crowd (at factor 4 the median spacing of their result is
  /// 0.65-0.67 of the angle rings'), and on the random sampling of Figure 11 they leave its holes
  /// open (95th percentile of cover 2.2e-2, the input's 2.4e-2; angle rings 7.2e-3). rms + cover
  /// is lower with the angle rings in six of the seven cases (armadillo at 2: +1.5 %). They take
  /// 1.3-1.8 times the CPU time. Refinement is to fill the surface: the angle rings are the
  /// default. (The loop before both kinds: the nearest rings' rms and cover within 1 %, spread
  /// within 4 %, 2.0-3.3 times their CPU time.)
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
