#pragma once
// Range images: a pinhole depth image and its conversion to and from a PointCloud with a
// RangeGrid in the scanner frame (the Stanford scans' layout), and the PLY comment line that
// records the intrinsics in a scan's file. Core data only: no OpenCV, no Embree.

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// Pinhole intrinsics in the image convention: pixel (u, v) has its centre at integer
/// coordinates, u = column counted from the left, v = row counted from the top; fx, fy are
/// focal lengths in pixels and (cx, cy) the principal point in pixels (the OpenCV / Open3D
/// convention, so a depth PNG and these four numbers feed a TSDF integrator unchanged).
struct PinholeIntrinsics {
  int width = 0;    ///< pixels
  int height = 0;   ///< pixels
  double fx = 0.0;  ///< pixels
  double fy = 0.0;  ///< pixels
  double cx = 0.0;  ///< pixels
  double cy = 0.0;  ///< pixels

  bool valid() const { return width > 0 && height > 0 && fx > 0.0 && fy > 0.0; }
};

/// Square-pixel intrinsics of a `width` x `height` image with vertical field of view
/// `verticalFovDeg` (degrees) and the principal point at the image centre. Throws InputError
/// for a non-positive size or a field of view outside (0, 180).
PinholeIntrinsics pinholeFromFov(int width, int height, double verticalFovDeg);

/// A depth image: `intrinsics.width` x `intrinsics.height` z-depths (distance along the
/// optical axis, model units), row-major with row 0 at the top; 0 (or a non-finite value)
/// where the scanner saw nothing.
struct DepthImage {
  PinholeIntrinsics intrinsics;
  std::vector<float> depth;

  float at(int u, int v) const { return depth[std::size_t(v) * intrinsics.width + u]; }
};

/// The scanner frame used for range-grid point clouds: x to the right, y up, the scanner looks
/// along -z (so seen points have z < 0), as in the Stanford scans, whose range-grid row grows
/// with +y. This is the point of pixel (u, v) at z-depth `depth` in that frame.
Eigen::Vector3d pixelToScanner(const PinholeIntrinsics& intrinsics, double u, double v,
                               double depth);

/// The pixel (u, v) and z-depth of scanner-frame point `p` (inverse of pixelToScanner);
/// depth <= 0 means the point lies behind the scanner.
Eigen::Vector3d scannerToPixel(const PinholeIntrinsics& intrinsics, const Eigen::Vector3d& p);

/// The points of `image` in the scanner frame (pixelToScanner), with a RangeGrid of
/// height rows x width cols whose row 0 is the image's bottom row, and the points stored in
/// pixel order of that grid (row 0 first), as the Stanford scans store them. `scanners` holds
/// the origin (the scanner position). Throws InputError when the depth size does not match
/// the intrinsics or the intrinsics are invalid.
PointCloud depthToPointCloud(const DepthImage& image);

/// The depth image of a range-grid cloud in the scanner frame (inverse of depthToPointCloud):
/// each grid pixel gets its point's z-depth, -z. Throws InputError when the cloud has no
/// range grid, the grid's size differs from the intrinsics, or a pixel names a missing point.
DepthImage pointCloudToDepth(const PointCloud& cloud, const PinholeIntrinsics& intrinsics);

/// The PLY comment text recording the intrinsics: `pointfan_pinhole fx fy cx cy` (full
/// double precision). Width and height are the range grid's num_cols and num_rows.
std::string formatPinholeComment(const PinholeIntrinsics& intrinsics);

/// Parses one header line: "pointfan_pinhole fx fy cx cy", with or without a leading
/// "comment ". Returns nullopt for any other line; throws InputError quoting the line when it
/// starts with pointfan_pinhole but does not hold four finite numbers with fx, fy > 0.
/// `width` and `height` are copied into the result.
std::optional<PinholeIntrinsics> parsePinholeComment(const std::string& line, int width,
                                                     int height);

/// The intrinsics recorded among a PLY file's `comments` (ReadResult::comments) for a cloud
/// with range grid `grid`; nullopt when no pointfan_pinhole line is there.
std::optional<PinholeIntrinsics> findPinhole(const std::vector<std::string>& comments,
                                             const RangeGrid& grid);

}  // namespace pf::pointcloud
