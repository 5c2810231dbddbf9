// Tests of pointcloud/spectrum.h (Linsen 2001, Section 6.2): which records each filter touches
// (exact), and on a bumpy sphere: low-pass removes high-frequency energy and keeps the mean
// radius, enhancement adds energy, a stop band leaves the finest details; bad bands.

#include "pointcloud/spectrum.h"

#include "pointcloud/knn.h"
#include "pointcloud/reduction.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

namespace pf::pointcloud {
namespace {

// Reinsertion of unfiltered details repeats the reduction's arithmetic: a few ulps.
constexpr double kRestoreTolerance = 1e-9;

// A unit sphere with two radial bump patterns b_f(u) = sin(f u_x) sin(f u_y) sin(f u_z): a low
// frequency (f = 3, wavelength ~2, which the 200 coarse points resolve) of amplitude 0.05 and a
// high one (f = 20, wavelength ~0.3 or 9 spacings of the 10,000 points, finer than the levels
// below ~5 %) of amplitude 0.01.
constexpr double kLowFrequency = 3, kHighFrequency = 20;
constexpr double kLowAmplitude = 0.05, kHighAmplitude = 0.01;
double bump(double f, const Eigen::Vector3d& u) {
  return std::sin(f * u.x()) * std::sin(f * u.y()) * std::sin(f * u.z());
}
PointCloud bumpySphere() {
  PointCloud c = test::fibonacciSphere(10000);
  for (auto& p : c.positions)
    p *= 1.0 + kLowAmplitude * bump(kLowFrequency, p) + kHighAmplitude * bump(kHighFrequency, p);
  return c;
}

double meanRadius(const PointCloud& c) {
  double s = 0;
  for (const auto& p : c.positions) s += p.norm();
  return s / double(c.size());
}

// The amplitudes of the two patterns in the radii: least squares of |p| - 1 on b_3 and b_20.
struct Amplitudes {
  double low = 0, high = 0;
};
Amplitudes amplitudes(const PointCloud& c) {
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Vector2d atr = Eigen::Vector2d::Zero();
  for (const auto& p : c.positions) {
    const Eigen::Vector2d row(bump(kLowFrequency, p.normalized()),
                              bump(kHighFrequency, p.normalized()));
    ata += row * row.transpose();
    atr += row * (p.norm() - 1.0);
  }
  const Eigen::Vector2d x = ata.ldlt().solve(atr);
  return {x[0], x[1]};
}

// Zeroed details put points on the chords of their rings, inside the convex sphere by the
// ring's sag (~ (1.5 spacing)^2 / 2 = 1.4e-3 for the finest rings, spacing 0.035); the fairing
// of filteredCloud lifts them towards the points kept, which the reduction chose among the
// bumps' extremes, outside by about as much: the mean radius is kept to that.
constexpr double kSag = 2e-3;

class BumpySphere : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cloud_ = new PointCloud(bumpySphere());
    ReductionOptions o;
    o.keepFraction = 0.02;
    hierarchy_ = new MultiresolutionHierarchy(reducePointCloud(*cloud_, o).hierarchy);
  }
  static void TearDownTestSuite() {
    delete cloud_;
    delete hierarchy_;
  }
  static PointCloud* cloud_;
  static MultiresolutionHierarchy* hierarchy_;
};
PointCloud* BumpySphere::cloud_ = nullptr;
MultiresolutionHierarchy* BumpySphere::hierarchy_ = nullptr;

