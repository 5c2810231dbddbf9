#include "eval/image_metrics.h"

#include "eval/renderer.h"
#include "pointcloud/progress.h"
#include "tests/eval/shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace pf::eval {
namespace {

// OpenCV's SSIM runs in single precision; the independent one below in double.
constexpr double kSsimAgreement = 1e-4;
// PSNR from the same MSE: only rounding differs.
constexpr double kPsnrAgreement = 1e-9;

cv::Mat pattern(int w, int h) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      m.at<std::uint8_t>(y, x) = std::uint8_t((x * 3 + y * 2) % 200 + ((x / 8 + y / 8) % 2) * 40);
    }
  }
  return m;
}

cv::Mat noisy(const cv::Mat& m, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  cv::Mat out = m.clone();
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) {
      out.at<std::uint8_t>(y, x) =
          std::uint8_t(std::clamp(std::round(m.at<std::uint8_t>(y, x) + noise(rng)), 0.0, 255.0));
    }
  }
  return out;
}

// PSNR = 10 log10(255^2 / MSE), MSE = mean squared difference over all pixels.
double referencePsnr(const cv::Mat& a, const cv::Mat& b) {
  double sum = 0.0;
  for (int y = 0; y < a.rows; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      const double d = double(a.at<std::uint8_t>(y, x)) - b.at<std::uint8_t>(y, x);
      sum += d * d;
    }
  }
  return 10.0 * std::log10(255.0 * 255.0 / (sum / (a.rows * a.cols)));
}

// Index of a reflect-101 border (dcb|abcd|cba), OpenCV's default for GaussianBlur.
int reflect101(int i, int n) {
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
  return i;
}

// Separable Gaussian blur, 11 taps, sigma 1.5, normalised, reflect-101 borders.
std::vector<double> blur(const std::vector<double>& img, int w, int h) {
  double g[11], sum = 0.0;
  for (int i = 0; i < 11; ++i)
    sum += g[i] = std::exp(-double((i - 5) * (i - 5)) / (2.0 * 1.5 * 1.5));
  for (double& v : g) v /= sum;
  std::vector<double> tmp(img.size()), out(img.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double s = 0.0;
      for (int i = 0; i < 11; ++i) s += g[i] * img[y * w + reflect101(x + i - 5, w)];
      tmp[y * w + x] = s;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double s = 0.0;
      for (int i = 0; i < 11; ++i) s += g[i] * tmp[reflect101(y + i - 5, h) * w + x];
      out[y * w + x] = s;
    }
  }
  return out;
}

// SSIM map = ((2 mu_a mu_b + C1)(2 sigma_ab + C2)) / ((mu_a^2 + mu_b^2 + C1)(sigma_a^2 +
// sigma_b^2 + C2)) with local statistics from the Gaussian window; the result is its mean.
double referenceSsim(const cv::Mat& a, const cv::Mat& b) {
  const int w = a.cols, h = a.rows;
  const double c1 = std::pow(0.01 * 255, 2), c2 = std::pow(0.03 * 255, 2);
  std::vector<double> A(w * h), B(w * h), AA(w * h), BB(w * h), AB(w * h);
  for (int i = 0; i < w * h; ++i) {
    A[i] = a.data[i];
    B[i] = b.data[i];
    AA[i] = A[i] * A[i];
    BB[i] = B[i] * B[i];
    AB[i] = A[i] * B[i];
  }
  const auto ma = blur(A, w, h), mb = blur(B, w, h), saa = blur(AA, w, h), sbb = blur(BB, w, h),
             sab = blur(AB, w, h);
  double total = 0.0;
  for (int i = 0; i < w * h; ++i) {
    const double va = saa[i] - ma[i] * ma[i], vb = sbb[i] - mb[i] * mb[i],
                 cov = sab[i] - ma[i] * mb[i];
    total += ((2 * ma[i] * mb[i] + c1) * (2 * cov + c2)) /
             ((ma[i] * ma[i] + mb[i] * mb[i] + c1) * (va + vb + c2));
  }
  return total / (w * h);
}

TEST(ImageMetrics, PsnrAndSsimAgreeWithTheFormulas) {
  const cv::Mat a = pattern(64, 48);
  for (double sigma : {2.0, 10.0, 30.0}) {
    const cv::Mat b = noisy(a, sigma, 7);
    EXPECT_NEAR(psnr(a, b), referencePsnr(a, b), kPsnrAgreement) << "sigma " << sigma;
    EXPECT_NEAR(ssim(a, b), referenceSsim(a, b), kSsimAgreement) << "sigma " << sigma;
  }
  // More noise: lower PSNR and SSIM.
  EXPECT_GT(psnr(a, noisy(a, 2.0, 7)), psnr(a, noisy(a, 10.0, 7)));
  EXPECT_GT(ssim(a, noisy(a, 2.0, 7)), ssim(a, noisy(a, 10.0, 7)));
}

