#pragma once
// Writing the eval module's images: PNG files that appear whole or not at all, 16-bit depth,
// and colour-mapped previews of depth, normals and differences.

#include <opencv2/core.hpp>

#include <filesystem>

namespace pf::eval {

/// Encodes `image` (8- or 16-bit, 1 or 3 channels; 3 channels in OpenCV's BGR order) as PNG
/// and writes it atomically (pointcloud/atomic_file.h). Throws InputError when the folder
/// cannot be written, std::runtime_error when encoding fails.
void writePng(const std::filesystem::path& path, const cv::Mat& image);

/// A CV_16UC1 image of `depth` (CV_32FC1, model units) in steps of `unitsPerStep` model units
/// (value = round(depth / unitsPerStep)), 0 where depth is 0 or not finite, clamped to 65535.
cv::Mat depthTo16(const cv::Mat& depth, double unitsPerStep);

/// Model units per step of a 16-bit depth image whose depths reach `farthestDepth`: the
/// smallest 1-2-5 value (1, 2, 5 x 10^k) that keeps farthestDepth within 65000 steps.
double depthUnitsPerStepFor(double farthestDepth);

/// A colour preview (CV_8UC3, BGR, turbo colour map) of `depth` (CV_32FC1) scaled between
/// its smallest and largest non-zero value; black where depth is 0.
cv::Mat depthPreview(const cv::Mat& depth);

/// A CV_8UC3 (BGR) picture of unit normals (CV_32FC3, x y z): RGB = (n + 1) / 2 * 255,
/// black where the normal is zero.
cv::Mat normalsPreview(const cv::Mat& normals);

/// A colour-mapped (turbo, BGR) picture of a non-negative CV_32FC1 error image scaled to
/// [0, maxValue] (maxValue <= 0: to the image's maximum); pixels where `valid` (CV_8UC1) is
/// 0 are black. `valid` may be empty (every pixel valid).
cv::Mat errorPreview(const cv::Mat& error, const cv::Mat& valid, double maxValue = 0.0);

/// The colour of `value` in [0, 1] on a blue-green-yellow-red ramp (for per-point distance
/// colours in PLY files), RGB in [0, 1].
void rampColour(double value, float rgb[3]);

}  // namespace pf::eval
