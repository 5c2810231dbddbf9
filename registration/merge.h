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
  /// Linsen 2001, Section 5.1 (pointcloud/reduction.h with a mask): the overlap points of least
  /// information are deleted until the overlap holds as many points as one scan would there.
  Information,
  /// Greedy spacing-based thinning: overlap points, in scan order, are kept when no kept
  /// overlap point lies within thinningRadius spacings.
  Thinning,
};

/// Options of mergeScans.
struct MergeOptions {
  double spacing = 0.0;          ///< single-scan spacing, model units; 0 = median of the scans' spacings
  double overlapDistance = 1.5;  ///< a point is in the overlap when another scan has a point
                                 ///< this close, spacings
  bool smoothOverlap = true;     ///< smooth the overlap (Section 4 geometric operator, masked)
  bool reduceOverlap = true;     ///< reduce the overlap to the single-scan density
  OverlapReduction reduction = OverlapReduction::Thinning;
  double thinningRadius = 0.8;   ///< Thinning: smallest distance of kept overlap points, spacings
  int smoothingIterations = 2;   ///< lambda|mu iterations of the overlap smoothing
  int threads = 0;               ///< 0 = all cores; results do not depend on it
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
  double secondsMerge = 0.0;      ///< transforming, concatenating, finding the overlap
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
