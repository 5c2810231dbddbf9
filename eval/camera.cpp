#include "eval/camera.h"

#include "pointcloud/progress.h"

#include <algorithm>
#include <cmath>

namespace pf::eval {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Eigen::Vector3d Camera::rayDirection(double u, double v) const {
  const Eigen::Vector3d local = pointcloud::pixelToScanner(intrinsics, u, v, 1.0);
  return rotation * local;
}

Eigen::Isometry3d Camera::cameraToWorld() const {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rotation;
  pose.translation() = position;
  return pose;
}

Camera lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
              const pointcloud::PinholeIntrinsics& intrinsics) {
  const Eigen::Vector3d view = target - eye;
  if (!(view.norm() > 0.0)) throw InputError("camera: eye and target coincide");
  const Eigen::Vector3d z = -view.normalized();
  Eigen::Vector3d x = up.cross(z);
  if (!(x.norm() > 1e-9 * up.norm())) throw InputError("camera: up is parallel to the view");
  x.normalize();
  Camera camera;
  camera.position = eye;
  camera.rotation.col(0) = x;
  camera.rotation.col(1) = z.cross(x);
  camera.rotation.col(2) = z;
  camera.intrinsics = intrinsics;
  return camera;
}

std::vector<Camera> orbitCameras(const pointcloud::BoundingBox& box, const OrbitOptions& o) {
  if (box.empty()) throw InputError("cameras: the bounding box is empty (no points)");
  if (o.views < 1) throw InputError("cameras: views " + std::to_string(o.views) + " < 1");
  const auto intrinsics = pointcloud::pinholeFromFov(o.width, o.height, o.verticalFovDeg);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  // A degenerate box (one point) still needs a finite distance.
  const double radius = std::max(0.5 * box.diagonal().norm(), 1e-6);
  // The sphere must fit the narrower of the two fields of view.
  const double halfFovY = std::atan(0.5 * o.height / intrinsics.fy);
  const double halfFovX = std::atan(0.5 * o.width / intrinsics.fx);
  const double distance = o.margin * radius / std::sin(std::min(halfFovX, halfFovY));

  const Eigen::Vector3d up = o.up.normalized();
  // Any axis orthogonal to up starts the ring.
  Eigen::Vector3d a = up.unitOrthogonal();
  const Eigen::Vector3d b = up.cross(a);
  const double elevation = o.elevationDeg * kPi / 180.0;
  std::vector<Camera> cameras;
  for (int i = 0; i < o.views; ++i) {
    const double azimuth = 2.0 * kPi * i / o.views;
    const Eigen::Vector3d dir =
        std::cos(elevation) * (std::cos(azimuth) * a + std::sin(azimuth) * b) +
        std::sin(elevation) * up;
    cameras.push_back(lookAt(centre + distance * dir, centre, up, intrinsics));
  }
  if (o.topAndBottom) {
    cameras.push_back(lookAt(centre + distance * up, centre, -a, intrinsics));
    cameras.push_back(lookAt(centre - distance * up, centre, a, intrinsics));
  }
  return cameras;
}

std::vector<Light> defaultLightRig() {
  return {{Eigen::Vector3f(-0.45f, 0.6f, 0.66f).normalized(), 0.65f},
          {Eigen::Vector3f(0.7f, 0.1f, 0.7f).normalized(), 0.25f},
          {Eigen::Vector3f(0.0f, 0.0f, 1.0f), 0.15f}};
}

}  // namespace pf::eval
