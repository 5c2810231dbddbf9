#pragma once
// Cameras for rendering and scanning: pinhole cameras placed on an orbit around a bounding
// box, the same for every candidate of a comparison.

#include "pointcloud/point_cloud.h"
#include "pointcloud/range_image.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace pf::eval {

/// A pinhole camera. Its frame is the scanner frame of pointcloud/range_image.h (x right,
/// y up, looking along -z); `cameraToWorld` maps camera-frame points to the world:
/// p_world = rotation * p_camera + position.
struct Camera {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      ///< eye, world units
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< columns: camera x, y, z in world
  pointcloud::PinholeIntrinsics intrinsics;

  /// World direction of the ray through pixel (u, v), scaled so that a ray parameter t is the
  /// z-depth of the point it reaches (its camera-frame z component is -1).
  Eigen::Vector3d rayDirection(double u, double v) const;
  /// The camera-to-world rigid motion (the scan → common-frame pose of a scan taken by it).
  Eigen::Isometry3d cameraToWorld() const;
  /// The unit viewing direction (camera -z) in the world.
  Eigen::Vector3d forward() const { return -rotation.col(2); }
};

/// A camera at `eye` looking at `target` with `up` showing upwards in the image. Throws
/// InputError when eye == target or up is parallel to the viewing direction.
Camera lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
              const pointcloud::PinholeIntrinsics& intrinsics);

/// Where orbit cameras go.
struct OrbitOptions {
  int views = 8;                 ///< cameras on the ring around the up axis
  bool topAndBottom = false;     ///< add one camera looking down and one looking up
  double elevationDeg = 15.0;    ///< ring height above the equator, degrees
  double verticalFovDeg = 40.0;  ///< degrees
  double margin = 1.15;          ///< the bounding sphere fills 1 / margin of the smaller image side
  int width = 512;               ///< pixels
  int height = 512;              ///< pixels
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  ///< the object's up axis (the Stanford scans: +y)
};

/// `views` cameras evenly spaced in azimuth on a ring `elevationDeg` above the equator of
/// the box's bounding sphere, looking at its centre from the distance at which the sphere
/// fits in the view (times `margin`), then optionally top and bottom. Deterministic: the same
/// box gives the same cameras. Throws InputError for an empty box or views < 1.
std::vector<Camera> orbitCameras(const pointcloud::BoundingBox& box, const OrbitOptions& options);

/// The fixed light rig, in the camera frame (so every view is lit alike): unit directions
/// towards the lights and their intensities. A key light above left, a fill light at the right
/// and a weak headlight.
struct Light {
  Eigen::Vector3f direction;  ///< towards the light, camera frame, unit
  float intensity;            ///< diffuse and specular weight
};
std::vector<Light> defaultLightRig();

}  // namespace pf::eval
