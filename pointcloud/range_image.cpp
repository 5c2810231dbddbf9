#include "pointcloud/range_image.h"

#include "pointcloud/progress.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace pf::pointcloud {

namespace {

constexpr double kPi = 3.14159265358979323846;

void checkIntrinsics(const PinholeIntrinsics& k, const char* what) {
  if (!k.valid()) {
    std::ostringstream s;
    s << what << ": invalid pinhole intrinsics (width " << k.width << ", height " << k.height
      << ", fx " << k.fx << ", fy " << k.fy << ")";
    throw InputError(s.str());
  }
}

}  // namespace

PinholeIntrinsics pinholeFromFov(int width, int height, double verticalFovDeg) {
  if (width <= 0 || height <= 0) {
    throw InputError("pinhole: image size " + std::to_string(width) + " x " +
                     std::to_string(height) + " is not positive");
  }
  if (!(verticalFovDeg > 0.0 && verticalFovDeg < 180.0)) {
    throw InputError("pinhole: vertical field of view " + std::to_string(verticalFovDeg) +
                     " degrees is outside (0, 180)");
  }
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  k.fy = 0.5 * height / std::tan(0.5 * verticalFovDeg * kPi / 180.0);
  k.fx = k.fy;
  // Pixel centres sit at integers, so the image centre is at (w - 1) / 2.
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

Eigen::Vector3d pixelToScanner(const PinholeIntrinsics& k, double u, double v, double depth) {
  // Image v grows downwards, scanner y upwards; the scanner looks along -z.
  return {(u - k.cx) / k.fx * depth, -(v - k.cy) / k.fy * depth, -depth};
}

Eigen::Vector3d scannerToPixel(const PinholeIntrinsics& k, const Eigen::Vector3d& p) {
  const double depth = -p.z();
  return {k.cx + k.fx * p.x() / depth, k.cy - k.fy * p.y() / depth, depth};
}

PointCloud depthToPointCloud(const DepthImage& image) {
  const PinholeIntrinsics& k = image.intrinsics;
  checkIntrinsics(k, "depth image");
  const std::size_t pixels = std::size_t(k.width) * std::size_t(k.height);
  if (image.depth.size() != pixels) {
    throw InputError("depth image: " + std::to_string(image.depth.size()) + " depth values for " +
                     std::to_string(k.width) + " x " + std::to_string(k.height) + " pixels");
  }
  PointCloud cloud;
  RangeGrid grid;
  grid.rows = k.height;
  grid.cols = k.width;
  grid.pixelToPoint.assign(pixels, -1);
  for (int row = 0; row < k.height; ++row) {
    const int v = k.height - 1 - row;  // grid row 0 is the bottom image row
    for (int u = 0; u < k.width; ++u) {
      const float d = image.at(u, v);
      if (!(std::isfinite(d) && d > 0.0f)) continue;
      grid.pixelToPoint[std::size_t(row) * k.width + u] = std::int64_t(cloud.positions.size());
      cloud.positions.push_back(pixelToScanner(k, u, v, d));
    }
  }
  cloud.rangeGrid = std::move(grid);
  cloud.scanners.push_back(Eigen::Vector3d::Zero());
  return cloud;
}

DepthImage pointCloudToDepth(const PointCloud& cloud, const PinholeIntrinsics& k) {
  checkIntrinsics(k, "range grid");
  if (!cloud.rangeGrid) throw InputError("range grid: the point cloud has no range grid");
  const RangeGrid& grid = *cloud.rangeGrid;
  if (grid.rows != k.height || grid.cols != k.width) {
    throw InputError("range grid: " + std::to_string(grid.cols) + " x " +
                     std::to_string(grid.rows) + " pixels, but the intrinsics say " +
                     std::to_string(k.width) + " x " + std::to_string(k.height));
  }
  if (grid.pixelToPoint.size() != std::size_t(grid.rows * grid.cols)) {
    throw InputError("range grid: " + std::to_string(grid.pixelToPoint.size()) +
                     " pixels listed for " + std::to_string(grid.rows * grid.cols));
  }
  DepthImage image;
  image.intrinsics = k;
  image.depth.assign(grid.pixelToPoint.size(), 0.0f);
  for (std::int64_t row = 0; row < grid.rows; ++row) {
    for (std::int64_t col = 0; col < grid.cols; ++col) {
      const std::int64_t index = grid.pixelToPoint[row * grid.cols + col];
      if (index < 0) continue;
      if (std::size_t(index) >= cloud.size()) {
        throw InputError("range grid: pixel " + std::to_string(row * grid.cols + col) +
                         " names point " + std::to_string(index) + " of " +
                         std::to_string(cloud.size()));
      }
      const std::int64_t v = grid.rows - 1 - row;
      image.depth[v * grid.cols + col] = float(-cloud.positions[index].z());
    }
  }
  return image;
}

std::string formatPinholeComment(const PinholeIntrinsics& k) {
  char text[160];
  std::snprintf(text, sizeof text, "pointfan_pinhole %.17g %.17g %.17g %.17g", k.fx, k.fy, k.cx,
                k.cy);
  return text;
}

std::optional<PinholeIntrinsics> parsePinholeComment(const std::string& line, int width,
                                                     int height) {
  std::istringstream in(line);
  std::string word;
  in >> word;
  if (word == "comment") in >> word;
  if (word != "pointfan_pinhole") return std::nullopt;
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  std::string rest;
  if (!(in >> k.fx >> k.fy >> k.cx >> k.cy) || (in >> rest) || !std::isfinite(k.fx) ||
      !std::isfinite(k.fy) || !std::isfinite(k.cx) || !std::isfinite(k.cy) || !(k.fx > 0.0) ||
      !(k.fy > 0.0)) {
    throw InputError("PLY comment \"" + line +
                     "\": expected pointfan_pinhole fx fy cx cy (finite, fx and fy > 0)");
  }
  return k;
}

std::optional<PinholeIntrinsics> findPinhole(const std::vector<std::string>& comments,
                                             const RangeGrid& grid) {
  for (const std::string& line : comments) {
    if (auto k = parsePinholeComment(line, int(grid.cols), int(grid.rows))) return k;
  }
  return std::nullopt;
}

}  // namespace pf::pointcloud
