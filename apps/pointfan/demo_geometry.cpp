#include "apps/pointfan/demo_geometry.h"

#include "pointcloud/conf.h"
#include "pointcloud/io.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>

namespace pf::cli {

void moveMerge(const std::filesystem::path& mergedPly, const std::filesystem::path& registeredConf,
               const Eigen::Matrix4d& pose) {
  const Eigen::Matrix3d r0 = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d o0 = pose.topRightCorner<3, 1>();
  pointcloud::ReadResult merged = pointcloud::readFile(mergedPly);
  auto& cloud = merged.mesh.vertices;
  for (auto& p : cloud.positions) p = r0 * p + o0;
  for (auto& n : cloud.normals) n = (r0.cast<float>() * n).normalized();
  for (auto& s : cloud.scanners) s = r0 * s + o0;
  pointcloud::WriteOptions w;
  for (const std::string& c : merged.comments) {
    std::istringstream in(c);
    std::string key;
    std::size_t index = 0;
    Eigen::Vector3d x;
    if (in >> key >> index >> x.x() >> x.y() >> x.z() && key == "pointfan_scanner") {
      x = r0 * x + o0;
      std::ostringstream line;
      line << std::setprecision(17) << "pointfan_scanner " << index << ' ' << x.x() << ' ' << x.y()
           << ' ' << x.z();
      w.comments.push_back(line.str());
    } else {
      w.comments.push_back(c);
    }
  }
  pointcloud::writePly(mergedPly, merged.mesh, w);
  pointcloud::Conf registered = pointcloud::readConf(registeredConf);
  for (auto& s : registered.scans) s.pose = pose * s.pose;
  pointcloud::writeConf(registeredConf, registered);
}

Eigen::Vector3d farthestPoint(const pointcloud::PointCloud& cloud, const Eigen::Vector3d& from) {
  Eigen::Vector3d best = from;
  double bestDistance = -1.0;
  for (const auto& p : cloud.positions) {
    const double d = (p - from).squaredNorm();
    if (d > bestDistance) bestDistance = d, best = p;
  }
  return best;
}

pointcloud::PointCloud fibonacciSphere(const Eigen::Vector3d& centre, double radius,
                                       std::size_t n) {
  pointcloud::PointCloud sphere;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n), r = std::sqrt(1.0 - z * z);
    const double phi = 2.399963229728653 * double(i);  // the golden angle, radians
    const Eigen::Vector3d u(r * std::cos(phi), r * std::sin(phi), z);
    sphere.positions.push_back(centre + radius * u);
    sphere.normals.push_back(u.cast<float>());
  }
  return sphere;
}

ModellingPlan modellingPlan(const pointcloud::PointCloud& cloud) {
  ModellingPlan plan;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.positions) centroid += p;
  centroid /= double(std::max<std::size_t>(1, cloud.size()));
  const double diagonal = pointcloud::boundingBox(cloud.positions).diagonal().norm();
  const Eigen::Vector3d tip = farthestPoint(cloud, centroid);
  const Eigen::Vector3d pull = 0.06 * diagonal * (tip - centroid).normalized();
  plan.pullEdit = {
      {"transform", {1, 0, 0, pull.x(), 0, 1, 0, pull.y(), 0, 0, 1, pull.z(), 0, 0, 0, 1}},
      {"region", {{"center", {tip.x(), tip.y(), tip.z()}}, {"radius", 0.12 * diagonal}}},
      {"falloff", 0.12 * diagonal}};
  plan.biteSphere = fibonacciSphere(farthestPoint(cloud, tip), 0.12 * diagonal, 6000);
  return plan;
}

}  // namespace pf::cli
