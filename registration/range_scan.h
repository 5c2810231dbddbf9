#pragma once
// A range scan: one view of an object, its points in the scanner's frame and its pose.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <filesystem>
#include <vector>

namespace pf::registration {

/// One view. `cloud` is in the scan's own frame (the scanner at its origin), carries the
/// range grid where the scan came as a range image, and normals once scanNormals ran.
struct RangeScan {
  std::filesystem::path file;  ///< where it was read from (may be empty)
  pointcloud::PointCloud cloud;
  /// Scan frame → common frame (4x4 rigid, model units): p_common = pose * p_scan.
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
};

/// The scanner position in the common frame: the pose applied to the scan frame's origin.
Eigen::Vector3d scannerPosition(const RangeScan& scan);

/// Options of scanNormals.
struct ScanNormalOptions {
  /// A grid edge longer than this many times the median grid edge is a depth jump, not a
  /// surface edge (unitless).
  double maxEdgeFactor = 4.0;
  int pcaNeighbours = 10;  ///< k of the PCA fallback
  int threads = 0;         ///< 0 = all cores
};

/// Unit normals of a scan, oriented towards `viewpoint` (scan-frame units; the scanner sits
/// at the origin of the scan frame). With a range grid, the normal of a point is the sum of
/// the cross products of its grid neighbours taken in turn (right, up, left, down), edges
/// longer than maxEdgeFactor × the median grid edge skipped; points with no such pair, and
/// every point of a cloud without a grid, get the PCA normal of their k nearest points
/// (smallest eigenvector of the covariance). Points with no neighbour at all get +z towards
/// the viewpoint. Empty for an empty cloud.
std::vector<Eigen::Vector3f> scanNormals(const pointcloud::PointCloud& cloud,
                                         const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero(),
                                         const ScanNormalOptions& options = {});

/// Per point, 1 when it lies on the border of its range grid: a 4-neighbour pixel is empty,
/// off the image, or across a depth jump (a grid edge longer than maxEdgeFactor × the median
/// grid edge, as scanNormals). Points where the scan stops are where a partial overlap
/// ends, so ICP rejects pairs that end on them (Turk & Levoy 1994, "Zippered polygon meshes",
/// Section 3.2). Empty when the cloud has no valid range grid.
std::vector<std::uint8_t> scanBoundary(const pointcloud::PointCloud& cloud,
                                       const ScanNormalOptions& options = {});

/// Reads a scan file (any format readPointCloud takes), keeps its range grid, sets `pose`,
/// and computes scanNormals towards the scan-frame origin unless the file has normals.
/// Throws InputError as readPointCloud does, and for a file with no points.
RangeScan loadScan(const std::filesystem::path& path,
                   const Eigen::Matrix4d& pose = Eigen::Matrix4d::Identity(),
                   const ScanNormalOptions& options = {});

/// Every scan of a .conf file (pointcloud::readConf), loaded with its pose.
std::vector<RangeScan> loadConfScans(const std::filesystem::path& confPath,
                                     const ScanNormalOptions& options = {});

/// Applies a rigid 4x4 `transform` to positions (and rotates normals).
void transformCloud(pointcloud::PointCloud& cloud, const Eigen::Matrix4d& transform);

}  // namespace pf::registration
