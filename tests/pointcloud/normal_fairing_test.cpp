// Tests of pointcloud/normal_fairing.h: a plane stays a plane, noise between fixed points is
// removed without shrinking a sphere (where a Laplacian flow would shrink it), fixed points do
// not move, the result does not depend on the thread count; bad input.

#include "pointcloud/normal_fairing.h"

#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace pf::pointcloud {
namespace {

// Points on z = 0 stay there but for rounding of the plane-fit normals (unit-trace covariance,
// closed-form eigenvectors: a few ulps of a unit normal times offsets of ~1e-2).
constexpr double kFlat = 1e-12;

std::vector<Eigen::Vector3d> randomSquare(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), 0.0);
  return p;
}

// Every `every`-th point fixed, the others movable.
std::vector<std::uint8_t> everyOther(std::size_t n, std::size_t every) {
  std::vector<std::uint8_t> m(n, 1);
  for (std::size_t i = 0; i < n; i += every) m[i] = 0;
  return m;
}

double rms(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return std::sqrt(s / double(x.size()));
}

TEST(NormalFairing, APlaneStaysAPlane) {
  std::vector<Eigen::Vector3d> p = randomSquare(5000, 3);
  const std::vector<Eigen::Vector3d> before = p;
  const NormalFairingResult r = fairAlongNormals(p, everyOther(p.size(), 10));
  EXPECT_EQ(r.movable, 4500u);
  EXPECT_LT(r.energyBefore, kFlat * kFlat);
  for (std::size_t i = 0; i < p.size(); ++i) ASSERT_LT((p[i] - before[i]).norm(), kFlat) << i;
}

TEST(NormalFairing, NoiseOnAPlaneGoesAndFixedPointsStay) {
  std::vector<Eigen::Vector3d> p = randomSquare(5000, 4);
  const auto movable = everyOther(p.size(), 10);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 1e-3);  // spacing ~0.014
  for (std::size_t i = 0; i < p.size(); ++i)
    if (movable[i]) p[i].z() = noise(rng);
  const std::vector<Eigen::Vector3d> before = p;
  NormalFairingOptions o;
  o.maxIterations = 100;
  const NormalFairingResult r = fairAlongNormals(p, movable, o);
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.energyAfter, 0.01 * r.energyBefore);
  std::vector<double> zBefore, zAfter;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!movable[i]) {
      ASSERT_EQ(p[i], before[i]) << i;
      continue;
    }
    zBefore.push_back(before[i].z());
    zAfter.push_back(p[i].z());
  }
  // The fixed points, on the plane, hold the thin plate there.
  EXPECT_LT(rms(zAfter), 0.1 * rms(zBefore)) << rms(zBefore) << " -> " << rms(zAfter);
}

// A sphere with its movable points pushed radially by noise: the fairing takes the noise away
// and keeps the radius (quadrics are biharmonic), where a Laplacian flow of the same points
// would pull them inside towards the membrane of the fixed points.
TEST(NormalFairing, ASphereLosesItsNoiseAndKeepsItsRadius) {
  std::vector<Eigen::Vector3d> p = test::fibonacciSphere(20000).positions;
  std::mt19937_64 rng(6);
  std::normal_distribution<double> noise(0.0, 2e-3);  // spacing ~0.025
  const auto movable = everyOther(p.size(), 25);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (movable[i]) p[i] *= 1.0 + noise(rng);
  auto radialError = [&](const std::vector<Eigen::Vector3d>& q, double* mean) {
    std::vector<double> e;
    double s = 0;
    for (std::size_t i = 0; i < q.size(); ++i)
      if (movable[i]) {
        e.push_back(q[i].norm() - 1.0);
        s += q[i].norm();
      }
    *mean = s / double(e.size());
    return rms(e);
  };
  double meanBefore = 0, meanAfter = 0;
  const double before = radialError(p, &meanBefore);
  NormalFairingOptions o;
  o.maxIterations = 150;
  fairAlongNormals(p, movable, o);
  const double after = radialError(p, &meanAfter);
  EXPECT_LT(after, 0.25 * before) << before << " -> " << after;
  // Non-shrinking: the mean radius of the movable points stays at 1 to a small part of the
  // noise (a membrane between fixed points 5 spacings apart would sag by ~1e-3).
  constexpr double kRadius = 1e-4;
  EXPECT_NEAR(meanAfter, 1.0, kRadius);
}

TEST(NormalFairing, ThreadCountDoesNotChangeTheResult) {
  std::vector<Eigen::Vector3d> a = test::torus(6000, 1.0, 0.3, 7).positions;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (auto& x : a) x += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  std::vector<Eigen::Vector3d> b = a;
  const auto movable = everyOther(a.size(), 7);
  NormalFairingOptions o;
  o.threads = 1;
  fairAlongNormals(a, movable, o);
  o.threads = 2;
  fairAlongNormals(b, movable, o);
  EXPECT_EQ(a, b);
}

TEST(NormalFairing, SmallAndBadInput) {
  std::vector<Eigen::Vector3d> empty;
  EXPECT_EQ(fairAlongNormals(empty, {}).iterations, 0);
  std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(fairAlongNormals(two, {1, 1}).iterations, 0);
  EXPECT_EQ(two[1], Eigen::Vector3d(1, 0, 0));
  std::vector<Eigen::Vector3d> fixed = randomSquare(100, 9);
  const auto copy = fixed;
  EXPECT_EQ(fairAlongNormals(fixed, std::vector<std::uint8_t>(100, 0)).movable, 0u);
  EXPECT_EQ(fixed, copy);
  EXPECT_THROW(fairAlongNormals(fixed, std::vector<std::uint8_t>(99, 1)), InputError);
  fixed[5].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fairAlongNormals(fixed, std::vector<std::uint8_t>(100, 1)), InputError);
  // Duplicates: coincident points give a degenerate plane fit but a finite result.
  std::vector<Eigen::Vector3d> same(50, Eigen::Vector3d(1, 2, 3));
  fairAlongNormals(same, everyOther(50, 5));
  for (const auto& x : same) EXPECT_TRUE(x.allFinite());
}

}  // namespace
}  // namespace pf::pointcloud
