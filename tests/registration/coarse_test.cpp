// registration/coarse.h: alignment from no pose (FPFH + SampleConsensusPrerejective + ICP).

#include "registration/coarse.h"

#include "pointcloud/conf.h"
#include "registration/range_scan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace pf::registration {
namespace {

using pointcloud::PointCloud;

constexpr double kDeg = M_PI / 180.0;

PointCloud bumpyTorus(std::size_t n) {
  PointCloud c = test::torus(n, 1.0, 0.35, 5);
  for (auto& p : c.positions) {
    const double phi = std::atan2(p.y(), p.x());
    const Eigen::Vector3d ring(std::cos(phi), std::sin(phi), 0.0);
    p = ring + (p - ring) * (1.0 + 0.2 * std::sin(3 * phi) + 0.1 * std::cos(5 * phi));
  }
  return c;
}

TEST(Coarse, FindsALargeMotionOfASyntheticSurface) {
  const PointCloud target = bumpyTorus(15000);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(70 * kDeg, Eigen::Vector3d(0.2, 0.3, 1).normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(0.4, -0.3, 0.2);
  PointCloud source = target;
  transformCloud(source, m);
  source.normals.clear();
  const CoarseResult r = alignCoarse(source, target);
  ASSERT_TRUE(r.found) << r.refined.reason;
  ASSERT_TRUE(r.refined.converged) << r.refined.reason;
  // The same points moved: ICP from the coarse pose ends at the exact inverse, to its
  // stopping criterion.
  EXPECT_LT(rotationAngle(r.refined.transform * m), 0.01 * kDeg);
  EXPECT_LT(translationLength(r.refined.transform * m), 1e-4);
}

TEST(Coarse, SameSeedSameResultWhateverTheThreadCount) {
  const PointCloud target = bumpyTorus(6000);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  PointCloud source = target;
  transformCloud(source, m);
  CoarseOptions one, two;
  one.threads = 1;
  two.threads = 2;
  one.seed = two.seed = 42;
  const CoarseResult a = alignCoarse(source, target, one);
  const CoarseResult b = alignCoarse(source, target, two);
  EXPECT_EQ(a.coarseTransform, b.coarseTransform);
  EXPECT_EQ(a.refined.transform, b.refined.transform);
  EXPECT_EQ(a.sourceFeatures, b.sourceFeatures);
}

TEST(Coarse, EmptyInputIsBadInput) {
  const PointCloud c = bumpyTorus(500);
  EXPECT_THROW(alignCoarse(PointCloud{}, c), InputError);
  EXPECT_THROW(alignCoarse(c, PointCloud{}), InputError);
}

TEST(Coarse, TooFewPointsForFeaturesIsNotConverged) {
  PointCloud tiny;
  tiny.positions = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)};
  const CoarseResult r = alignCoarse(tiny, tiny);
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.refined.converged);
  EXPECT_FALSE(r.refined.reason.empty());
}

// The acceptance case: neighbouring dragon scans (24 degrees apart on the turntable), from the
// identity, end within 1 degree and 2 mm of the relative pose their .conf gives.
TEST(Coarse, NeighbouringDragonScansFromNoPose) {
  PF_REQUIRE_DATA(conf, test::sharedData("stanford-dragon-stand/dragonStandRight.conf"));
  const pointcloud::Conf c = pointcloud::readConf(conf);
  ASSERT_GE(c.scans.size(), 3u);
  constexpr double kMaxRotation = 1.0 * kDeg;  // the conf poses themselves came from ICP
  constexpr double kMaxTranslation = 2e-3;     // 2 mm, a few point spacings of these scans
  for (std::size_t i = 0; i + 1 < 3; ++i) {
    const RangeScan target = loadScan(c.scans[i].file);
    const RangeScan source = loadScan(c.scans[i + 1].file);
    const CoarseResult r = alignCoarse(source.cloud, target.cloud);
    ASSERT_TRUE(r.found) << r.refined.reason;
    EXPECT_TRUE(r.refined.converged) << r.refined.reason;
    const Eigen::Matrix4d truth = c.scans[i].pose.inverse() * c.scans[i + 1].pose;
    const Eigen::Matrix4d error = truth.inverse() * r.refined.transform;
    EXPECT_LT(rotationAngle(error), kMaxRotation) << c.scans[i + 1].file;
    EXPECT_LT(translationLength(error), kMaxTranslation) << c.scans[i + 1].file;
  }
}

}  // namespace
}  // namespace pf::registration
