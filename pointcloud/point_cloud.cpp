#include "pointcloud/point_cloud.h"

#include "pointcloud/progress.h"

#include <stdexcept>

namespace pf::pointcloud {

const ScalarField* PointCloud::scalar(const std::string& name) const {
  for (const auto& s : scalars)
    if (s.name == name) return &s;
  return nullptr;
}

ScalarField* PointCloud::scalar(const std::string& name) {
  for (auto& s : scalars)
    if (s.name == name) return &s;
  return nullptr;
}

BoundingBox boundingBox(const std::vector<Eigen::Vector3d>& positions) {
  BoundingBox box;
  if (positions.empty()) return box;
  box.min = box.max = positions.front();
  for (const auto& p : positions) {
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
  return box;
}

namespace {
template <typename T>
std::vector<T> keepOf(const std::vector<T>& values, const std::vector<bool>& keep) {
  if (values.empty()) return {};
  std::vector<T> out;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (keep[i]) out.push_back(values[i]);
  return out;
}
}  // namespace

PointCloud selectPoints(const PointCloud& cloud, const std::vector<bool>& keep) {
  if (keep.size() != cloud.size())
    throw InputError("selectPoints: mask has " + std::to_string(keep.size()) + " entries for " +
                     std::to_string(cloud.size()) + " points");
  PointCloud out;
  out.positions = keepOf(cloud.positions, keep);
  out.normals = keepOf(cloud.normals, keep);
  out.colors = keepOf(cloud.colors, keep);
  out.scanIds = keepOf(cloud.scanIds, keep);
  out.scanners = cloud.scanners;
  for (const auto& s : cloud.scalars)
    out.scalars.push_back({s.name, s.plyType, keepOf(s.values, keep)});
  if (cloud.rangeGrid) {
    std::vector<std::int64_t> newIndex(cloud.size(), -1);
    std::int64_t next = 0;
    for (std::size_t i = 0; i < keep.size(); ++i)
      if (keep[i]) newIndex[i] = next++;
    RangeGrid grid = *cloud.rangeGrid;
    for (auto& p : grid.pixelToPoint)
      if (p >= 0) p = newIndex[static_cast<std::size_t>(p)];
    out.rangeGrid = std::move(grid);
  }
  return out;
}

void checkConsistent(const PointCloud& cloud) {
  const std::size_t n = cloud.size();
  auto check = [n](std::size_t size, const char* what) {
    if (size != 0 && size != n)
      throw InputError(std::string("point cloud: ") + what + " has " + std::to_string(size) +
                       " entries for " + std::to_string(n) + " points");
  };
  check(cloud.normals.size(), "normals");
  check(cloud.colors.size(), "colors");
  check(cloud.scanIds.size(), "scan ids");
  for (const auto& s : cloud.scalars) check(s.values.size(), ("scalar '" + s.name + "'").c_str());
  if (cloud.rangeGrid) {
    const auto& g = *cloud.rangeGrid;
    if (g.rows < 0 || g.cols < 0 ||
        static_cast<std::size_t>(g.rows * g.cols) != g.pixelToPoint.size())
      throw InputError("point cloud: range grid size does not match rows x cols");
    for (auto p : g.pixelToPoint)
      if (p < -1 || p >= static_cast<std::int64_t>(n))
        throw InputError("point cloud: range grid pixel refers to point " + std::to_string(p) +
                         " of " + std::to_string(n));
  }
  if (!cloud.scanIds.empty())
    for (auto id : cloud.scanIds)
      if (id >= cloud.scanners.size())
        throw InputError("point cloud: scan id " + std::to_string(id) + " has no scanner position");
}

}  // namespace pf::pointcloud