TEST(ImageMetrics, IdenticalImagesGiveTheCapAndOne) {
  const cv::Mat a = pattern(32, 32);
  EXPECT_EQ(psnr(a, a), kPsnrCapDb);
  EXPECT_NEAR(ssim(a, a), 1.0, 1e-6);
  const cv::Mat flat(16, 16, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(psnr(flat, flat), kPsnrCapDb);
  EXPECT_NEAR(ssim(flat, flat), 1.0, 1e-6);
  EXPECT_THROW(psnr(a, flat), InputError);
  EXPECT_THROW(ssim(a, flat), InputError);
}

TEST(ImageMetrics, OneGreyStepEverywhereIsAbout48Db) {
  const cv::Mat a(20, 20, CV_8UC1, cv::Scalar(100)), b(20, 20, CV_8UC1, cv::Scalar(101));
  EXPECT_NEAR(psnr(a, b), 20.0 * std::log10(255.0), kPsnrAgreement);
}

RenderedView renderSquare(double side, double z, int size) {
  Renderer renderer;
  renderer.addMesh(test::square(side, z));
  return renderer.render(lookAt({0, 0, 3}, {0, 0, 0}, Eigen::Vector3d::UnitY(),
                                pointcloud::pinholeFromFov(size, size, 40.0)));
}

TEST(ImageMetrics, ARenderingAgainstItselfIsPerfect) {
  const RenderedView v = renderSquare(1.0, 0.0, 64);
  const ViewMetrics m = compareViews(v, v);
  EXPECT_EQ(m.psnr, kPsnrCapDb);
  EXPECT_NEAR(m.ssim, 1.0, 1e-6);
  ASSERT_TRUE(m.depthRmse && m.coverage && m.silhouetteIou && m.normalErrorDeg);
  EXPECT_EQ(*m.depthRmse, 0.0);
  EXPECT_NEAR(*m.normalErrorDeg, 0.0, 1e-6);
  EXPECT_EQ(*m.coverage, 1.0);
  EXPECT_EQ(*m.silhouetteIou, 1.0);
}

TEST(ImageMetrics, ASmallerCloserSquareScoresAsComputedByHand) {
  const RenderedView ref = renderSquare(1.0, 0.0, 64);
  const RenderedView cand = renderSquare(0.5, 0.1, 64);  // z = 0.1: depth 2.9 instead of 3
  ViewErrors errors;
  const ViewMetrics m = compareViews(ref, cand, &errors);
  const double refHits = cv::countNonZero(ref.mask), candHits = cv::countNonZero(cand.mask);
  ASSERT_TRUE(m.coverage && m.silhouetteIou && m.depthRmse);
  // The candidate lies inside the reference's silhouette.
  EXPECT_EQ(m.bothPixels, std::size_t(candHits));
  EXPECT_DOUBLE_EQ(*m.coverage, candHits / refHits);
  EXPECT_DOUBLE_EQ(*m.silhouetteIou, candHits / refHits);
  EXPECT_NEAR(*m.depthRmse, 0.1, 1e-5);
  EXPECT_LT(m.psnr, kPsnrCapDb);
  EXPECT_LT(m.ssim, 1.0);
  EXPECT_EQ(cv::countNonZero(errors.both), int(candHits));
}

TEST(ImageMetrics, NothingHitLeavesTheFiguresOut) {
  Renderer empty;
  const Camera camera = lookAt({0, 0, 3}, {0, 0, 0}, Eigen::Vector3d::UnitY(),
                               pointcloud::pinholeFromFov(32, 32, 40.0));
  const RenderedView none = empty.render(camera);
  const ViewMetrics both = compareViews(none, none);
  EXPECT_FALSE(both.depthRmse);
  EXPECT_FALSE(both.coverage);
  EXPECT_FALSE(both.silhouetteIou);
  const RenderedView ref = renderSquare(1.0, 0.0, 32);
  const ViewMetrics m = compareViews(ref, none);
  ASSERT_TRUE(m.coverage);
  EXPECT_EQ(*m.coverage, 0.0);
  EXPECT_EQ(*m.silhouetteIou, 0.0);
  EXPECT_FALSE(m.depthRmse);
}

TEST(ImageMetrics, AggregatePoolsPixels) {
  const RenderedView ref = renderSquare(1.0, 0.0, 48);
  const RenderedView same = ref, closer = renderSquare(1.0, 0.2, 48);
  ImageMetricsAccumulator acc;
  const auto a = acc.add(ref, same);
  const auto b = acc.add(ref, closer);
  const ImageMetrics m = acc.result();
  ASSERT_EQ(m.views.size(), 2u);
  EXPECT_DOUBLE_EQ(m.psnr, 0.5 * (a.psnr + b.psnr));
  // Pooled squares: sqrt((0 * n1 + rmse_b^2 * n2) / (n1 + n2)).
  const double expected =
      std::sqrt(*b.depthRmse * *b.depthRmse * b.bothPixels / double(a.bothPixels + b.bothPixels));
  EXPECT_NEAR(*m.depthRmse, expected, 1e-9);
}

}  // namespace
}  // namespace pf::eval
