// Tests of pointcloud/smoothing.h: the weights of the geometric operator on hand-built rings
// (analytic), the operators on analytic clouds (plane, sphere), determinism, the mask, bad
// input, and the Stanford bunny scans against the reference mesh (real data).

#include "pointcloud/smoothing.h"

#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/sampling.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace pf::pointcloud {
namespace {

// Weights are O(1) (at most ~10 on the irregular rings built here); summing k of them and
// dividing by sum c_j^2 costs a few ulps each, so 1e-12 leaves three orders of margin.
constexpr double kWeightTolerance = 1e-12;
// A fixed point in exact arithmetic: p* - p is a sum of k terms of size ~1 (ring radius 1)
// each rounded at 1e-16 relative, through a 2x2-style elimination; 1e-12 of the radius.
constexpr double kFixedPointTolerance = 1e-12;

double sum(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s;
}

// A star-shaped ring around the origin in the z = 0 plane: angles sorted counter-clockwise
// with gaps jittered around 2 pi / k (all below pi), radii in [rMin, rMax].
std::vector<Eigen::Vector3d> irregularRing(int k, std::mt19937_64& rng, double rMin = 0.5,
                                           double rMax = 1.5, double angleJitter = 0.35) {
  std::uniform_real_distribution<double> jitter(-angleJitter, angleJitter), radius(rMin, rMax);
  std::vector<Eigen::Vector3d> ring;
  const double step = 2.0 * M_PI / k;
  for (int i = 0; i < k; ++i) {
    const double a = step * (i + jitter(rng));
    const double r = radius(rng);
    ring.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
  }
  return ring;
}

std::vector<Eigen::Vector3d> regularRing(int k, double radius = 1.0, double phase = 0.3) {
  std::vector<Eigen::Vector3d> ring;
  for (int i = 0; i < k; ++i) {
    const double a = phase + 2.0 * M_PI * i / k;
    ring.emplace_back(radius * std::cos(a), radius * std::sin(a), 0.0);
  }
  return ring;
}

Eigen::Vector3d uniformPoint(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& ring) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& q : ring) c += q;
  return ring.empty() ? p : Eigen::Vector3d(c / double(ring.size()));
}

// ---------------------------------------------------------------------------------------------
// The weights on hand-built rings.

TEST(LinsenWeights, SumToOneOnRandomRings) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> lift(-0.3, 0.3), shift(-0.2, 0.2);
  for (int trial = 0; trial < 1000; ++trial) {
    const int k = 3 + trial % 10;
    auto ring = irregularRing(k, rng);
    for (auto& q : ring) q.z() = lift(rng);  // a curved neighbourhood
    const Eigen::Vector3d p(shift(rng), shift(rng), lift(rng));
    const RingWeights w = linsenWeights(p, ring);
    ASSERT_FALSE(w.fallback) << "trial " << trial;
    EXPECT_EQ(w.edgesUsed, k);
    EXPECT_NEAR(sum(w.gamma), 1.0, kWeightTolerance) << "trial " << trial << ", k = " << k;
  }
}

TEST(LinsenWeights, UniformOnRegularRings) {
  for (int k = 4; k <= 8; ++k) {
    const RingWeights w = linsenWeights(Eigen::Vector3d::Zero(), regularRing(k, 2.5));
    ASSERT_FALSE(w.fallback);
    for (int i = 0; i < k; ++i) EXPECT_NEAR(w.gamma[i], 1.0 / k, kWeightTolerance) << "k = " << k;
  }
  // Also with p lifted off the plane of the ring: by symmetry still 1/k (the operator equals
  // the uniform Laplacian on a regular ring, whatever its height).
  for (int k = 4; k <= 8; ++k) {
    const RingWeights w = linsenWeights(Eigen::Vector3d(0, 0, 0.4), regularRing(k));
    for (int i = 0; i < k; ++i) EXPECT_NEAR(w.gamma[i], 1.0 / k, kWeightTolerance) << "k = " << k;
  }
}

TEST(LinsenWeights, IrregularPlanarRingIsAFixedPoint) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> shift(-0.25, 0.25);
  double largestUniformMove = 0.0;
  for (int trial = 0; trial < 500; ++trial) {
    const int k = 4 + trial % 6;
    const auto ring = irregularRing(k, rng);
    const Eigen::Vector3d p(shift(rng), shift(rng), 0.0);
    const Eigen::Vector3d star = linsenPoint(p, ring);
    EXPECT_LT((star - p).norm(), kFixedPointTolerance) << "trial " << trial;
    largestUniformMove = std::max(largestUniformMove, (uniformPoint(p, ring) - p).norm());
  }
  // The uniform Laplacian moves the same points within the plane: a tenth of the ring radius
  // is far above rounding and far below what these offsets (up to 0.35) give.
  EXPECT_GT(largestUniformMove, 0.1);
}

TEST(LinsenWeights, PlanarFixedPointInAnyPoseAndScale) {
  // Survey-like coordinates far from the origin, rotated and scaled: the operator uses only
  // differences q - p and ratios of areas, so it keeps p to rounding of the local size.
  std::mt19937_64 rng(3);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(4.5e5, -2.1e6, 310.0);
  const double scale = 0.02;
  const auto ring = irregularRing(7, rng);
  const Eigen::Vector3d p(0.1, -0.05, 0.0);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& q : ring) moved.push_back(r * (scale * q) + t);
  const Eigen::Vector3d pMoved = r * (scale * p) + t;
  const RingWeights a = linsenWeights(p, ring);
  const RingWeights b = linsenWeights(pMoved, moved);
  for (std::size_t i = 0; i < ring.size(); ++i) {
    EXPECT_NEAR(a.gamma[i], b.gamma[i], 1e-6) << "weights are invariant under similarity";
  }
  // Rounding of coordinates ~2e6 is ~4e-10 absolute; the fixed point holds to that.
  const double absoluteRounding = 2.1e6 * std::numeric_limits<double>::epsilon() * 16;
  EXPECT_LT((linsenPoint(pMoved, moved) - pMoved).norm(), absoluteRounding);
}

