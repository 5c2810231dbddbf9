// open3d-tsdf: volumetric integration of range images (Curless & Levoy 1996) with Open3D's
// ScalableTSDFVolume, contoured by marching cubes.

#include "baselines/methods.h"
#include "baselines/open3d_adapter.h"

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace pf::baselines::detail {

namespace {

// Open3D's volume unit: 16^3 voxels (its default), allocated only near observed depths.
constexpr int kVolumeUnitResolution = 16;

// A scanner frame looking along -z (as OpenGL cameras do) is turned into Open3D's +z one by
// this half turn about x; it is its own inverse.
Eigen::Matrix4d halfTurnAboutX() {
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(1, 1) = -1;
  f(2, 2) = -1;
  return f;
}

struct DepthImage {
  open3d::geometry::Image depth;
  Eigen::Matrix4d cameraToWorld;
  std::size_t splatted = 0;
  std::size_t outside = 0;
};

// Each point's depth goes to the pixel it projects to under the scan's intrinsics, so that the
// image and the intrinsics agree whatever row order the scan's grid used; the nearest depth
// wins where two points meet.
DepthImage depthImage(const RangeScan& scan) {
  const pointcloud::PinholeIntrinsics& k = *scan.intrinsics;
  std::vector<double> z;
  z.reserve(scan.cloud.size());
  for (const auto& p : scan.cloud.positions) z.push_back(p.z());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  const bool flip = z[z.size() / 2] < 0;

  DepthImage out;
  out.cameraToWorld = flip ? Eigen::Matrix4d(scan.pose * halfTurnAboutX()) : scan.pose;
  out.depth.Prepare(k.width, k.height, 1, 4);
  float* data = out.depth.PointerAs<float>();
  std::fill(data, data + std::size_t(k.width) * k.height, 0.0f);
  for (const auto& position : scan.cloud.positions) {
    const Eigen::Vector3d p =
        flip ? Eigen::Vector3d(position.x(), -position.y(), -position.z()) : position;
    if (!(p.z() > 0)) {
      ++out.outside;
      continue;
    }
    const long u = std::lround(k.fx * p.x() / p.z() + k.cx);
    const long v = std::lround(k.fy * p.y() / p.z() + k.cy);
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) {
      ++out.outside;
      continue;
    }
    float& d = data[std::size_t(v) * k.width + u];
    if (d == 0.0f || p.z() < d) d = static_cast<float>(p.z());
    ++out.splatted;
  }
  return out;
}

}  // namespace

void runOpen3dTsdf(const std::vector<RangeScan>& scans, double spacing,
                   const ReconstructionOptions& options, ReconstructionResult& result) {
  const double voxel =
      derivedLength(options.tsdfVoxel, options.tsdfVoxelSpacings, spacing, "tsdfVoxel");
  if (!(options.tsdfTruncationVoxels > 0)) {
    throw InputError("tsdfTruncationVoxels: must be positive, got " +
                     std::to_string(options.tsdfTruncationVoxels));
  }
  const double truncation = options.tsdfTruncationVoxels * voxel;

  if (options.tsdfDepthStride < 1)
    throw InputError("tsdfDepthStride: must be at least 1, got " +
                     std::to_string(options.tsdfDepthStride));

  const QuietOpen3d quiet;
  auto library = libraryStep(result, "tsdf_integration");
  open3d::pipelines::integration::ScalableTSDFVolume volume(
      voxel, truncation, open3d::pipelines::integration::TSDFVolumeColorType::NoColor,
      kVolumeUnitResolution, options.tsdfDepthStride);
  library.stop();
  std::size_t outside = 0;
  for (std::size_t s = 0; s < scans.size(); ++s) {
    reportProgress(options.progress, "tsdf integration", double(s) / double(scans.size()));
    const RangeScan& scan = scans[s];
    const pointcloud::PinholeIntrinsics& k = *scan.intrinsics;
    auto convert = conversionStep(result);
    DepthImage image = depthImage(scan);
    outside += image.outside;
    open3d::geometry::RGBDImage rgbd;
    rgbd.depth_ = std::move(image.depth);
    convert.stop();
    auto integrate = libraryStep(result, "tsdf_integration");
    const open3d::camera::PinholeCameraIntrinsic intrinsic(k.width, k.height, k.fx, k.fy, k.cx,
                                                           k.cy);
    volume.Integrate(rgbd, intrinsic, image.cameraToWorld.inverse());
  }
  reportProgress(options.progress, "tsdf integration", 1.0);
  if (outside > 0) {
    result.warnings.push_back("open3d-tsdf: " + std::to_string(outside) +
                              " points project outside their range image and were left out");
  }

  reportProgress(options.progress, "marching cubes", 0.0);
  auto extract = libraryStep(result, "marching_cubes");
  auto mesh = volume.ExtractTriangleMesh();
  extract.stop();
  reportProgress(options.progress, "marching cubes", 1.0);

  result.parameters["tsdf_voxel"] = voxel;
  result.parameters["tsdf_voxel_spacings"] = voxel / spacing;
  result.parameters["tsdf_truncation"] = truncation;
  result.parameters["tsdf_volume_unit_resolution"] = kVolumeUnitResolution;
  result.parameters["tsdf_depth_sampling_stride"] = options.tsdfDepthStride;
  result.parameters["tsdf_points_outside_images"] = static_cast<double>(outside);
  result.parameters["weld_tolerance"] = 1e-3 * voxel;
  const auto convertBack = conversionStep(result);
  if (mesh) result.mesh = fromOpen3d(*mesh);
  mesh.reset();
}

}  // namespace pf::baselines::detail