TEST_F(BumpySphere, GainsFollowTheLevels) {
  const MultiresolutionHierarchy& h = *hierarchy_;
  ASSERT_EQ(h.coarse.size(), 200u);
  ASSERT_EQ(h.records(), 9800u);
  // Record r is the (200 + 9800 - r)-th point: the first deleted is the finest.
  EXPECT_EQ(recordLevelPoints(h, 0), 10000u);
  EXPECT_EQ(recordLevelPoints(h, 9799), 201u);
  auto count = [](const std::vector<double>& g, double value) {
    std::size_t n = 0;
    for (double x : g) n += x == value ? 1 : 0;
    return n;
  };
  // Low pass at 25 %: the records finer than 2500 points are zeroed, the first 7500.
  const auto low = spectrumGains(h, lowPassFilter(0.25));
  EXPECT_EQ(count(low, 0.0), 7500u);
  for (std::size_t r = 0; r < 7500; ++r) EXPECT_EQ(low[r], 0.0) << r;
  EXPECT_EQ(count(spectrumGains(h, lowPassFilter(1.0)), 1.0), 9800u);
  EXPECT_EQ(count(spectrumGains(h, lowPassFilter(0.0)), 0.0), 9800u);
  // Stop band (10 %, 50 %]: points 1001 .. 5000, records 5000 .. 8999.
  const auto stop = spectrumGains(h, stopBandFilter(0.1, 0.5));
  EXPECT_EQ(count(stop, 0.0), 4000u);
  for (std::size_t r = 5000; r < 9000; ++r) EXPECT_EQ(stop[r], 0.0) << r;
  EXPECT_EQ(stop[4999], 1.0);
  EXPECT_EQ(stop[9000], 1.0);
  EXPECT_EQ(count(spectrumGains(h, enhanceFilter(2.5)), 2.5), 9800u);
  EXPECT_EQ(count(spectrumGains(h, enhanceFilter(2.5, 0.5, 1.0)), 2.5), 5000u);
}

TEST_F(BumpySphere, NoFilterRestoresTheCloud) {
  for (const SpectrumFilter& f : {lowPassFilter(1.0), enhanceFilter(1.0)}) {
    const LevelCloud out = filteredCloud(*hierarchy_, f);
    ASSERT_EQ(out.cloud.size(), cloud_->size());
    for (std::size_t i = 0; i < out.cloud.size(); ++i)
      ASSERT_LT((out.cloud.positions[i] - cloud_->positions[i]).norm(), kRestoreTolerance);
  }
  const Amplitudes a = amplitudes(*cloud_);  // the fit recovers the construction
  EXPECT_NEAR(a.low, kLowAmplitude, 1e-3 * kLowAmplitude);
  EXPECT_NEAR(a.high, kHighAmplitude, 1e-2 * kHighAmplitude);
}

TEST_F(BumpySphere, LowPassRemovesHighFrequenciesAndKeepsTheMeanRadius) {
  const LevelCloud low = filteredCloud(*hierarchy_, lowPassFilter(0.05));
  ASSERT_EQ(low.cloud.size(), cloud_->size());
  const Amplitudes a = amplitudes(low.cloud);
  // The 500 points of the 5 % level cannot carry a wavelength of 0.3 (spacing 0.16): most of
  // the high pattern goes, while the low one, resolved by the coarse level, stays. (The stable
  // reinsertion of filteredCloud left 0.56 of the high amplitude on the chords of the kept
  // points, the paper's reinsertion under 0.5; with the fairing of the detail-less points 0.26
  // is left, aliased in the points kept.)
  EXPECT_LT(a.high, 0.4 * kHighAmplitude);
  EXPECT_GT(a.low, 0.9 * kLowAmplitude);
  EXPECT_NEAR(meanRadius(low.cloud), meanRadius(*cloud_), kSag);
}

TEST_F(BumpySphere, EnhancementAddsHighFrequencies) {
  const LevelCloud up = filteredCloud(*hierarchy_, enhanceFilter(2.0, 0.1, 1.0));
  const Amplitudes a = amplitudes(up.cloud);
  EXPECT_GT(a.high, 1.3 * kHighAmplitude);
  EXPECT_NEAR(a.low, kLowAmplitude, 0.05 * kLowAmplitude);
  EXPECT_NEAR(meanRadius(up.cloud), meanRadius(*cloud_), kSag);
  const LevelCloud down = filteredCloud(*hierarchy_, enhanceFilter(0.5, 0.1, 1.0));
  EXPECT_LT(amplitudes(down.cloud).high, kHighAmplitude);
}