TEST(LinsenWeights, RingDirectionDoesNotMatter) {
  std::mt19937_64 rng(5);
  auto ring = irregularRing(8, rng);
  for (auto& q : ring) q.z() = 0.1 * q.x() * q.x();
  const Eigen::Vector3d p(0.05, 0.02, 0.03);
  const RingWeights a = linsenWeights(p, ring);
  std::vector<Eigen::Vector3d> reversed(ring.rbegin(), ring.rend());
  const RingWeights b = linsenWeights(p, reversed);
  for (std::size_t i = 0; i < ring.size(); ++i) {
    EXPECT_NEAR(a.gamma[i], b.gamma[ring.size() - 1 - i], kWeightTolerance);
  }
}

TEST(LinsenWeights, LiftedPointReturnsTowardsThePlaneKeepingItsTangentialPosition) {
  // An irregular planar ring of eight with p off-centre and lifted by 0.2 (READING.md, Sec. 4).
  std::mt19937_64 rng(17);
  const auto ring = irregularRing(8, rng, 0.7, 1.3, 0.25);
  const Eigen::Vector3d base(0.15, -0.1, 0.0);
  const Eigen::Vector3d p = base + Eigen::Vector3d(0, 0, 0.2);
  const Eigen::Vector3d star = linsenPoint(p, ring);
  const Eigen::Vector3d centroid = uniformPoint(p, ring);
  // Back into the plane up to a small residual; the lift is a tenth of the ring radius, so
  // the rhombi tilt by at most ~0.2 rad and the flattening changes the areas by ~2 %.
  constexpr double kResidualHeight = 0.02;  // a tenth of the lift
  EXPECT_LT(std::abs(star.z()), kResidualHeight);
  // Tangentially p stays near where it was; the uniform Laplacian pulls it to the centroid.
  const double tangential = (star - base).head<2>().norm();
  const double uniformTangential = (centroid - base).head<2>().norm();
  EXPECT_GT(uniformTangential, 0.1) << "the test ring must be irregular for this to mean something";
  EXPECT_LT(tangential, 0.1 * uniformTangential);
}

TEST(LinsenWeights, BoundaryRingUsesCompleteRhombiOnly) {
  // A half ring (open between last and first): p on the straight boundary of a planar patch.
  std::vector<Eigen::Vector3d> ring;
  const int k = 6;
  for (int i = 0; i < k; ++i) {
    const double a = M_PI * i / (k - 1);
    const double r = 1.0 + 0.2 * ((i * 7) % 3);
    ring.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
  }
  const Eigen::Vector3d p = Eigen::Vector3d::Zero();
  const RingWeights open = linsenWeights(p, ring, /*closed=*/false);
  ASSERT_FALSE(open.fallback);
  EXPECT_EQ(open.edgesUsed, k - 2);  // edges (p, q_2) .. (p, q_{k-1})
  EXPECT_NEAR(sum(open.gamma), 1.0, kWeightTolerance);
  // A planar boundary neighbourhood is a fixed point (the centroid would pull p inwards).
  EXPECT_LT((linsenPoint(p, ring, false) - p).norm(), kFixedPointTolerance);
  EXPECT_GT((uniformPoint(p, ring) - p).norm(), 0.3);
}

TEST(LinsenWeights, DegenerateRingsFallBackToUniform) {
  const Eigen::Vector3d p(1, 2, 3);
  // Empty ring and rings too short for a rhombus.
  EXPECT_TRUE(linsenWeights(p, {}).fallback);
  const RingWeights two = linsenWeights(p, {Eigen::Vector3d(2, 2, 3), Eigen::Vector3d(0, 2, 3)});
  EXPECT_TRUE(two.fallback);
  EXPECT_NEAR(two.gamma[0], 0.5, kWeightTolerance);
  // All members coincide with p.
  const RingWeights same = linsenWeights(p, std::vector<Eigen::Vector3d>(6, p));
  EXPECT_TRUE(same.fallback);
  for (double g : same.gamma) EXPECT_DOUBLE_EQ(g, 1.0 / 6.0);
  // Collinear: every triangle of every rhombus has zero area.
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 6; ++i) line.push_back(p + Eigen::Vector3d(1, 1, 0) * (i % 2 ? i : -i - 1));
  const RingWeights collinear = linsenWeights(p, line);
  EXPECT_TRUE(collinear.fallback);
  EXPECT_EQ(collinear.edgesUsed, 0);
}

TEST(LinsenWeights, DuplicateRingMembersSkipOnlyTheirRhombi) {
  auto ring = regularRing(8);
  ring.insert(ring.begin() + 3, ring[3]);  // q_4 twice
  const RingWeights w = linsenWeights(Eigen::Vector3d::Zero(), ring);
  ASSERT_FALSE(w.fallback);
  EXPECT_LT(w.edgesUsed, 9);
  EXPECT_NEAR(sum(w.gamma), 1.0, kWeightTolerance);
  EXPECT_LT(linsenPoint(Eigen::Vector3d::Zero(), ring).norm(), kFixedPointTolerance);
}

// ---------------------------------------------------------------------------------------------
// The operators on clouds.

PointCloud jitteredPlane(int nx, int ny, double jitter, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  PointCloud c = test::planeGrid(nx, ny, 1.0);
  for (auto& p : c.positions) p += Eigen::Vector3d(u(rng), u(rng), 0.0);
  return c;
}

PointCloud noisySphere(std::size_t n, double sigma, std::uint64_t seed) {
  PointCloud c = test::sphere(n, 1.0, Eigen::Vector3d::Zero(), seed);
  std::mt19937_64 rng(seed + 1000);
  std::normal_distribution<double> g(0.0, sigma);
  for (auto& p : c.positions) p += Eigen::Vector3d(g(rng), g(rng), g(rng));
  return c;
}

double meanRadius(const PointCloud& c) {
  double s = 0;
  for (const auto& p : c.positions) s += p.norm();
  return s / double(c.size());
}

