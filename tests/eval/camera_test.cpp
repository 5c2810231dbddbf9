#include "eval/camera.h"

#include "pointcloud/progress.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pf::eval {
namespace {

// Double-precision rotations and projections: exact up to a few ulps of unit quantities.
constexpr double kExact = 1e-12;
// Pixel coordinates after a round trip through a ray, in pixels.
constexpr double kPixelExact = 1e-9;

pointcloud::BoundingBox unitBox() {
  pointcloud::BoundingBox box;
  box.min = Eigen::Vector3d(-1, -2, 0);
  box.max = Eigen::Vector3d(3, 1, 2);
  return box;
}

TEST(Camera, LookAtIsARotationFacingTheTarget) {
  const auto k = pointcloud::pinholeFromFov(64, 48, 40.0);
  const Camera c = lookAt({1, 2, 3}, {0, 0, 0}, Eigen::Vector3d::UnitY(), k);
  EXPECT_NEAR((c.rotation.transpose() * c.rotation - Eigen::Matrix3d::Identity()).norm(), 0.0,
              kExact);
  EXPECT_NEAR(c.rotation.determinant(), 1.0, kExact);
  EXPECT_NEAR((c.forward() - (-Eigen::Vector3d(1, 2, 3).normalized())).norm(), 0.0, kExact);
  // Up shows upwards: the camera's y axis has a positive world-y component.
  EXPECT_GT(c.rotation.col(1).y(), 0.0);
}

TEST(Camera, RayParameterIsTheZDepth) {
  const auto k = pointcloud::pinholeFromFov(64, 48, 50.0);
  const Camera c = lookAt({0, 0, 5}, {0, 0, 0}, Eigen::Vector3d::UnitY(), k);
  for (double u : {0.0, 10.5, 63.0}) {
    for (double v : {0.0, 20.25, 47.0}) {
      const double depth = 3.7;
      const Eigen::Vector3d world = c.position + depth * c.rayDirection(u, v);
      const Eigen::Vector3d local = c.cameraToWorld().inverse() * world;
      const Eigen::Vector3d pixel = pointcloud::scannerToPixel(k, local);
      EXPECT_NEAR(pixel.x(), u, kPixelExact);
      EXPECT_NEAR(pixel.y(), v, kPixelExact);
      EXPECT_NEAR(pixel.z(), depth, kExact);
    }
  }
}

TEST(Camera, LookAtRejectsDegenerateInput) {
  const auto k = pointcloud::pinholeFromFov(8, 8, 40.0);
  EXPECT_THROW(lookAt({1, 1, 1}, {1, 1, 1}, Eigen::Vector3d::UnitY(), k), InputError);
  EXPECT_THROW(lookAt({0, 5, 0}, {0, 0, 0}, Eigen::Vector3d::UnitY(), k), InputError);
}

TEST(Camera, OrbitCamerasSeeTheWholeBoxFromEqualDistances) {
  OrbitOptions o;
  o.views = 8;
  o.topAndBottom = true;
  o.width = 120;
  o.height = 80;
  const auto box = unitBox();
  const auto cameras = orbitCameras(box, o);
  ASSERT_EQ(cameras.size(), 10u);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  const double distance = (cameras[0].position - centre).norm();
  for (const Camera& c : cameras) {
    EXPECT_NEAR((c.position - centre).norm(), distance, 1e-9 * distance);
    // The centre projects to the principal point.
    const Eigen::Vector3d p =
        pointcloud::scannerToPixel(c.intrinsics, c.cameraToWorld().inverse() * centre);
    EXPECT_NEAR(p.x(), c.intrinsics.cx, kPixelExact);
    EXPECT_NEAR(p.y(), c.intrinsics.cy, kPixelExact);
    // Every corner of the box is inside the image.
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d q((corner & 1) ? box.max.x() : box.min.x(),
                              (corner & 2) ? box.max.y() : box.min.y(),
                              (corner & 4) ? box.max.z() : box.min.z());
      const Eigen::Vector3d px =
          pointcloud::scannerToPixel(c.intrinsics, c.cameraToWorld().inverse() * q);
      EXPECT_GT(px.z(), 0.0);
      EXPECT_GE(px.x(), 0.0);
      EXPECT_LE(px.x(), o.width - 1.0);
      EXPECT_GE(px.y(), 0.0);
      EXPECT_LE(px.y(), o.height - 1.0);
    }
  }
  // Ring cameras sit elevationDeg above the equator; the last two look straight down and up.
  const double sinElevation = (cameras[0].position - centre).normalized().dot(o.up);
  EXPECT_NEAR(sinElevation, std::sin(o.elevationDeg * 3.14159265358979323846 / 180.0), kExact);
  EXPECT_NEAR(cameras[8].forward().dot(o.up), -1.0, kExact);
  EXPECT_NEAR(cameras[9].forward().dot(o.up), 1.0, kExact);
}

TEST(Camera, OrbitCamerasAreRepeatableAndCoverAllAzimuths) {
  OrbitOptions o;
  o.views = 4;
  const auto a = orbitCameras(unitBox(), o), b = orbitCameras(unitBox(), o);
  ASSERT_EQ(a.size(), 4u);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position, b[i].position);
    EXPECT_EQ(a[i].rotation, b[i].rotation);
    Eigen::Vector3d f = a[i].forward();
    f -= f.dot(o.up) * o.up;
    sum += f.normalized();
  }
  // Evenly spaced azimuths cancel.
  EXPECT_NEAR(sum.norm(), 0.0, 1e-9);
}

TEST(Camera, OrbitCamerasOfAPointAndOfNothing) {
  OrbitOptions o;
  pointcloud::BoundingBox point;
  point.min = point.max = Eigen::Vector3d(1, 2, 3);
  const auto cameras = orbitCameras(point, o);
  ASSERT_EQ(cameras.size(), 8u);
  for (const Camera& c : cameras) EXPECT_TRUE(c.position.allFinite());
  EXPECT_THROW(orbitCameras(pointcloud::BoundingBox{}, o), InputError);
  o.views = 0;
  EXPECT_THROW(orbitCameras(point, o), InputError);
}

}  // namespace
}  // namespace pf::eval
