// The pieces the regenerated figures share: the demo meshes, cameras, Embree images on white,
// flat-coloured point pictures, fans and distances to a mesh (apps/pointfan/paper_figures.h).

#include "apps/pointfan/paper_figures.h"

#include "eval/closest_point.h"
#include "eval/image_io.h"
#include "eval/renderer.h"
#include "pointcloud/atomic_file.h"
#include "pointcloud/fans.h"
#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pf::cli::figures {

namespace fs = std::filesystem;

pointcloud::TriangleMesh demoMesh(const FigureInputs& in, const std::string& name) {
  const fs::path path = in.meshes / name;
  if (!fs::is_regular_file(path))
    throw InputError(path.string() +
                     ": no such file (the default data: run scripts/setup, or "
                     "give --data)");
  return pointcloud::readMesh(path);
}

eval::Camera figureCamera(const pointcloud::BoundingBox& box, int size, double azimuthDeg,
                          double elevationDeg, const Eigen::Vector3d& up) {
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  const double radius = std::max(0.5 * box.diagonal().norm(), 1e-12);
  // The reference direction at azimuth 0: +z for a +y up axis, -y for +z up (a terrain seen
  // from the front), else any direction normal to up.
  const Eigen::Vector3d u = up.normalized();
  Eigen::Vector3d front = std::abs(u.y()) > 0.9   ? Eigen::Vector3d::UnitZ()
                          : std::abs(u.z()) > 0.9 ? Eigen::Vector3d(-Eigen::Vector3d::UnitY())
                                                  : u.unitOrthogonal();
  front = (front - front.dot(u) * u).normalized();
  const double a = azimuthDeg * M_PI / 180.0, e = elevationDeg * M_PI / 180.0;
  const Eigen::Vector3d side = u.cross(front);
  const Eigen::Vector3d dir =
      std::cos(e) * (std::cos(a) * front + std::sin(a) * side) + std::sin(e) * u;
  constexpr double kFovDeg = 30.0;  // narrow: little perspective distortion
  constexpr double kMargin = 1.05;  // the bounding sphere fills 1 / kMargin of the view
  const double distance = kMargin * radius / std::sin(0.5 * kFovDeg * M_PI / 180.0);
  pointcloud::PinholeIntrinsics intrinsics;
  intrinsics.width = intrinsics.height = size;
  intrinsics.fy = intrinsics.fx = 0.5 * size / std::tan(0.5 * kFovDeg * M_PI / 180.0);
  intrinsics.cx = intrinsics.cy = 0.5 * size;
  return eval::lookAt(centre + distance * dir, centre, u, intrinsics);
}

cv::Mat shadedImage(const std::function<void(eval::Renderer&)>& add, const eval::Camera& camera,
                    int threads) {
  eval::Renderer renderer(eval::RendererOptions{threads});
  add(renderer);
  const eval::RenderedView view = renderer.render(camera);
  cv::Mat image = view.shaded.clone();
  image.setTo(255, view.mask == 0);
  return image;
}

cv::Mat meshImage(const pointcloud::TriangleMesh& mesh, const eval::Camera& camera, int threads) {
  return shadedImage([&](eval::Renderer& r) { eval::addForEvaluation(r, mesh); }, camera, threads);
}

cv::Mat colourPointsImage(const std::vector<Eigen::Vector3d>& positions,
                          const std::vector<Eigen::Vector3f>& colors, const eval::Camera& camera,
                          int radiusPixels) {
  const int w = camera.intrinsics.width, h = camera.intrinsics.height;
  cv::Mat image(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  struct Dot {
    double depth;
    cv::Point at;
    std::size_t i;
  };
  std::vector<Dot> dots;
  dots.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    // Camera frame: x right, y up, looking along -z.
    const Eigen::Vector3d c = camera.rotation.transpose() * (positions[i] - camera.position);
    if (c.z() >= 0) continue;
    const double u = camera.intrinsics.cx + camera.intrinsics.fx * c.x() / -c.z();
    const double v = camera.intrinsics.cy - camera.intrinsics.fy * c.y() / -c.z();
    if (u < -radiusPixels || v < -radiusPixels || u > w + radiusPixels || v > h + radiusPixels)
      continue;
    dots.push_back({-c.z(), cv::Point(int(std::lround(u)), int(std::lround(v))), i});
  }
  std::sort(dots.begin(), dots.end(), [](const Dot& a, const Dot& b) {
    return a.depth > b.depth || (a.depth == b.depth && a.i < b.i);
  });
  for (const Dot& d : dots) {
    const Eigen::Vector3f& rgb = colors[d.i];
    const cv::Scalar bgr(255.0 * rgb.z(), 255.0 * rgb.y(), 255.0 * rgb.x());
    cv::circle(image, d.at, radiusPixels, bgr, cv::FILLED, cv::LINE_8);
  }
  return image;
}

std::string writeImage(const FigureInputs& in, const std::string& name, const cv::Mat& image) {
  eval::writePng(in.out / name, image);
  return name;
}

std::string writeSvg(const FigureInputs& in, const std::string& name, const std::string& svg) {
  pointcloud::writeTextFileAtomically(in.out / name, svg);
  return name;
}

pointcloud::TriangleMesh fansOf(const pointcloud::PointCloud& cloud, int threads, int k) {
  pointcloud::FanOptions options;
  options.normals.neighbourhood.k = k;
  options.normals.neighbourhood.threads = threads;
  return pointcloud::computeFans(cloud, options).mesh;
}

double rmsDistanceToMesh(const std::vector<Eigen::Vector3d>& points,
                         const pointcloud::TriangleMesh& mesh, int threads) {
  if (points.empty()) return 0.0;
  const eval::ClosestPointIndex index(mesh);
  const auto hits = index.closestAll(points, threads);
  double sum = 0.0;
  for (const auto& hit : hits) sum += hit.distance * hit.distance;
  return std::sqrt(sum / double(hits.size()));
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace pf::cli::figures
