#include "eval/image_io.h"

#include "pointcloud/atomic_file.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace pf::eval {

void writePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes)) {
    throw std::runtime_error(path.string() + ": the image could not be encoded as PNG");
  }
  pointcloud::AtomicFile file(path);
  file.write(bytes.data(), bytes.size());
  file.commit();
}

double depthUnitsPerStepFor(double farthestDepth) {
  const double x = std::max(farthestDepth, 1e-30) / 65000.0;
  const double decade = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= x * (1.0 - 1e-12)) return m * decade;
  }
  return 10.0 * decade;
}

cv::Mat depthTo16(const cv::Mat& depth, double unitsPerStep) {
  CV_Assert(depth.type() == CV_32FC1 && unitsPerStep > 0.0);
  cv::Mat out(depth.size(), CV_16UC1, cv::Scalar(0));
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (!(std::isfinite(d) && d > 0.0f)) continue;
      const double steps = std::round(d / unitsPerStep);
      out.at<std::uint16_t>(y, x) = std::uint16_t(std::clamp(steps, 1.0, 65535.0));
    }
  }
  return out;
}

cv::Mat depthPreview(const cv::Mat& depth) {
  CV_Assert(depth.type() == CV_32FC1);
  float lo = std::numeric_limits<float>::infinity(), hi = 0.0f;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (std::isfinite(d) && d > 0.0f) {
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
  }
  cv::Mat grey(depth.size(), CV_8UC1, cv::Scalar(0));
  const float range = hi > lo ? hi - lo : 1.0f;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (std::isfinite(d) && d > 0.0f) {
        // Near is warm: 255 at the nearest point.
        grey.at<std::uint8_t>(y, x) = std::uint8_t(255.0f - 254.0f * (d - lo) / range);
      }
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), grey == 0);
  return colour;
}

cv::Mat normalsPreview(const cv::Mat& normals) {
  CV_Assert(normals.type() == CV_32FC3);
  cv::Mat out(normals.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < normals.rows; ++y) {
    for (int x = 0; x < normals.cols; ++x) {
      const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
      if (n[0] == 0.0f && n[1] == 0.0f && n[2] == 0.0f) continue;
      auto byte = [](float c) {
        return std::uint8_t(std::clamp((c + 1.0f) * 127.5f, 0.0f, 255.0f));
      };
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(byte(n[2]), byte(n[1]), byte(n[0]));  // BGR
    }
  }
  return out;
}

cv::Mat errorPreview(const cv::Mat& error, const cv::Mat& valid, double maxValue) {
  CV_Assert(error.type() == CV_32FC1);
  if (!(maxValue > 0.0)) {
    double lo = 0.0, hi = 0.0;
    cv::minMaxLoc(error, &lo, &hi, nullptr, nullptr, valid.empty() ? cv::noArray() : valid);
    maxValue = hi > 0.0 ? hi : 1.0;
  }
  cv::Mat grey;
  error.convertTo(grey, CV_8UC1, 255.0 / maxValue);
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  if (!valid.empty()) colour.setTo(cv::Scalar(0, 0, 0), valid == 0);
  return colour;
}

void rampColour(double value, float rgb[3]) {
  const double t = std::clamp(std::isfinite(value) ? value : 1.0, 0.0, 1.0);
  // Piecewise linear through blue, cyan, green, yellow, red.
  static const float stops[5][3] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  const double s = t * 4.0;
  const int i = std::min(3, int(s));
  const float f = float(s - i);
  for (int c = 0; c < 3; ++c) rgb[c] = (1.0f - f) * stops[i][c] + f * stops[i + 1][c];
}

}  // namespace pf::eval