double rmsToUnitSphere(const PointCloud& c) {
  double s = 0;
  for (const auto& p : c.positions) s += (p.norm() - 1.0) * (p.norm() - 1.0);
  return std::sqrt(s / double(c.size()));
}

TEST(Smoothing, IrregularPlaneIsAFixedPointOfTheGeometricOperator) {
  const PointCloud plane = jitteredPlane(30, 30, 0.3, 21);
  SmoothingOptions options;
  options.iterations = 10;
  // Every rhombus is planar, so a_e = 0 at the current p exactly: only rounding moves it
  // (grid coordinates up to 30, so 1e-11 absolute over 20 steps is rounding, not motion).
  constexpr double kPlaneRounding = 1e-11;
  for (bool update : {false, true}) {
    options.updateWeights = update;
    const SmoothingResult linsen = smoothPointCloud(plane, options);
    EXPECT_EQ(linsen.iterations, 10);
    EXPECT_LT(linsen.maxDisplacement, kPlaneRounding) << "updateWeights " << update;
  }
  options.op = SmoothingOperator::Taubin;
  const SmoothingResult taubin = smoothPointCloud(plane, options);
  // The uniform Laplacian evens out the jitter (up to 0.3 spacings) within the plane.
  EXPECT_GT(taubin.maxDisplacement, 0.05);
  for (const auto& p : taubin.cloud.positions) EXPECT_EQ(p.z(), 0.0);
}

TEST(Smoothing, NoisySphereKeepsItsRadiusAndLosesItsNoise) {
  constexpr double kSigma = 0.01;  // 1 % of the radius
  const PointCloud noisy = noisySphere(6000, kSigma, 31);
  SmoothingOptions options;
  options.iterations = 20;
  const SmoothingResult linsen = smoothPointCloud(noisy, options);
  options.op = SmoothingOperator::Laplace;
  const SmoothingResult laplace = smoothPointCloud(noisy, options);

  const double before = meanRadius(noisy);
  const double linsenRadius = meanRadius(linsen.cloud);
  const double laplaceRadius = meanRadius(laplace.cloud);
  constexpr double kRadiusTolerance = 0.005;  // the brief: within 0.5 %
  EXPECT_NEAR(linsenRadius, 1.0, kRadiusTolerance) << "noisy input: " << before;
  // Plain Laplacian smoothing shrinks the sphere by a multiple of that.
  constexpr double kClearlyMore = 3.0;
  EXPECT_GT(1.0 - laplaceRadius, kClearlyMore * std::abs(1.0 - linsenRadius))
      << "linsen " << linsenRadius << ", laplace " << laplaceRadius;
  EXPECT_GT(1.0 - laplaceRadius, kRadiusTolerance);

  const double rmsBefore = rmsToUnitSphere(noisy);
  const double rmsAfter = rmsToUnitSphere(linsen.cloud);
  // The geometric operator removes noise only partly: besides planes its null space holds
  // more (on a square lattice ring of eight its symbol is (1 - cos a)(1 - cos b), zero for
  // every mode constant along one lattice direction), so a third of the noise is the most it
  // removes here; the uniform Laplacian with lambda|mu removes more than half (next test).
  constexpr double kGeometricNoiseFactor = 1.3;
  EXPECT_LT(rmsAfter, rmsBefore / kGeometricNoiseFactor)
      << "before " << rmsBefore << ", after " << rmsAfter;
}

TEST(Smoothing, UnnormalisedGeometricStepsAmplifyNoise) {
  // Pins why SmoothingOptions::normaliseSteps exists: with weights of both signs the spectrum
  // of I - W exceeds 2 and Taubin's mu step amplifies the highest frequencies.
  const PointCloud noisy = noisySphere(6000, 0.01, 31);
  SmoothingOptions options;
  options.iterations = 20;
  options.normaliseSteps = false;
  const double unnormalised = rmsToUnitSphere(smoothPointCloud(noisy, options).cloud);
  EXPECT_GT(unnormalised, rmsToUnitSphere(noisy));
  options.normaliseSteps = true;
  EXPECT_LT(rmsToUnitSphere(smoothPointCloud(noisy, options).cloud), rmsToUnitSphere(noisy));
}

TEST(Smoothing, TaubinHalvesTheNoise) {
  const PointCloud noisy = noisySphere(6000, 0.01, 31);
  SmoothingOptions options;
  options.op = SmoothingOperator::Taubin;
  options.iterations = 20;
  const SmoothingResult taubin = smoothPointCloud(noisy, options);
  EXPECT_LT(rmsToUnitSphere(taubin.cloud), 0.5 * rmsToUnitSphere(noisy));
  EXPECT_NEAR(meanRadius(taubin.cloud), 1.0, 0.005);
}

TEST(Smoothing, TaubinKeepsTheSphereWhereLaplaceShrinksIt) {
  const PointCloud noisy = noisySphere(6000, 0.01, 41);
  SmoothingOptions options;
  options.iterations = 20;
  options.op = SmoothingOperator::Taubin;
  const double taubin = meanRadius(smoothPointCloud(noisy, options).cloud);
  options.op = SmoothingOperator::Laplace;
  const double laplace = meanRadius(smoothPointCloud(noisy, options).cloud);
  EXPECT_GT(1.0 - laplace, 3.0 * std::abs(1.0 - taubin));
}

// ---------------------------------------------------------------------------------------------
// The geometric operator: the uniform Laplacian along the ring's normal, the paper's across it.

// The bar for noise removal: within 1.2x of Taubin's RMS after the same iterations.
constexpr double kWithinTaubin = 1.2;

PointCloud radiallyNoisySphere(std::size_t n, double sigma, std::uint64_t seed) {
  PointCloud c = test::sphere(n, 1.0, Eigen::Vector3d::Zero(), seed);
  std::mt19937_64 rng(seed + 2000);
  std::normal_distribution<double> g(0.0, sigma);
  for (auto& p : c.positions) p *= 1.0 + g(rng);
  return c;
}

