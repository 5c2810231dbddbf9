// registration/pose_error.h: known rigid motions are measured back, the error does not depend
// on the frame both poses are given in, and errors relative to the first scan ignore a common
// motion of all found poses.

#include "registration/pose_error.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace pf::registration {
namespace {

constexpr double kDeg = M_PI / 180.0;
// Angles from acos lose precision near 0 and 180 degrees (d acos / dc is unbounded there):
// a product of a few 4x4 doubles leaves c within ~1e-15 of its value, which is ~1e-6 degrees
// at the ends and ~1e-13 degrees in between.
constexpr double kAngleTolerance = 1e-9;     // degrees, away from 0 and 180
constexpr double kEndAngleTolerance = 1e-5;  // degrees, at 0 and 180
constexpr double kLengthTolerance = 1e-12;   // model units (poses of size ~1)

Eigen::Matrix4d rigid(double angleDeg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(angleDeg * kDeg, axis.normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

Eigen::Matrix4d randomPose(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, 179.0);
  return rigid(angle(rng), Eigen::Vector3d(g(rng), g(rng), g(rng)),
               Eigen::Vector3d(g(rng), g(rng), g(rng)));
}

TEST(PoseError, EqualPosesHaveNoError) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Matrix4d a = randomPose(rng);
    const PoseError e = poseError(a, a);
    // Exactly a: a^-1 a is the identity up to rounding, whose trace may exceed 3 (clamped).
    EXPECT_NEAR(e.rotationDeg, 0.0, kEndAngleTolerance);
    EXPECT_FALSE(std::isnan(e.rotationDeg));
    EXPECT_NEAR(e.translation, 0.0, kLengthTolerance);
  }
  const PoseError identity = poseError(Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity());
  EXPECT_EQ(identity.rotationDeg, 0.0);
  EXPECT_EQ(identity.translation, 0.0);
}

TEST(PoseError, AKnownMotionIsMeasuredBackWhateverTheCommonFrame) {
  std::mt19937_64 rng(2);
  for (const double angle : {0.5, 3.0, 30.0, 90.0, 150.0}) {
    const Eigen::Vector3d shift(0.3, -0.4, 1.2);  // length 1.3
    const Eigen::Matrix4d delta = rigid(angle, Eigen::Vector3d(1, 2, -0.5), shift);
    for (int i = 0; i < 5; ++i) {
      // b = a delta: b's frame is a's moved by delta, so a^-1 b = delta whatever a is; and a
      // motion g of both from the left (another common frame) changes nothing.
      const Eigen::Matrix4d a = randomPose(rng), g = randomPose(rng);
      for (const auto& [pa, pb] :
           {std::pair{a, Eigen::Matrix4d(a * delta)},
            std::pair{Eigen::Matrix4d(g * a), Eigen::Matrix4d(g * a * delta)}}) {
        const PoseError e = poseError(pa, pb);
        EXPECT_NEAR(e.rotationDeg, angle, kAngleTolerance) << angle;
        EXPECT_NEAR(e.translation, 1.3, kLengthTolerance) << angle;
      }
    }
  }
}

TEST(PoseError, AHalfTurnIsOneHundredAndEightyDegrees) {
  const PoseError e = poseError(Eigen::Matrix4d::Identity(),
                                rigid(180.0, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero()));
  EXPECT_NEAR(e.rotationDeg, 180.0, kEndAngleTolerance);
  EXPECT_FALSE(std::isnan(e.rotationDeg));
  EXPECT_EQ(e.translation, 0.0);
}

TEST(PoseErrorsRelativeToFirst, ACommonMotionIsNoErrorAndAWrongScanShowsAlone) {
  std::mt19937_64 rng(3);
  std::vector<Eigen::Matrix4d> truth;
  for (int i = 0; i < 5; ++i) truth.push_back(randomPose(rng));
  // Found in another frame (scan 0's, say): every pose moved by the same g.
  const Eigen::Matrix4d g = randomPose(rng);
  std::vector<Eigen::Matrix4d> found;
  for (const auto& t : truth) found.push_back(g * t);
  const std::vector<PoseError> none = poseErrorsRelativeToFirst(truth, found);
  ASSERT_EQ(none.size(), truth.size());
  for (std::size_t i = 0; i < none.size(); ++i) {
    EXPECT_NEAR(none[i].rotationDeg, 0.0, kEndAngleTolerance) << i;
    EXPECT_NEAR(none[i].translation, 0.0, kLengthTolerance) << i;
  }
  // Scan 3 off by 2 degrees and 0.05 units in its own frame: only scan 3 shows it.
  found[3] = found[3] * rigid(2.0, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.03, 0.04, 0));
  const std::vector<PoseError> one = poseErrorsRelativeToFirst(truth, found);
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_NEAR(one[i].rotationDeg, i == 3 ? 2.0 : 0.0,
                i == 3 ? kAngleTolerance : kEndAngleTolerance)
        << i;
    EXPECT_NEAR(one[i].translation, i == 3 ? 0.05 : 0.0, kLengthTolerance) << i;
  }
}

TEST(PoseErrorsRelativeToFirst, OneEntryPerScanOfTheShorterList) {
  std::mt19937_64 rng(4);
  std::vector<Eigen::Matrix4d> truth, found;
  for (int i = 0; i < 4; ++i) truth.push_back(randomPose(rng));
  found.assign(truth.begin(), truth.begin() + 2);
  EXPECT_EQ(poseErrorsRelativeToFirst(truth, found).size(), 2u);
  EXPECT_EQ(poseErrorsRelativeToFirst(found, truth).size(), 2u);
  EXPECT_TRUE(poseErrorsRelativeToFirst(truth, {}).empty());
  EXPECT_TRUE(poseErrorsRelativeToFirst({}, {}).empty());
}

}  // namespace
}  // namespace pf::registration
