#include "eval/image_metrics.h"

#include "pointcloud/progress.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualitypsnr.hpp>
#include <opencv2/quality/qualityssim.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pf::eval {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

void checkSameSize(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.size() != b.size() || a.type() != b.type()) {
    throw InputError(std::string(what) + ": the images differ in size or type (" +
                     std::to_string(a.cols) + " x " + std::to_string(a.rows) + " vs " +
                     std::to_string(b.cols) + " x " + std::to_string(b.rows) + ")");
  }
}

double median(std::vector<float> values) {
  if (values.empty()) return 0.0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

// The per-pixel comparison shared by compareViews and the accumulator.
ViewMetrics comparePixels(const RenderedView& ref, const RenderedView& cand, ViewErrors* errors,
                          double* depthSquares, std::vector<float>* angles) {
  checkSameSize(ref.shaded, cand.shaded, "image metrics");
  checkSameSize(ref.depth, cand.depth, "image metrics");
  ViewMetrics m;
  m.psnr = psnr(ref.shaded, cand.shaded);
  m.ssim = ssim(ref.shaded, cand.shaded);
  if (errors) {
    errors->depthError = cv::Mat::zeros(ref.depth.size(), CV_32FC1);
    errors->normalErrorDeg = cv::Mat::zeros(ref.depth.size(), CV_32FC1);
    errors->both = cv::Mat::zeros(ref.depth.size(), CV_8UC1);
    cv::absdiff(ref.shaded, cand.shaded, errors->shadedDifference);
  }
  double squares = 0.0;
  std::size_t first = angles->size();
  for (int y = 0; y < ref.depth.rows; ++y) {
    for (int x = 0; x < ref.depth.cols; ++x) {
      const bool r = ref.mask.at<std::uint8_t>(y, x) != 0;
      const bool c = cand.mask.at<std::uint8_t>(y, x) != 0;
      m.referencePixels += r;
      m.candidatePixels += c;
      if (!(r && c)) continue;
      ++m.bothPixels;
      const double dz = double(cand.depth.at<float>(y, x)) - ref.depth.at<float>(y, x);
      squares += dz * dz;
      const cv::Vec3f a = ref.normals.at<cv::Vec3f>(y, x), b = cand.normals.at<cv::Vec3f>(y, x);
      // In double: identical float normals then give an angle of 0, not float rounding.
      const cv::Vec3d ad(a), bd(b);
      const double cosine =
          std::clamp(ad.dot(bd) / std::max(1e-30, std::sqrt(ad.dot(ad) * bd.dot(bd))), -1.0, 1.0);
      const float angle = float(std::acos(cosine) * kRadToDeg);
      angles->push_back(angle);
      if (errors) {
        errors->depthError.at<float>(y, x) = float(std::abs(dz));
        errors->normalErrorDeg.at<float>(y, x) = angle;
        errors->both.at<std::uint8_t>(y, x) = 255;
      }
    }
  }
  *depthSquares += squares;
  if (m.bothPixels > 0) {
    m.depthRmse = std::sqrt(squares / m.bothPixels);
    const std::vector<float> mine(angles->begin() + first, angles->end());
    m.normalErrorDeg = std::accumulate(mine.begin(), mine.end(), 0.0) / mine.size();
    m.normalErrorMedianDeg = median(mine);
  }
  if (m.referencePixels > 0) m.coverage = double(m.bothPixels) / m.referencePixels;
  const std::size_t either = m.referencePixels + m.candidatePixels - m.bothPixels;
  if (either > 0) m.silhouetteIou = double(m.bothPixels) / either;
  return m;
}

}  // namespace

double psnr(const cv::Mat& reference, const cv::Mat& candidate) {
  checkSameSize(reference, candidate, "PSNR");
  if (cv::norm(reference, candidate, cv::NORM_INF) == 0.0) return kPsnrCapDb;
  const cv::Scalar value =
      cv::quality::QualityPSNR::compute(reference, candidate, cv::noArray(), 255.0);
  // QualityPSNR reports one value per channel: the mean MSE over channels gives the PSNR.
  double mse = 0.0;
  const int channels = reference.channels();
  for (int c = 0; c < channels; ++c) mse += 255.0 * 255.0 / std::pow(10.0, value[c] / 10.0);
  mse /= channels;
  return std::min(kPsnrCapDb, 10.0 * std::log10(255.0 * 255.0 / mse));
}

double ssim(const cv::Mat& reference, const cv::Mat& candidate) {
  checkSameSize(reference, candidate, "SSIM");
  if (reference.channels() != 1) throw InputError("SSIM: expects single-channel images");
  return cv::quality::QualitySSIM::compute(reference, candidate, cv::noArray())[0];
}

ViewMetrics compareViews(const RenderedView& reference, const RenderedView& candidate,
                         ViewErrors* errors) {
  double squares = 0.0;
  std::vector<float> angles;
  return comparePixels(reference, candidate, errors, &squares, &angles);
}

ViewMetrics ImageMetricsAccumulator::add(const RenderedView& reference,
                                         const RenderedView& candidate, ViewErrors* errors) {
  views_.push_back(comparePixels(reference, candidate, errors, &depthSquares_, &normalAngles_));
  return views_.back();
}

ImageMetrics ImageMetricsAccumulator::result() const {
  ImageMetrics m;
  m.views = views_;
  if (views_.empty()) return m;
  std::size_t ref = 0, cand = 0, both = 0;
  for (const ViewMetrics& v : views_) {
    m.psnr += v.psnr / views_.size();
    m.ssim += v.ssim / views_.size();
    ref += v.referencePixels;
    cand += v.candidatePixels;
    both += v.bothPixels;
  }
  if (both > 0) {
    m.depthRmse = std::sqrt(depthSquares_ / both);
    m.normalErrorDeg =
        std::accumulate(normalAngles_.begin(), normalAngles_.end(), 0.0) / normalAngles_.size();
    m.normalErrorMedianDeg = median(normalAngles_);
  }
  if (ref > 0) m.coverage = double(both) / ref;
  if (ref + cand - both > 0) m.silhouetteIou = double(both) / (ref + cand - both);
  return m;
}

}  // namespace pf::eval