TEST(GeometricSmoothing, RemovesNoiseOnASphereLikeTaubinWithoutShrinking) {
  constexpr double kSigma = 0.01;  // radial noise, 1 % of the radius (0.4 point spacings)
  const PointCloud noisy = radiallyNoisySphere(20000, kSigma, 33);
  SmoothingOptions options;
  options.iterations = 10;
  options.op = SmoothingOperator::Taubin;
  const SmoothingResult taubin = smoothPointCloud(noisy, options);
  options.op = SmoothingOperator::Geometric;
  const SmoothingResult geometric = smoothPointCloud(noisy, options);
  options.op = SmoothingOperator::Linsen;
  const SmoothingResult linsen = smoothPointCloud(noisy, options);
  const double before = rmsToUnitSphere(noisy);
  const double rmsTaubin = rmsToUnitSphere(taubin.cloud);
  const double rmsGeometric = rmsToUnitSphere(geometric.cloud);
  const double rmsLinsen = rmsToUnitSphere(linsen.cloud);
  EXPECT_LE(rmsGeometric, kWithinTaubin * rmsTaubin)
      << "before " << before << ", taubin " << rmsTaubin << ", linsen " << rmsLinsen;
  // Clearly more than the paper's operator alone, which removes about a third of the noise.
  EXPECT_LT(rmsGeometric, 0.6 * before) << "linsen " << rmsLinsen;
  // Non-shrinking: the mean radius stays within 0.5 % (the tolerance of the sphere tests
  // above) over 10 iterations, as Taubin's lambda|mu steps keep it.
  constexpr double kShrinkTolerance = 0.005;
  EXPECT_NEAR(meanRadius(geometric.cloud), meanRadius(noisy), kShrinkTolerance);
  EXPECT_EQ(geometric.iterations, 10);
}

TEST(GeometricSmoothing, IrregularPlanesStayFixedInAnyPose) {
  // No noise, irregular sampling: both parts vanish on every planar ring, so no point moves
  // along the plane (no tangential sliding, unlike Taubin's operator) nor off it.
  const PointCloud flat = jitteredPlane(40, 40, 0.35, 23);
  // Coordinates up to ~60 and 20 steps, each rounded at 1e-16 relative: 1e-9 of the extent
  // is rounding, not motion (the brief's bound).
  constexpr double kRelative = 1e-9;
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(5.0, -3.0, 11.0);
  for (bool tilted : {false, true}) {
    PointCloud plane = flat;
    if (tilted)
      for (auto& p : plane.positions) p = rotation * p + shift;
    const Eigen::Vector3d normal =
        tilted ? Eigen::Vector3d(rotation.col(2)) : Eigen::Vector3d::UnitZ();
    double extent = 0.0;
    for (const auto& p : plane.positions) extent = std::max(extent, p.norm());
    for (bool update : {false, true}) {
      SmoothingOptions options;
      options.op = SmoothingOperator::Geometric;
      options.iterations = 10;
      options.updateWeights = update;
      const SmoothingResult r = smoothPointCloud(plane, options);
      double tangential = 0.0, normalMotion = 0.0;
      for (std::size_t i = 0; i < plane.size(); ++i) {
        const Eigen::Vector3d d = r.cloud.positions[i] - plane.positions[i];
        normalMotion = std::max(normalMotion, std::abs(d.dot(normal)));
        tangential = std::max(tangential, (d - d.dot(normal) * normal).norm());
      }
      EXPECT_LT(tangential, kRelative * extent) << "tilted " << tilted << ", update " << update;
      EXPECT_LT(normalMotion, kRelative * extent) << "tilted " << tilted << ", update " << update;
    }
  }
  // Taubin's operator on the same plane slides the points (pins that the test can fail).
  SmoothingOptions options;
  options.op = SmoothingOperator::Taubin;
  EXPECT_GT(smoothPointCloud(flat, options).maxDisplacement, 0.05);
}

TEST(GeometricSmoothing, LiftedPointOfAPlaneReturnsAlongTheNormal) {
  // One point of an irregular plane lifted off it by half a spacing: the normal part pulls it
  // back, while it hardly slides along the plane.
  PointCloud plane = jitteredPlane(21, 21, 0.3, 29);
  const std::size_t lifted = 10 * 21 + 10;
  plane.positions[lifted].z() = 0.5;
  SmoothingOptions options;
  options.op = SmoothingOperator::Geometric;
  options.iterations = 10;
  const SmoothingResult r = smoothPointCloud(plane, options);
  EXPECT_LT(std::abs(r.cloud.positions[lifted].z()), 0.25);
  const Eigen::Vector2d slide = (r.cloud.positions[lifted] - plane.positions[lifted]).head<2>();
  // The lift tilts the rings around it, so the tangential part is not exactly zero there; it
  // stays a small fraction of the lift and well below Taubin's slide of the same point.
  options.op = SmoothingOperator::Taubin;
  const SmoothingResult taubin = smoothPointCloud(plane, options);
  const Eigen::Vector2d taubinSlide =
      (taubin.cloud.positions[lifted] - plane.positions[lifted]).head<2>();
  EXPECT_LT(slide.norm(), 0.2 * 0.5) << "taubin " << taubinSlide.norm();
  EXPECT_LT(slide.norm(), taubinSlide.norm());
}

TEST(Smoothing, MaskLeavesUnmaskedPointsBitIdentical) {
  PointCloud noisy = noisySphere(3000, 0.01, 51);
  noisy.normals.clear();
  for (const auto& p : noisy.positions) noisy.normals.push_back(p.normalized().cast<float>());
  SmoothingOptions options;
  options.mask.resize(noisy.size());
  for (std::size_t i = 0; i < noisy.size(); ++i) options.mask[i] = noisy.positions[i].z() > 0.0;
  const SmoothingResult r = smoothPointCloud(noisy, options);
  std::size_t moved = 0;
  for (std::size_t i = 0; i < noisy.size(); ++i) {
    if (options.mask[i]) {
      moved += r.cloud.positions[i] != noisy.positions[i];
    } else {
      EXPECT_EQ(std::memcmp(r.cloud.positions[i].data(), noisy.positions[i].data(),
                            sizeof(Eigen::Vector3d)),
                0)
          << "point " << i;
      EXPECT_EQ(
          std::memcmp(r.cloud.normals[i].data(), noisy.normals[i].data(), sizeof(Eigen::Vector3f)),
          0)
          << "normal " << i;
    }
  }
  EXPECT_EQ(r.smoothedPoints,
            std::size_t(std::count(options.mask.begin(), options.mask.end(), true)));
  EXPECT_GT(moved, r.smoothedPoints * 9 / 10);
}

