// Tests of pointcloud/spectrum.h (Linsen 2001, Section 6.2): which records each filter touches
// (exact), and on a bumpy sphere: low-pass removes high-frequency energy and keeps the mean
// radius, enhancement adds energy, a stop band leaves the finest details; bad bands.

#include "pointcloud/spectrum.h"

#include "pointcloud/reduction.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include <cmath>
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

// Zeroed details put points at p' = sum gamma_i q_i of their rings, inside the convex sphere by
// the ring's sag (~ (1.5 spacing)^2 / 2 = 1.4e-3 for the finest rings, spacing 0.035): the mean
// radius is kept to that.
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
  // the high pattern goes, while the low one, resolved by the coarse level, stays.
  EXPECT_LT(a.high, 0.5 * kHighAmplitude);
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
