#pragma once
// Image metrics of a candidate rendering against a reference rendering from the same camera:
// PSNR and SSIM of the shaded images, depth RMSE and normal-angle error where both hit,
// coverage and silhouette IoU; per view and aggregated over views.

#include "eval/renderer.h"

#include <opencv2/core.hpp>

#include <cstddef>
#include <optional>
#include <vector>

namespace pf::eval {

/// PSNR of identical images is infinite; it is reported as this many decibels instead.
constexpr double kPsnrCapDb = 100.0;

/// PSNR in dB of two 8-bit images of the same size and type: 10 log10(255^2 / MSE), MSE over
/// all pixels and channels (OpenCV quality::QualityPSNR), capped at kPsnrCapDb.
double psnr(const cv::Mat& reference, const cv::Mat& candidate);

/// Mean SSIM (Wang et al. 2004) of two 8-bit single-channel images of the same size: Gaussian
/// window 11 x 11, sigma 1.5, C1 = (0.01 * 255)^2, C2 = (0.03 * 255)^2 (OpenCV
/// quality::QualitySSIM); 1 for identical images.
double ssim(const cv::Mat& reference, const cv::Mat& candidate);

/// The figures of one view.
struct ViewMetrics {
  double psnr = 0.0;  ///< dB, shaded images, capped at kPsnrCapDb
  double ssim = 0.0;  ///< shaded images
  /// RMS z-depth difference over pixels both hit, model units; nullopt when none are.
  std::optional<double> depthRmse;
  /// Mean and median angle between the shading normals over pixels both hit, degrees.
  std::optional<double> normalErrorDeg;
  std::optional<double> normalErrorMedianDeg;
  /// Share of the reference's hit pixels the candidate hits too; nullopt when the reference
  /// hits nothing.
  std::optional<double> coverage;
  /// |both hit| / |either hit|; nullopt when neither hits anything.
  std::optional<double> silhouetteIou;
  std::size_t referencePixels = 0;  ///< pixels the reference hits
  std::size_t candidatePixels = 0;  ///< pixels the candidate hits
  std::size_t bothPixels = 0;       ///< pixels both hit
};

/// Per-pixel error images of one view, for pictures: depth difference (model units) and
/// normal angle (degrees), both CV_32FC1 and valid where `both` (CV_8UC1) is 255; and the
/// absolute shaded difference (CV_8UC1).
struct ViewErrors {
  cv::Mat depthError;
  cv::Mat normalErrorDeg;
  cv::Mat both;
  cv::Mat shadedDifference;
};

/// Compares `candidate` with `reference` (same camera, same size). `errors`, when given, gets
/// the per-pixel error images. Throws InputError when the sizes differ.
ViewMetrics compareViews(const RenderedView& reference, const RenderedView& candidate,
                         ViewErrors* errors = nullptr);

/// The figures over all views: PSNR and SSIM are means over views; depth RMSE pools the
/// squared differences of every pixel both hit; the normal error is the mean (and median)
/// over those pixels; coverage and IoU pool the pixel counts.
struct ImageMetrics {
  double psnr = 0.0;
  double ssim = 0.0;
  std::optional<double> depthRmse;
  std::optional<double> normalErrorDeg;
  std::optional<double> normalErrorMedianDeg;
  std::optional<double> coverage;
  std::optional<double> silhouetteIou;
  std::vector<ViewMetrics> views;
};

/// Accumulates views one at a time (pixel errors are pooled, so the median is over pixels).
class ImageMetricsAccumulator {
 public:
  /// Compares one view pair and adds it; returns its figures.
  ViewMetrics add(const RenderedView& reference, const RenderedView& candidate,
                  ViewErrors* errors = nullptr);
  /// The aggregate of everything added.
  ImageMetrics result() const;

 private:
  std::vector<ViewMetrics> views_;
  double depthSquares_ = 0.0;
  std::vector<float> normalAngles_;
};

}  // namespace pf::eval