TEST(Smoothing, SameBitsForOneAndTwoThreads) {
  const PointCloud noisy = noisySphere(20000, 0.01, 61);
  for (SmoothingOperator op : {SmoothingOperator::Linsen, SmoothingOperator::Taubin,
                               SmoothingOperator::Laplace, SmoothingOperator::Geometric}) {
    SmoothingOptions options;
    options.op = op;
    options.iterations = 3;
    options.rebuildEvery = 2;  // the neighbourhoods are rebuilt once on the way
    options.threads = 1;
    const SmoothingResult one = smoothPointCloud(noisy, options);
    options.threads = 2;
    const SmoothingResult two = smoothPointCloud(noisy, options);
    ASSERT_EQ(one.cloud.size(), two.cloud.size());
    EXPECT_EQ(std::memcmp(one.cloud.positions.data(), two.cloud.positions.data(),
                          sizeof(Eigen::Vector3d) * one.cloud.size()),
              0)
        << "operator " << int(op);
    EXPECT_EQ(one.neighbourhoodBuilds, 2u);
  }
}

// The steps run on a Morton-ordered copy (smoothing.cpp): each point's arithmetic must not
// depend on where the caller put it. Without exact distance ties (random points) a permuted
// cloud gives every point the same bits, whatever the operator, mask or rebuilds.
TEST(Smoothing, PointOrderDoesNotMatter) {
  const PointCloud noisy = noisySphere(6000, 0.01, 81);
  std::vector<std::uint32_t> perm(noisy.size());
  for (std::uint32_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(82));
  PointCloud shuffled = noisy;
  for (std::size_t i = 0; i < perm.size(); ++i) {
    shuffled.positions[i] = noisy.positions[perm[i]];
    if (noisy.hasNormals()) shuffled.normals[i] = noisy.normals[perm[i]];
  }
  for (SmoothingOperator op : {SmoothingOperator::Linsen, SmoothingOperator::Taubin,
                               SmoothingOperator::Laplace, SmoothingOperator::Geometric}) {
    SmoothingOptions options;
    options.op = op;
    options.iterations = 4;
    options.rebuildEvery = 3;
    options.mask.resize(noisy.size());
    for (std::size_t i = 0; i < noisy.size(); ++i) options.mask[i] = noisy.positions[i].x() < 0.5;
    const SmoothingResult a = smoothPointCloud(noisy, options);
    for (std::size_t i = 0; i < perm.size(); ++i)
      options.mask[i] = noisy.positions[perm[i]].x() < 0.5;
    const SmoothingResult b = smoothPointCloud(shuffled, options);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < perm.size(); ++i)
      differ += std::memcmp(b.cloud.positions[i].data(), a.cloud.positions[perm[i]].data(),
                            sizeof(Eigen::Vector3d)) != 0;
    EXPECT_EQ(differ, 0u) << "operator " << int(op);
    EXPECT_EQ(a.fallbacks, b.fallbacks);
    EXPECT_NEAR(a.meanDisplacement, b.meanDisplacement, 1e-12 * a.meanDisplacement);  // sums
    if (noisy.hasNormals())
      for (std::size_t i = 0; i < perm.size(); ++i)
        differ += std::memcmp(b.cloud.normals[i].data(), a.cloud.normals[perm[i]].data(),
                              sizeof(Eigen::Vector3f)) != 0;
    EXPECT_EQ(differ, 0u) << "normals, operator " << int(op);
  }
}

TEST(Smoothing, PrecomputedNeighbourhoodsGiveTheSameResult) {
  const PointCloud noisy = noisySphere(4000, 0.01, 71);
  SmoothingOptions options;
  options.iterations = 4;
  NeighbourhoodOptions nbOptions;
  const Neighbourhoods nb = computeNeighbourhoods(noisy.positions, nbOptions);
  const SmoothingResult given = smoothPointCloud(noisy, nb, options);
  const SmoothingResult own = smoothPointCloud(noisy, options);
  EXPECT_EQ(given.neighbourhoodBuilds, 0u);
  EXPECT_EQ(std::memcmp(given.cloud.positions.data(), own.cloud.positions.data(),
                        sizeof(Eigen::Vector3d) * noisy.size()),
            0);
  // Neighbourhoods of another cloud are refused.
  const PointCloud other = noisySphere(100, 0.01, 72);
  EXPECT_THROW(smoothPointCloud(other, nb, options), InputError);
}

TEST(Smoothing, BoundaryPointsCanBeKeptFixed) {
  // A curved open patch (a paraboloid cap) so that boundary points would move.
  PointCloud patch = jitteredPlane(25, 25, 0.2, 81);
  for (auto& p : patch.positions) {
    p.z() = 0.02 * ((p.x() - 12) * (p.x() - 12) + (p.y() - 12) * (p.y() - 12));
  }
  NeighbourhoodOptions nbOptions;
  const Neighbourhoods nb = computeNeighbourhoods(patch.positions, nbOptions);
  SmoothingOptions options;
  options.boundary = BoundaryPolicy::Fixed;
  const SmoothingResult r = smoothPointCloud(patch, nb, options);
  std::size_t boundary = 0;
  for (std::size_t i = 0; i < patch.size(); ++i) {
    if (!nb.isBoundary(i)) continue;
    ++boundary;
    EXPECT_EQ(r.cloud.positions[i], patch.positions[i]) << "boundary point " << i;
  }
  EXPECT_GT(boundary, 0u);
  options.boundary = BoundaryPolicy::Smooth;
  const SmoothingResult s = smoothPointCloud(patch, nb, options);
  EXPECT_GT(s.maxDisplacement, 0.0);
}

