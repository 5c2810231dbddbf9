#pragma once
// A virtual range scanner: a mesh scanned from viewpoints around it into pinhole range
// images (Embree), with noise along the ray and dropouts at grazing angles, written as
// Stanford-style range-grid PLY files with true and perturbed poses (issue 6).

#include "eval/camera.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/range_image.h"

#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::eval {

/// How to scan.
struct ScanOptions {
  int views = 8;                                  ///< viewpoints on a ring around the up axis
  int width = 640;                                ///< pixels
  int height = 480;                               ///< pixels
  double verticalFovDeg = 40.0;                   ///< degrees
  double elevationDeg = 15.0;                     ///< ring height above the equator, degrees
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  ///< the object's up axis
  double noiseSigma = 0.0;  ///< Gaussian noise along the ray, model units (standard deviation)
  /// A pixel whose ray meets the surface at |cos(angle to the normal)| below this returns
  /// nothing, as real scanners lose grazing returns.
  double grazingCos = 0.1;
  /// Outliers, as a fraction of each view's returns: that many pixels chosen uniformly over
  /// the whole image return a depth drawn uniformly between the nearest and the farthest depth
  /// the object can have (the view frustum around it), replacing a true return where there was
  /// one. 0 = none.
  double outlierFraction = 0.0;
  /// Missing data, as a fraction of each view's returns: discs of pixels (radius
  /// dropoutPatchRadius of the image width) centred on random returns lose their returns until
  /// at least this fraction is gone, as dark or shiny patches lose them on real scanners. 0 = none.
  double dropoutFraction = 0.0;
  double dropoutPatchRadius = 0.04;  ///< radius of a missing patch, fraction of the image width
  /// Non-uniform density in [0, 1]: a return is kept with probability 1 - F (1 - s), where
  /// s = cos(incidence) (d_near / d)^2 is the relative sampling density a scanner gives a
  /// surface at depth d and incidence angle (d_near: the view's nearest return), so F = 1
  /// thins returns in proportion to that density and F = 0 keeps every return.
  double densityFalloff = 0.0;
  double poseErrorDeg = 0.0;  ///< rotation of each perturbed pose, degrees, about a random axis
  double poseErrorMm = 0.0;   ///< translation of each perturbed pose, millimetres, random direction
  /// Model units per millimetre, for poseErrorMm: 0.001 takes model units as metres, as the
  /// Stanford scans are.
  double unitsPerMm = 0.001;
  std::uint64_t seed = 1;  ///< noise and pose perturbations
  int threads = 0;         ///< 0 = all cores
  ProgressCallback progress;
};

/// One view of a scan.
struct ScanView {
  Camera camera;                 ///< where the scanner stood
  pointcloud::DepthImage depth;  ///< z-depths with noise and dropouts, row 0 at the top
  /// The points in the scanner frame (x right, y up, looking along -z) with a range grid,
  /// row 0 at the bottom (pointcloud::depthToPointCloud).
  pointcloud::PointCloud cloud;
  Eigen::Isometry3d truePose;        ///< scanner frame → mesh frame: p_mesh = truePose * p
  Eigen::Isometry3d perturbedPose;   ///< truePose moved by the pose error about the box centre
  std::size_t outliers = 0;          ///< pixels given an outlier depth
  std::size_t droppedInPatches = 0;  ///< true returns removed by the missing-data patches
  std::size_t thinned = 0;           ///< true returns removed by the density falloff
};

/// What a scan produced.
struct ScanResult {
  std::vector<ScanView> views;
  std::size_t points = 0;  ///< over all views
  /// Model units per step of the 16-bit depth PNGs: a 1-2-5 value so the farthest possible
  /// depth (camera distance + bounding radius) fits in 65535 steps.
  double depthUnitsPerStep = 0.0;
  /// The options that made it (artifacts, views, size, seed), written beside the scans.
  ScanOptions options;
};

/// Scans `mesh` from options.views viewpoints (orbitCameras of the mesh's bounding box).
/// Throws InputError when the mesh has no faces or an option is out of range (views < 1,
/// non-positive size, negative noise or pose error, grazingCos outside [0, 1), an outlier or
/// dropout fraction outside [0, 1), a density falloff outside [0, 1]). Every artifact draws
/// from a generator of its own, so that switching one on leaves the others' draws unchanged.
ScanResult scanMesh(const pointcloud::TriangleMesh& mesh, const ScanOptions& options);

/// A Stanford `.conf` line for a scan → common-frame pose: `bmesh FILE tx ty tz qx qy qz qw`,
/// scalar-last quaternion q with p_common = R(q)^T p + t (the Stanford convention).
std::string confLine(const std::string& file, const Eigen::Isometry3d& pose);

/// Writes a scan into `dir` (created if missing): per view `scan_NNN.ply` (range-grid PLY
/// in the scanner frame, obj_info num_cols / num_rows and the pointfan_pinhole comment),
/// `scan_NNN-depth.png` (16-bit z-depth, result.depthUnitsPerStep model units per step, 0 =
/// no return), `scan_NNN.json` (intrinsics, depth scale, true pose as 16 numbers row-major,
/// and the OpenCV-convention world → camera extrinsic for TSDF integration), then
/// `truth.conf` (true poses), `scans.conf` (perturbed poses) and `scans.json` beside it (the
/// scanner's settings and artifacts, and per view what each artifact did). Every file is
/// written atomically. Returns the paths written.
std::vector<std::filesystem::path> writeScanFolder(const ScanResult& result,
                                                   const std::filesystem::path& dir);

}  // namespace pf::eval