TEST_F(BumpySphere, StopBandLeavesTheFinestDetails) {
  const MultiresolutionHierarchy filtered = filterSpectrum(*hierarchy_, stopBandFilter(0.02, 0.05));
  const std::size_t above = levelPoints(*hierarchy_, 0.05);
  const std::size_t below = levelPoints(*hierarchy_, 0.02);
  for (std::size_t r = 0; r < filtered.records(); ++r) {
    const std::size_t points = recordLevelPoints(filtered, r);
    if (points > below && points <= above)
      ASSERT_EQ(filtered.details[r], Eigen::Vector3d::Zero()) << r;
    else  // finer (or coarser) than the band: untouched, bit for bit
      ASSERT_EQ(filtered.details[r], hierarchy_->details[r]) << r;
  }
  // Rings, weights and the coarse level are those of the original.
  EXPECT_EQ(filtered.ringIds, hierarchy_->ringIds);
  EXPECT_EQ(filtered.gammas, hierarchy_->gammas);
  EXPECT_EQ(filtered.coarse.positions, hierarchy_->coarse.positions);
  // In the cloud: the fine pattern survives (Figure 13c: ridges and peaks remain) while the
  // coarser shape is flattened.
  const LevelCloud out = filteredCloud(*hierarchy_, stopBandFilter(0.02, 0.05));
  ASSERT_EQ(out.cloud.size(), cloud_->size());
  const Amplitudes a = amplitudes(out.cloud);
  EXPECT_GT(a.high, 0.8 * kHighAmplitude);
  EXPECT_LT(a.low, 0.98 * kLowAmplitude);
}

// Stable low-pass filters (issue 20): a bumpy unit sphere of 60,000 random points reduced to
// 1 %, low-passed at 1, 2, 5 and 10 %. (1) No point moves farther from its original than the
// largest detail removed (the details of the records finer than the level); (2) the roughness
// (RMS distance of each point to the least-squares plane of itself and its 8 nearest input
// neighbours, the same ids before and after) does not grow; (3) nor does the radial spread;
// (4) the mean radius is kept.
PointCloud bumpySphere60k() {
  PointCloud c = test::sphere(60000, 1.0, Eigen::Vector3d::Zero(), 61);
  for (auto& p : c.positions)
    p *= 1.0 + kLowAmplitude * bump(kLowFrequency, p) + kHighAmplitude * bump(kHighFrequency, p);
  return c;
}

double roughness(const std::vector<Eigen::Vector3d>& p, const KnnGraph& near) {
  double sum = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    Eigen::Vector3d c = p[i];
    for (int x = 0; x < near.k; ++x) c += p[near.indices[i * near.k + x]];
    c /= double(near.k + 1);
    Eigen::Matrix3d cov = (p[i] - c) * (p[i] - c).transpose();
    for (int x = 0; x < near.k; ++x) {
      const Eigen::Vector3d d = p[near.indices[i * near.k + x]] - c;
      cov += d * d.transpose();
    }
    const Eigen::Vector3d n =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
    sum += std::pow((p[i] - c).dot(n), 2);
  }
  return std::sqrt(sum / double(p.size()));
}

// RMS of a per-point measure about its mean, and the mean.
struct Spread {
  double mean = 0, rms = 0;
};
template <typename F>
Spread spread(const std::vector<Eigen::Vector3d>& p, F&& measure) {
  Spread s;
  for (const auto& x : p) s.mean += measure(x);
  s.mean /= double(p.size());
  for (const auto& x : p) s.rms += std::pow(measure(x) - s.mean, 2);
  s.rms = std::sqrt(s.rms / double(p.size()));
  return s;
}
Spread radialSpread(const std::vector<Eigen::Vector3d>& p) {
  return spread(p, [](const Eigen::Vector3d& x) { return x.norm(); });
}