TEST(Smoothing, KeepsAttributesAndOrientsRefittedNormals) {
  PointCloud c = test::sphere(3000, 1.0, Eigen::Vector3d::Zero(), 91, /*withNormals=*/true);
  std::mt19937_64 rng(92);
  std::normal_distribution<double> g(0.0, 0.01);
  for (auto& p : c.positions) p += Eigen::Vector3d(g(rng), g(rng), g(rng));
  c.colors.assign(c.size(), Eigen::Vector3f(0.2f, 0.4f, 0.6f));
  ScalarField confidence{"confidence", "float", std::vector<double>(c.size(), 0.5)};
  c.scalars.push_back(confidence);
  const SmoothingResult r = smoothPointCloud(c);
  ASSERT_TRUE(r.cloud.hasColors());
  EXPECT_EQ(r.cloud.colors, c.colors);
  ASSERT_NE(r.cloud.scalar("confidence"), nullptr);
  EXPECT_EQ(r.cloud.scalar("confidence")->values, confidence.values);
  ASSERT_TRUE(r.cloud.hasNormals());
  // Refitted normals keep the outward orientation of the input and are closer to the true
  // normal than the noise tilts the planes (k = 8 planes on 1 % noise tilt by a few degrees).
  constexpr double kMaxTiltCos = 0.9;  // about 26 degrees
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d truth = r.cloud.positions[i].normalized();
    EXPECT_GT(r.cloud.normals[i].cast<double>().dot(truth), kMaxTiltCos) << "point " << i;
  }
  SmoothingOptions options;
  options.updateNormals = false;
  EXPECT_FALSE(smoothPointCloud(c, options).cloud.hasNormals());
}

TEST(Smoothing, ZeroIterationsReturnTheInput) {
  const PointCloud noisy = noisySphere(500, 0.01, 95);
  SmoothingOptions options;
  options.iterations = 0;
  const SmoothingResult r = smoothPointCloud(noisy, options);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.cloud.positions, noisy.positions);
  EXPECT_EQ(r.meanDisplacement, 0.0);
}

TEST(Smoothing, ProgressCanCancel) {
  const PointCloud noisy = noisySphere(5000, 0.01, 97);
  SmoothingOptions options;
  options.progress = [](const std::string& stage, double fraction) {
    return !(stage == "smoothing" && fraction > 0.0);
  };
  EXPECT_THROW(smoothPointCloud(noisy, options), Cancelled);
}

// ---------------------------------------------------------------------------------------------
// Bad and degenerate input.

TEST(Smoothing, RefusesBadInput) {
  PointCloud empty;
  EXPECT_THROW(smoothPointCloud(empty), InputError);
  PointCloud few = test::planeGrid(2, 4);  // 8 points, k = 8 needs 9
  EXPECT_THROW(smoothPointCloud(few), InputError);
  PointCloud one;
  one.positions.emplace_back(1, 2, 3);
  EXPECT_THROW(smoothPointCloud(one), InputError);

  PointCloud withNan = test::planeGrid(5, 5);
  withNan.positions[7].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    smoothPointCloud(withNan);
    ADD_FAILURE() << "NaN accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 7"), std::string::npos) << e.what();
  }

  const PointCloud grid = test::planeGrid(5, 5);
  SmoothingOptions options;
  options.iterations = -1;
  EXPECT_THROW(smoothPointCloud(grid, options), InputError);
  options = {};
  options.lambda = 0.0;
  EXPECT_THROW(smoothPointCloud(grid, options), InputError);
  options = {};
  options.mu = std::numeric_limits<double>::infinity();
  EXPECT_THROW(smoothPointCloud(grid, options), InputError);
  options = {};
  options.mask.assign(3, true);
  EXPECT_THROW(smoothPointCloud(grid, options), InputError);
}

// The message validate() throws for `o`, or "" when it accepts them.
std::string refusal(const SmoothingOptions& o) {
  try {
    validate(o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Smoothing, ValidateNamesTheOptionAndItsValue) {
  SmoothingOptions o;
  EXPECT_EQ(refusal(o), "") << "the defaults are valid";
  EXPECT_EQ(o.lambda, kTaubinLambda);
  EXPECT_EQ(o.mu, kTaubinMu);
  EXPECT_LT(kTaubinMu, -kTaubinLambda) << "Taubin's condition mu < -lambda < 0";
  o.neighbourhood.k = 300;
  EXPECT_EQ(refusal(o), "k = 300: must be 3 to 255") << "the neighbourhood options first";
  o = {};
  o.iterations = -1;
  EXPECT_EQ(refusal(o), "iterations = -1: must be >= 0");
  o.iterations = 0;
  EXPECT_EQ(refusal(o), "");
  o = {};
  o.lambda = 0.0;
  EXPECT_EQ(refusal(o), "lambda = 0: must be a finite number > 0");
  o.lambda = std::numeric_limits<double>::infinity();
  EXPECT_EQ(refusal(o), "lambda = inf: must be a finite number > 0");
  o.lambda = -0.5;
  EXPECT_EQ(refusal(o), "lambda = -0.5: must be a finite number > 0");
  o = {};
  o.mu = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refusal(o), "mu = nan: must be finite");
  o.mu = 0.25;  // not Taubin's condition, but a user's experiment: only finiteness is required
  EXPECT_EQ(refusal(o), "");
  o = {};
  o.rebuildEvery = -2;
  EXPECT_EQ(refusal(o), "rebuild every = -2: must be >= 0 (0 = once at the start)");
}

TEST(Smoothing, BothEntryPointsValidateBeforeLookingAtTheCloud) {
  SmoothingOptions o;
  o.neighbourhood.k = 300;
  const PointCloud empty;
  try {
    smoothPointCloud(empty, o);
    ADD_FAILURE() << "k = 300 accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "k = 300: must be 3 to 255");
  }
  const PointCloud grid = test::planeGrid(5, 5);
  const Neighbourhoods nb = computeNeighbourhoods(grid.positions);
  o = {};
  o.iterations = -1;
  try {
    smoothPointCloud(grid, nb, o);
    ADD_FAILURE() << "iterations = -1 accepted with given neighbourhoods";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "iterations = -1: must be >= 0");
  }
}

