#pragma once
// Merging registered scans into one cloud: the overlap regions (points seen by more than one
// scan) are smoothed with the paper's geometric operator and reduced to the density of the
// single-scan regions, so that the merged cloud has no double layers and no density jumps.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/smoothing.h"
#include "registration/range_scan.h"

#include <cstddef>
#include <string>
#include <vector>

namespace pf::registration {

/// How the overlap is thinned to the single-scan density.
enum class OverlapReduction {
  /// Linsen 2001, Section 5.1 (pointcloud/reduction.h, masked to the overlap, rings over both
  /// scans' points): the overlap point of least information content M is deleted first, among
  /// the points that are redundant - a ring member closer than r (ReductionOptions::
  /// redundancyRadius) - with r raised in grades (kRedundancyGrades of the single-scan spacing)
  /// so that the closest pairs go first; it stops at the first deletion after which the
  /// overlap's median nearest-neighbour distance reaches the single scans' spacing there. Why
  /// the grades: M alone does not single out cross-scan twins. M_d sums the squared distances
  /// of all k ring members, so a twin at distance ~0 lowers it by one k-th at most, and a
  /// lattice of intact pairs has a larger M_d than a single lattice of the same density (k = 8:
  /// 14 s^2 against 12 s^2, pinned by a test): least-M-first alone evens out ring sizes, not
  /// nearest distances, and left the overlap at 0.36x the single-scan spacing. With
  /// smoothOverlap the overlap is smoothed once more after this reduction (merge.cpp: why).
  Information,
  /// Greedy spacing-based thinning: overlap points, in scan order, are kept when no kept
  /// overlap point lies within thinningRadius spacings.
  Thinning,
};

/// The redundancy radii of OverlapReduction::Information, in single-scan spacings, in order.
inline constexpr double kRedundancyGrades[] = {0.25, 0.5, 0.75, 1.0};

/// Options of mergeScans.
struct MergeOptions {
  double spacing = 0.0;  ///< single-scan spacing, model units; 0 = median of the scans' spacings
  double overlapDistance = 1.5;  ///< a point is in the overlap when another scan has a point
                                 ///< this close, spacings
  bool smoothOverlap = true;     ///< smooth the overlap (Section 4 geometric operator, masked)
  bool reduceOverlap = true;     ///< reduce the overlap to the single-scan density
  OverlapReduction reduction = OverlapReduction::Information;  ///< the paper's, by default
  double thinningRadius = 0.8;  ///< Thinning: smallest distance of kept overlap points, spacings
  int smoothingIterations = 2;  ///< lambda|mu iterations of the overlap smoothing
  int threads = 0;              ///< 0 = all cores; results do not depend on it
  ProgressCallback progress;
};

/// What mergeScans did.
struct MergeResult {
  /// The merged cloud in the frame of the first scan: positions, normals (when every scan has
  /// them), colours (when every scan has them), scalars every scan has, scanIds (index of the
  /// scan each point came from) and scanners (each scan's scanner position, that frame).
  pointcloud::PointCloud cloud;
  std::vector<bool> overlap;      ///< per point of `cloud`: whether it lies in the overlap
  std::size_t pointsIn = 0;       ///< points of all scans together
  std::size_t pointsOut = 0;      ///< points of the merged cloud
  std::size_t overlapPoints = 0;  ///< points in the overlap before the reduction
  double spacing = 0.0;           ///< the single-scan spacing used, model units
  /// Median nearest-neighbour distance of the overlap points, among all points, before and
  /// after the reduction (after = before without one), model units.
  double overlapSpacingBefore = 0.0;
  double overlapSpacingAfter = 0.0;
  /// The single scans' spacing in the overlap: median over the overlap points of the distance
  /// to the nearest point of the same scan (what one scan alone has there), model units.
  double singleScanSpacing = 0.0;
  std::size_t overlapPointsAfter = 0;  ///< overlap points left after the reduction
  /// singleScanEquivalent of the overlap: the points one scan would have put there.
  double singleScanPoints = 0.0;
  double secondsMerge = 0.0;  ///< transforming, concatenating, finding the overlap
  double secondsSmoothing = 0.0;
  double secondsReduction = 0.0;
};

/// Merges `scans` at their poses into the first scan's frame (Linsen 2001, Section 1's
/// pipeline: registration, then merging): concatenates them with their scan ids, marks the
/// overlap (overlapMask), smooths only there (smoothPointCloud with the mask; the rest is left
/// bit-identical) and reduces only there (OverlapReduction). Throws InputError for no scans,
/// an empty scan or scans whose spacing cannot be measured.
MergeResult mergeScans(const std::vector<RangeScan>& scans, const MergeOptions& options = {});

/// For a cloud with scanIds: true for every point that has a point of another scan within
/// `radius` (model units). A uniform grid of cells of that size, searched in the 27 cells
/// around each point; exact. Without scan ids, all false.
std::vector<bool> overlapMask(const pointcloud::PointCloud& cloud, double radius, int threads = 0);

/// Greedy thinning: the points with `candidates[i]` true, visited in index order, are kept when
/// no kept candidate lies within `radius` (model units); all other points are kept. Returns the
/// keep mask (for pointcloud::selectPoints).
std::vector<bool> thinPoints(const std::vector<Eigen::Vector3d>& positions,
                             const std::vector<bool>& candidates, double radius);

/// The number of points the overlap would hold if one scan had covered it: each overlap point
/// counts 1 / c, c = (points within `radius`) / (points of its own scan within `radius`).
double singleScanEquivalent(const pointcloud::PointCloud& cloud, const std::vector<bool>& overlap,
                            double radius, int threads = 0);

}  // namespace pf::registration
