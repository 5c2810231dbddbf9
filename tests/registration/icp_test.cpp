// registration/icp.h: known rigid motions recovered (synthetic and a real scan), figures
// checked against an independent kd-tree, failures reported, determinism.

#include "registration/icp.h"

#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "registration/range_scan.h"
#include "tests/support/test_data.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pf::registration {
namespace {

using pointcloud::PointCloud;

constexpr double kDeg = M_PI / 180.0;

// A rigid motion: rotation by `deg` about `axis` through `centre`, then a translation.
Eigen::Matrix4d motion(double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& centre,
                       const Eigen::Vector3d& shift) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(deg * kDeg, axis.normalized()).toRotationMatrix();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = centre - r * centre + shift;
  return m;
}

PointCloud moved(const PointCloud& c, const Eigen::Matrix4d& m) {
  PointCloud out = c;
  transformCloud(out, m);
  return out;
}

Eigen::Vector3d centroid(const PointCloud& c) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& p : c.positions) s += p;
  return s / double(c.size());
}

// Inlier RMSE and fitness computed from scratch with the core's kd-tree (not the one ICP uses).
void independentFigures(const PointCloud& source, const PointCloud& target,
                        const Eigen::Matrix4d& t, double maxDistance, double& rmse,
                        double& fitness) {
  const pointcloud::KnnIndex index(target.positions);
  double sum = 0.0;
  std::size_t inliers = 0;
  for (const auto& p : source.positions) {
    const Eigen::Vector3d q = t.topLeftCorner<3, 3>() * p + t.topRightCorner<3, 1>();
    const auto nn = index.nearest(q, 1);
    if (nn[0].squaredDistance <= maxDistance * maxDistance) {
      sum += nn[0].squaredDistance;
      ++inliers;
    }
  }
  rmse = inliers ? std::sqrt(sum / double(inliers)) : 0.0;
  fitness = double(inliers) / double(source.size());
}

// A bumpy closed surface: a torus whose tube radius varies, so that no motion slides it onto
// itself.
PointCloud bumpyTorus(std::size_t n) {
  PointCloud c = test::torus(n, 1.0, 0.35, 7);
  for (auto& p : c.positions) {
    const double phi = std::atan2(p.y(), p.x());
    const Eigen::Vector3d ring(std::cos(phi), std::sin(phi), 0.0);
    const Eigen::Vector3d d = p - ring;
    p = ring + d * (1.0 + 0.15 * std::sin(3 * phi));
  }
  return c;
}

TEST(Icp, RecoversAKnownMotionOfASyntheticSurface) {
  const PointCloud target = bumpyTorus(20000);
  const Eigen::Matrix4d m = motion(8, Eigen::Vector3d(1, 2, 0.5), Eigen::Vector3d::Zero(),
                                   Eigen::Vector3d(0.05, -0.03, 0.04));
  const PointCloud source = moved(target, m);
  for (IcpMethod method : {IcpMethod::PointToPlane, IcpMethod::Generalized}) {
    IcpOptions o;
    o.method = method;
    const RegistrationResult r = registerIcp(source, target, Eigen::Matrix4d::Identity(), o);
    ASSERT_TRUE(r.converged) << r.reason;
    // The same points moved: the exact inverse exists; what is left is the stopping criterion.
    constexpr double kRotationTolerance = 0.01 * kDeg;
    constexpr double kTranslationTolerance = 1e-4;  // 1/10,000 of the torus radius
    const Eigen::Matrix4d error = r.transform * m;
    EXPECT_LT(rotationAngle(error), kRotationTolerance) << int(method);
    EXPECT_LT(translationLength(error), kTranslationTolerance) << int(method);
    EXPECT_GT(r.fitness, 0.99);
  }
}

// The acceptance case: bun000 moved by a few degrees and millimetres is put back, and the
// figures the result carries are what an independent computation gives for its transform.
TEST(Icp, RecoversAKnownMotionOfTheBunnyScan) {
  PF_REQUIRE_DATA(file, test::sharedData("stanford-bunny/data/bun000.ply"));
  const RangeScan scan = loadScan(file);
  const PointCloud& target = scan.cloud;
  const Eigen::Matrix4d m = motion(6, Eigen::Vector3d(0.3, 1, 0.2), centroid(target),
                                   Eigen::Vector3d(0.004, -0.003, 0.005));
  const PointCloud source = moved(target, m);
  const IcpTarget prepared(target);
  for (IcpMethod method : {IcpMethod::PointToPlane, IcpMethod::Generalized}) {
    IcpOptions o;
    o.method = method;
    const RegistrationResult r = registerIcp(source, prepared, Eigen::Matrix4d::Identity(), o);
    ASSERT_TRUE(r.converged) << r.reason;
    // Identical point sets: a correct solution is exact up to the stopping criterion and the
    // single-precision kd-tree; 0.02° and 20 µm (a 30th of the point spacing) bound both.
    constexpr double kRotationTolerance = 0.02 * kDeg;
    constexpr double kTranslationTolerance = 2e-5;
    const Eigen::Matrix4d error = r.transform * m;
    EXPECT_LT(rotationAngle(error), kRotationTolerance) << int(method);
    EXPECT_LT(translationLength(error), kTranslationTolerance) << int(method);

    double rmse = 0, fitness = 0;
    independentFigures(source, target, r.transform, r.maxCorrespondenceDistance, rmse, fitness);
    // Same definition, different tree: they agree to rounding.
    constexpr double kFigureTolerance = 1e-9;
    EXPECT_NEAR(r.inlierRmse, rmse, kFigureTolerance);
    EXPECT_NEAR(r.fitness, fitness, kFigureTolerance);
    EXPECT_GT(r.fitness, 0.99);
    EXPECT_GT(r.iterations, 0);
  }
}