// Documented at smoothPointCloud: every candidate is a copy of the point, so every ring is
// empty and nothing moves.
TEST(Smoothing, AllPointsEqualComeBackUnchanged) {
  PointCloud same;
  same.positions.assign(20, Eigen::Vector3d(1, -2, 3));
  for (const SmoothingOperator op : {SmoothingOperator::Linsen, SmoothingOperator::Taubin,
                                     SmoothingOperator::Laplace, SmoothingOperator::Geometric}) {
    SmoothingOptions options;
    options.op = op;
    const SmoothingResult r = smoothPointCloud(same, options);
    EXPECT_EQ(r.cloud.positions, same.positions) << "bit-identical";
    EXPECT_EQ(r.iterations, options.iterations);
    EXPECT_EQ(r.meanDisplacement, 0.0);
    EXPECT_EQ(r.maxDisplacement, 0.0);
    EXPECT_EQ(r.smoothedPoints, same.size()) << "all were allowed to move";
    EXPECT_EQ(r.fallbacks, 0u) << "an empty ring has no weights to fall back from";
  }
}

// Documented at smoothPointCloud: rings of at most two members (the nearest candidate on each
// side), all boundary rings; uniform fallback weights move the points along the line only.
TEST(Smoothing, CollinearPointsMoveAlongTheirLineWithUniformWeights) {
  PointCloud line;
  const Eigen::Vector3d origin(1, 2, 3), direction = Eigen::Vector3d(1, -1, 2).normalized();
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> t(0.0, 10.0);
  std::vector<double> along;
  for (int i = 0; i < 60; ++i) {
    along.push_back(t(rng));
    line.positions.push_back(origin + along.back() * direction);
  }
  const Neighbourhoods nb = computeNeighbourhoods(line.positions, NeighbourhoodOptions{});
  for (std::size_t i = 0; i < line.size(); ++i) {
    EXPECT_TRUE(nb.isBoundary(i)) << "no ring closes on a line";
    // The nearest point on each side (one at the ends): 60 points over 10 units leave no gap
    // near the ~4 units that the 24 candidates (3k) span on one side.
    std::set<std::uint32_t> expected;
    std::uint32_t below = 0, above = 0;
    double gapBelow = std::numeric_limits<double>::infinity(), gapAbove = gapBelow;
    for (std::uint32_t j = 0; j < line.size(); ++j) {
      const double d = along[j] - along[i];
      if (d < 0 && -d < gapBelow) gapBelow = -d, below = j;
      if (d > 0 && d < gapAbove) gapAbove = d, above = j;
    }
    if (std::isfinite(gapBelow)) expected.insert(below);
    if (std::isfinite(gapAbove)) expected.insert(above);
    const auto ring = nb.ring(i);
    EXPECT_EQ(std::set<std::uint32_t>(ring.begin(), ring.end()), expected) << "point " << i;
  }
  const SmoothingResult r = smoothPointCloud(line, nb, SmoothingOptions{});
  EXPECT_EQ(r.fallbacks, line.size()) << "every point has a ring, and no rhombus has an area";
  EXPECT_GT(r.maxDisplacement, 0.0) << "smoothed, not refused or left alone";
  constexpr double kOffLine = 1e-12;  // coordinates ~10, rounding only
  for (const auto& p : r.cloud.positions) {
    const Eigen::Vector3d d = p - origin;
    EXPECT_LT((d - d.dot(direction) * direction).norm(), kOffLine);
  }
  EXPECT_EQ(smoothPointCloud(line).cloud.positions, r.cloud.positions)
      << "the same neighbourhoods computed inside give the same bits";
  // The geometric operator: rings of two members have no normal, so it takes the paper's
  // operator alone (uniform here), the same bits as linsen.
  SmoothingOptions geometricOptions;
  geometricOptions.op = SmoothingOperator::Geometric;
  const SmoothingResult g = smoothPointCloud(line, nb, geometricOptions);
  EXPECT_EQ(g.cloud.positions, r.cloud.positions);
  EXPECT_EQ(g.fallbacks, line.size());

  SmoothingOptions fixed;
  fixed.boundary = BoundaryPolicy::Fixed;
  const SmoothingResult still = smoothPointCloud(line, fixed);
  EXPECT_EQ(still.cloud.positions, line.positions) << "every point is a boundary point";
  EXPECT_EQ(still.maxDisplacement, 0.0);
}

TEST(Smoothing, DuplicatedPointsGiveFiniteResults) {
  PointCloud twice = jitteredPlane(12, 12, 0.2, 101);
  const auto copy = twice.positions;
  twice.positions.insert(twice.positions.end(), copy.begin(), copy.end());
  for (auto& p : twice.positions) p.z() = 0.05 * p.x() * p.y();
  const SmoothingResult r = smoothPointCloud(twice);
  for (const auto& p : r.cloud.positions) EXPECT_TRUE(p.allFinite());
}

// ---------------------------------------------------------------------------------------------
// Real data: the Stanford bunny scans and the reference mesh bun_zipper.

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// Point-to-mesh distance, restricted to the triangles around the nearest mesh vertices (the
// reference is dense, ~1 mm edges, so the closest triangle is among those).
class MeshDistance {
 public:
  explicit MeshDistance(const TriangleMesh& mesh)
      : mesh_(mesh), index_(mesh.vertices.positions), incident_(mesh.vertices.size()) {
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      for (auto v : mesh.faces[f]) incident_[v].push_back(std::uint32_t(f));
    }
  }
  double operator()(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Neighbour& n : index_.nearest(p, 6)) {
      for (auto f : incident_[n.index]) {
        const auto& t = mesh_.faces[f];
        const auto& v = mesh_.vertices.positions;
        best = std::min(best, (closestOnTriangle(p, v[t[0]], v[t[1]], v[t[2]]) - p).norm());
      }
    }
    return best;
  }

 private:
  const TriangleMesh& mesh_;
  KnnIndex index_;
  std::vector<std::vector<std::uint32_t>> incident_;
};