// The same over the points a low pass at `level` keeps (the coarse level and the records whose
// gain is 1), at their input positions: the values a low pass interpolates.
template <typename F>
Spread keptSpread(const PointCloud& cloud, const MultiresolutionHierarchy& h, double level,
                  F&& measure) {
  const std::vector<double> gains = spectrumGains(h, lowPassFilter(level));
  std::vector<Eigen::Vector3d> kept;
  for (std::uint32_t id : h.coarseIds) kept.push_back(cloud.positions[id]);
  for (std::size_t r = 0; r < h.records(); ++r)
    if (gains[r] != 0.0) kept.push_back(cloud.positions[h.recordIds[r]]);
  return spread(kept, measure);
}

// Rounding of the reinsertion (a few ulps per level) against details of ~1e-3 and more.
constexpr double kRounding = 1e-9;

// What a low pass at `level` did to `cloud` (its hierarchy h; `near` = the 8 nearest of the
// input points): the largest removed detail, the farthest a point moved, the roughness.
struct LowPassFigures {
  double largest = 0, farthest = 0, roughness = 0;
  LevelCloud low;
};
LowPassFigures lowPass(const PointCloud& cloud, const MultiresolutionHierarchy& h, double level,
                       const KnnGraph& near) {
  LowPassFigures f;
  const std::vector<double> gains = spectrumGains(h, lowPassFilter(level));
  for (std::size_t r = 0; r < h.records(); ++r)
    if (gains[r] == 0.0) f.largest = std::max(f.largest, h.details[r].norm());
  f.low = filteredCloud(h, lowPassFilter(level));
  EXPECT_EQ(f.low.cloud.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    f.farthest = std::max(f.farthest, (f.low.cloud.positions[i] - cloud.positions[i]).norm());
  f.roughness = roughness(f.low.cloud.positions, near);
  return f;
}

TEST(SpectrumStability, LowPassOfABumpySphereStaysNearAndSmoothsAtEveryLevel) {
  const PointCloud cloud = bumpySphere60k();
  ReductionOptions o;
  o.keepFraction = 0.01;
  const MultiresolutionHierarchy h = reducePointCloud(cloud, o).hierarchy;
  ASSERT_EQ(h.coarse.size(), 600u);
  const KnnIndex index(cloud.positions);
  const KnnGraph near = index.allNearest(8);
  const double roughIn = roughness(cloud.positions, near);
  const Spread in = radialSpread(cloud.positions);
  // The mean radius: the low pass takes away bumps of mean ~0, the chords between the points
  // kept sag inside (0.0019 at 1 % without the fairing of spectrum.cpp) and the points kept sit
  // outside (the reduction keeps the bumps' extremes: 0.0016 at 1 %); the fairing lies between,
  // within a tenth of the high bumps' amplitude.
  constexpr double kMeanRadius = 0.1 * kHighAmplitude;
  for (double level : {0.01, 0.02, 0.05, 0.1}) {
    const LowPassFigures f = lowPass(cloud, h, level, near);
    ASSERT_GT(f.largest, 0.0);
    // The reinsertion as the paper writes it, p' = sum gamma_i q_i of the filtered ring, for
    // the record (and the report): it throws points off the surface.
    const MultiresolutionHierarchy zeroed = filterSpectrum(h, lowPassFilter(level));
    const LevelCloud paper = reinsert(zeroed, zeroed.coarse.size() + zeroed.records());
    double paperFarthest = 0.0;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      paperFarthest =
          std::max(paperFarthest, (paper.cloud.positions[i] - cloud.positions[i]).norm());
    const Spread out = radialSpread(f.low.cloud.positions);
    const std::string figures =
        "level " + std::to_string(level) + ": largest detail " + std::to_string(f.largest) +
        ", farthest " + std::to_string(f.farthest) + " (paper's reinsertion " +
        std::to_string(paperFarthest) + "), roughness " + std::to_string(roughIn) + " -> " +
        std::to_string(f.roughness) + " (paper's reinsertion " +
        std::to_string(roughness(paper.cloud.positions, near)) + "), radial spread " +
        std::to_string(in.rms) + " -> " + std::to_string(out.rms) + " (paper's reinsertion " +
        std::to_string(radialSpread(paper.cloud.positions).rms) + "), mean radius " +
        std::to_string(in.mean) + " -> " + std::to_string(out.mean);
    std::cout << figures << "\n";
    EXPECT_LE(f.farthest, f.largest + kRounding) << figures;
    // Smoother than the input at both scales: the plane fits of 9 points and the radial spread
    // (the bumps and the noise of the reinsertion about the mean radius); the paper's
    // reinsertion grows both at 1 and 2 %.
    EXPECT_LE(f.roughness, roughIn) << figures;
    EXPECT_LE(out.rms, in.rms) << figures;
    EXPECT_NEAR(out.mean, in.mean, kMeanRadius) << figures;
  }
}

// The same on a torus (R = 1, r = 0.35) whose tube carries a bump of 8 wavelengths around the
// tube and 40 along it (0.10-0.27 long, about the spacing of the 2 % level): the roughness
// falls below the input's. The spread of the distance to the core circle cannot: the points
// kept, fixed, sample the bump at the coarse spacing (aliased) and the reduction keeps its
// extremes (at 2 % their spread is 0.0061 against the input's 0.0050), so the test asks that
// the low pass does not overshoot them: spread and mean no farther than the points kept.
TEST(SpectrumStability, LowPassOfABumpyTorusSmoothsBetweenTheKeptPoints) {
  constexpr double kTube = 0.35, kBump = 0.01;
  PointCloud cloud = test::torus(40000, 1.0, kTube, 41);
  auto core = [](const Eigen::Vector3d& x) -> Eigen::Vector3d {
    const Eigen::Vector3d ring = Eigen::Vector3d(x.x(), x.y(), 0.0).normalized();
    return x - ring;
  };
  for (auto& x : cloud.positions) {
    const Eigen::Vector3d d = core(x);
    const Eigen::Vector3d ring = Eigen::Vector3d(x.x(), x.y(), 0.0).normalized();
    const double theta = std::atan2(x.y(), x.x()), phi = std::atan2(d.z(), d.dot(ring));
    x += kBump * std::sin(40 * theta) * std::sin(8 * phi) * d.normalized();
  }
  ReductionOptions o;
  o.keepFraction = 0.01;
  const MultiresolutionHierarchy h = reducePointCloud(cloud, o).hierarchy;
  const KnnIndex index(cloud.positions);
  const KnnGraph near = index.allNearest(8);
  const double roughIn = roughness(cloud.positions, near);
  auto tube = [&](const Eigen::Vector3d& x) { return core(x).norm(); };
  const Spread in = spread(cloud.positions, tube);
  for (double level : {0.02, 0.05}) {
    const LowPassFigures f = lowPass(cloud, h, level, near);
    const Spread out = spread(f.low.cloud.positions, tube);
    const Spread kept = keptSpread(cloud, h, level, tube);
    const std::string figures =
        "level " + std::to_string(level) + ": roughness " + std::to_string(roughIn) + " -> " +
        std::to_string(f.roughness) + ", tube spread " + std::to_string(in.rms) + " -> " +
        std::to_string(out.rms) + " (kept points " + std::to_string(kept.rms) +
        "), mean tube radius " + std::to_string(in.mean) + " -> " + std::to_string(out.mean) +
        " (kept points " + std::to_string(kept.mean) + ")";
    std::cout << figures << "\n";
    EXPECT_LE(f.farthest, f.largest + kRounding) << figures;
    EXPECT_LE(f.roughness, roughIn) << figures;
    EXPECT_LE(out.rms, std::max(in.rms, kept.rms)) << figures;
    EXPECT_LE(std::abs(out.mean - in.mean), std::abs(kept.mean - in.mean) + 0.1 * kBump)
        << figures;  // 0.1 kBump: as kMeanRadius of the sphere
  }
}

// A plane stays a plane: random points on z = 0 low-passed at any level stay on it (the
// reinsertion moves detail-less points within the plane, the fairing along the normals does
// not move them), and a noisy plane comes out smoother, not beyond its kept points and no
// higher or lower on average.
TEST(SpectrumStability, APlaneStaysAPlaneAndANoisyOneSmooths) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PointCloud plane;
  for (int i = 0; i < 20000; ++i) plane.positions.emplace_back(u(rng), u(rng), 0.0);
  ReductionOptions o;
  o.keepFraction = 0.02;
  // Rounding of the frames and of the fairing's normals, against a unit square.
  constexpr double kFlat = 1e-12;
  {
    const MultiresolutionHierarchy h = reducePointCloud(plane, o).hierarchy;
    for (double level : {0.02, 0.1, 0.5}) {
      const LevelCloud low = filteredCloud(h, lowPassFilter(level));
      for (std::size_t i = 0; i < low.cloud.size(); ++i)
        ASSERT_LT(std::abs(low.cloud.positions[i].z()), kFlat) << level << " " << i;
    }
  }
  constexpr double kNoise = 1e-3;  // spacing ~0.007
  std::normal_distribution<double> noise(0.0, kNoise);
  PointCloud noisy = plane;
  for (auto& x : noisy.positions) x.z() = noise(rng);
  const MultiresolutionHierarchy h = reducePointCloud(noisy, o).hierarchy;
  const KnnIndex index(noisy.positions);
  const KnnGraph near = index.allNearest(8);
  auto height = [](const Eigen::Vector3d& x) { return x.z(); };
  const Spread in = spread(noisy.positions, height);
  const double roughIn = roughness(noisy.positions, near);
  for (double level : {0.02, 0.05, 0.1}) {
    const LowPassFigures f = lowPass(noisy, h, level, near);
    const Spread out = spread(f.low.cloud.positions, height);
    const Spread kept = keptSpread(noisy, h, level, height);
    const std::string figures =
        "level " + std::to_string(level) + ": roughness " + std::to_string(roughIn) + " -> " +
        std::to_string(f.roughness) + ", height RMS " + std::to_string(in.rms) + " -> " +
        std::to_string(out.rms) + " (kept points " + std::to_string(kept.rms) + "), mean " +
        std::to_string(in.mean) + " -> " + std::to_string(out.mean);
    std::cout << figures << "\n";
    EXPECT_LE(f.farthest, f.largest + kRounding) << figures;
    // Much smoother (the noise is what the plane fits see), and no higher than the points kept:
    // the reduction keeps the noise's extremes (their height RMS is 1.6 times the input's at
    // 2 %), so the heights' RMS of the result lies between the input's and theirs.
    EXPECT_LE(f.roughness, 0.5 * roughIn) << figures;
    EXPECT_LE(out.rms, kept.rms) << figures;
    // The mean height: the noise's mean over the kept points, which stay, is ~kNoise/sqrt(400).
    EXPECT_NEAR(out.mean, in.mean, 0.2 * kNoise) << figures;
  }
}

TEST(Spectrum, BadBandsAndEmptyHierarchies) {
  MultiresolutionHierarchy h;
  EXPECT_THROW(spectrumGains(h, lowPassFilter(1.5)), InputError);
  EXPECT_THROW(spectrumGains(h, lowPassFilter(std::nan(""))), InputError);
  EXPECT_THROW(spectrumGains(h, stopBandFilter(0.5, 0.5)), InputError);
  EXPECT_THROW(spectrumGains(h, stopBandFilter(0.6, 0.2)), InputError);
  EXPECT_THROW(spectrumGains(h, stopBandFilter(-0.1, 0.2)), InputError);
  EXPECT_THROW(spectrumGains(h, enhanceFilter(INFINITY)), InputError);
  EXPECT_TRUE(spectrumGains(h, enhanceFilter(2.0)).empty());
  EXPECT_TRUE(filteredCloud(h, lowPassFilter(0.5)).cloud.empty());
}

}  // namespace
}  // namespace pf::pointcloud