TEST(Icp, ScansThatDoNotOverlapAreNotConverged) {
  const PointCloud target = bumpyTorus(5000);
  Eigen::Matrix4d far = Eigen::Matrix4d::Identity();
  far.topRightCorner<3, 1>() = Eigen::Vector3d(100, 0, 0);
  const PointCloud source = moved(target, far);
  const RegistrationResult r = registerIcp(source, target, Eigen::Matrix4d::Identity());
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("do not overlap"), std::string::npos) << r.reason;
  EXPECT_EQ(r.fitness, 0.0);
}

TEST(Icp, DeterministicWhateverTheThreadCount) {
  const PointCloud target = bumpyTorus(8000);
  const PointCloud source = moved(target, motion(5, Eigen::Vector3d(0, 1, 1), Eigen::Vector3d::Zero(),
                                                 Eigen::Vector3d(0.02, 0, 0)));
  IcpOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const auto a = registerIcp(source, target, Eigen::Matrix4d::Identity(), one);
  const auto b = registerIcp(source, target, Eigen::Matrix4d::Identity(), two);
  EXPECT_EQ(a.transform, b.transform);
  EXPECT_EQ(a.inlierRmse, b.inlierRmse);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(Icp, BadInput) {
  const PointCloud target = bumpyTorus(1000);
  EXPECT_THROW(registerIcp(PointCloud{}, target, Eigen::Matrix4d::Identity()), InputError);
  EXPECT_THROW(IcpTarget(PointCloud{}), InputError);
  // One point, or all points the same: no spacing can be measured.
  PointCloud one;
  one.positions = {Eigen::Vector3d(1, 2, 3)};
  EXPECT_THROW(registerIcp(target, one, Eigen::Matrix4d::Identity()), InputError);
  PointCloud same;
  same.positions.assign(10, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(registerIcp(target, same, Eigen::Matrix4d::Identity()), InputError);
  // A NaN coordinate is named, in the source and in the target.
  PointCloud nan = target;
  nan.positions[17].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    registerIcp(nan, target, Eigen::Matrix4d::Identity());
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 17"), std::string::npos) << e.what();
  }
  EXPECT_THROW(IcpTarget{nan}, InputError);
}

TEST(Icp, DuplicatedSourcePointsRegister) {
  // Every source point twice: the duplicates pair with the same target points and change
  // neither the solution nor the figures' definition (fitness counts all source points).
  const PointCloud target = bumpyTorus(6000);
  const Eigen::Matrix4d m = motion(4, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero(),
                                   Eigen::Vector3d(0, 0.02, 0));
  PointCloud source = moved(target, m);
  source.positions.insert(source.positions.end(), source.positions.begin(), source.positions.end());
  const auto r = registerIcp(source, target, Eigen::Matrix4d::Identity());
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_LT(rotationAngle(r.transform * m), 0.01 * kDeg);
  EXPECT_GT(r.fitness, 0.99);
}

TEST(Icp, EvaluateRegistrationAgreesWithBruteForce) {
  const PointCloud target = bumpyTorus(3000);
  const PointCloud source = moved(target, motion(3, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero(),
                                                 Eigen::Vector3d(0.01, 0, 0)));
  const IcpTarget prepared(target);
  const double maxDistance = 0.03;
  const auto r = evaluateRegistration(source, prepared, Eigen::Matrix4d::Identity(), maxDistance);
  double sum = 0.0;
  std::size_t inliers = 0;
  for (const auto& p : source.positions) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : target.positions) best = std::min(best, (p - q).squaredNorm());
    if (best <= maxDistance * maxDistance) {
      sum += best;
      ++inliers;
    }
  }
  EXPECT_EQ(r.inliers, inliers);
  EXPECT_NEAR(r.inlierRmse, std::sqrt(sum / double(inliers)), 1e-12);
  EXPECT_DOUBLE_EQ(r.fitness, double(inliers) / double(source.size()));
}

}  // namespace
}  // namespace pf::registration