// Mean distance to the mesh over the points within `maxDistance` (the scans see parts of the
// platform and strays that the reference lacks; the same points are used before and after).
double meanDistance(const MeshDistance& distance, const std::vector<Eigen::Vector3d>& points,
                    const std::vector<bool>& use) {
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!use[i]) continue;
    s += distance(points[i]);
    ++n;
  }
  return s / double(std::max<std::size_t>(n, 1));
}

// The pose of `scan` in bun.conf: p_world = R(q)^T p + t, q = (qx, qy, qz, qw) scalar-last.
bool scanPose(const std::filesystem::path& conf, const std::string& scan, Eigen::Matrix3d& r,
              Eigen::Vector3d& t) {
  std::ifstream in(conf);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string kind, file;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(s >> kind >> file >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) continue;
    if (kind != "bmesh" || file != scan) continue;
    r = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().transpose();
    t = Eigen::Vector3d(tx, ty, tz);
    return true;
  }
  return false;
}

TEST(SmoothingRealData, BunnyScansStayCloseToTheReferenceMesh) {
  PF_REQUIRE_DATA(zipper, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  PF_REQUIRE_DATA(conf, test::sharedData("stanford-bunny/data/bun.conf"));
  const TriangleMesh reference = readMesh(zipper);
  const MeshDistance distance(reference);
  // Points further than this from the reference are not on the bunny (platform, strays).
  constexpr double kOnSurface = 0.002;  // 2 mm, the scans' registration error is ~0.5 mm
  for (const std::string scan : {"bun000.ply", "bun045.ply"}) {
    PF_REQUIRE_DATA(file, test::sharedData("stanford-bunny/data/" + scan));
    PointCloud cloud = readPointCloud(file);
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    ASSERT_TRUE(scanPose(conf, scan, r, t)) << scan;
    for (auto& p : cloud.positions) p = r * p + t;

    const SmoothingResult smoothed = smoothPointCloud(cloud);
    std::vector<bool> use(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      use[i] = distance(cloud.positions[i]) < kOnSurface;
    const double before = meanDistance(distance, cloud.positions, use);
    const double after = meanDistance(distance, smoothed.cloud.positions, use);
    EXPECT_LE(after, before) << scan << ": point-to-triangle distance before " << before
                             << ", after " << after;
    // Smoothing does not drag the scan away: the displacement is of the order of the noise.
    EXPECT_LT(smoothed.meanDisplacement, kOnSurface) << scan;
  }
}

TEST(SmoothingRealData, WeightsSumToOneOnABunnyScan) {
  PF_REQUIRE_DATA(file, test::sharedData("stanford-bunny/data/bun000.ply"));
  const PointCloud cloud = readPointCloud(file);
  const Neighbourhoods nb = computeNeighbourhoods(cloud.positions, NeighbourhoodOptions{});
  std::size_t geometric = 0;
  std::vector<Eigen::Vector3d> ring;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ring.clear();
    for (auto q : nb.ring(i)) ring.push_back(cloud.positions[q]);
    const RingWeights w = linsenWeights(cloud.positions[i], ring, !nb.isBoundary(i));
    // Real rings are far less regular than the random ones above: weights up to ~1e3 occur
    // where a rhombus is nearly degenerate, hence a tolerance scaled by their magnitude.
    double magnitude = 1.0;
    for (double g : w.gamma) magnitude = std::max(magnitude, std::abs(g));
    ASSERT_NEAR(sum(w.gamma), 1.0, kWeightTolerance * 10 * magnitude) << "point " << i;
    geometric += !w.fallback;
  }
  EXPECT_GT(geometric, cloud.size() * 9 / 10);
}

// The geometric operator on a noisy sampling of CGAL's bunny (the default data): the RMS
// distance to the true surface after 10 iterations within 1.2x of Taubin's.
TEST(GeometricSmoothing, RemovesNoiseOnABunnySamplingLikeTaubin) {
  PF_REQUIRE_DATA(file, test::defaultData("meshes/bunny00.off"));
  const TriangleMesh mesh = readFile(file).mesh;
  PointCloud noisy = sampleSurface(mesh, 20000, 35);
  // Noise along the surface normal, a third of the mean point spacing sqrt(area / n).
  double area = 0.0;
  const auto& v = mesh.vertices.positions;
  for (const auto& f : mesh.faces)
    area += 0.5 * (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]).norm();
  const double sigma = std::sqrt(area / double(noisy.size())) / 3.0;
  std::mt19937_64 rng(36);
  std::normal_distribution<double> g(0.0, sigma);
  for (std::size_t i = 0; i < noisy.size(); ++i)
    noisy.positions[i] += g(rng) * noisy.normals[i].cast<double>();
  noisy.normals.clear();
  const MeshDistance distance(mesh);
  auto rms = [&](const PointCloud& c) {
    double s = 0.0;
    for (const auto& p : c.positions) s += distance(p) * distance(p);
    return std::sqrt(s / double(c.size()));
  };
  SmoothingOptions options;
  options.iterations = 10;
  options.op = SmoothingOperator::Taubin;
  const double taubin = rms(smoothPointCloud(noisy, options).cloud);
  options.op = SmoothingOperator::Geometric;
  const double geometric = rms(smoothPointCloud(noisy, options).cloud);
  options.op = SmoothingOperator::Linsen;
  const double linsen = rms(smoothPointCloud(noisy, options).cloud);
  const double before = rms(noisy);
  EXPECT_LE(geometric, kWithinTaubin * taubin)
      << "before " << before << ", taubin " << taubin << ", linsen " << linsen;
  EXPECT_LT(geometric, before);
}

}  // namespace
}  // namespace pf::pointcloud
