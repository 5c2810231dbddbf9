#pragma once
// Depth images on disk: a 16-bit PNG or a 32-bit float EXR (OpenCV) with a JSON sidecar
// holding the intrinsics, the depth scale and the pose. The virtual scanner (`pointfan scan`)
// writes this format; the TSDF baseline reads it.

#include "pointcloud/range_image.h"
#include "registration/range_scan.h"

#include <Eigen/Core>

#include <filesystem>

namespace pf::registration {

/// A depth image with what is needed to turn it into points in the common frame.
///
/// Sidecar JSON, as the virtual scanner (eval/range_scanner.h) writes it: `{"depth_png":
/// IMAGE, "depth_scale": S, "intrinsics": {"width": W, "height": H, "fx": .., "fy": .., "cx":
/// .., "cy": ..}, "pose": [16 numbers, row-major]}`; the intrinsics may also stand at the top
/// level. A pixel value v stands for the z-depth v × S model units (S = 0.001 for millimetre
/// steps of a scene in metres); v = 0 means no depth. `pose` maps the scanner frame of
/// pointcloud/range_image.h (x right, y up, looking along -z) to the common frame.
struct DepthImageFile {
  pointcloud::DepthImage image;  ///< depths in model units, row 0 at the top
  double depthScale = 0.001;     ///< model units per pixel step
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
};

/// The sidecar of an image: `<stem>.json` beside it, or, for `<name>-depth.png` (the scanner's
/// naming), `<name>.json` when that one exists.
std::filesystem::path depthSidecarPath(const std::filesystem::path& image);

/// Reads a depth image and its sidecar; `path` is the image (.png: 16-bit unsigned, one
/// channel; .exr: 32-bit float, one channel) or the sidecar (.json, whose `depth_png` names
/// the image relative to its folder). Throws InputError naming the file for a missing or
/// unreadable file, a wrong pixel type, a sidecar key that is missing or not a number, a size
/// that differs from the image, a non-positive depth_scale or focal length, or a pose that is
/// not 16 finite numbers.
DepthImageFile readDepthImage(const std::filesystem::path& path);

/// Writes the image (by extension, .png or .exr) and its sidecar `<stem>.json`, each
/// atomically. PNG values are depth / depthScale rounded to the nearest integer; a depth that
/// does not fit 16 bits is an InputError naming the pixel. Throws InputError for another
/// extension.
void writeDepthImage(const std::filesystem::path& image, const DepthImageFile& depth);

/// The scan of a depth image: points in the scanner frame with their range grid
/// (pointcloud::depthToPointCloud), the file's pose, normals from the range grid.
RangeScan depthImageToScan(const DepthImageFile& depth, const ScanNormalOptions& options = {});

}  // namespace pf::registration
