#include "registration/nearest.h"

#include "pointcloud/kd_tree.h"

#include <algorithm>
#include <cmath>

namespace pf::registration {

// The core's kd-tree (pointcloud/kd_tree.h: nanoflann) in double precision over the points
// centred on their centroid (PCL's FLANN tree was several times slower per query here, and ICP
// makes millions of them).
struct NearestNeighbours::Impl {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> centred;
  std::unique_ptr<pointcloud::KdTree<double>> tree;  // over `centred`
};

NearestNeighbours::NearestNeighbours(const std::vector<Eigen::Vector3d>& points)
    : impl_(std::make_unique<Impl>()) {
  if (points.empty()) return;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  impl_->origin = sum / double(points.size());
  impl_->centred.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) impl_->centred[i] = points[i] - impl_->origin;
  impl_->tree = std::make_unique<pointcloud::KdTree<double>>(impl_->centred, 10);
}

NearestNeighbours::~NearestNeighbours() = default;
NearestNeighbours::NearestNeighbours(NearestNeighbours&&) noexcept = default;
NearestNeighbours& NearestNeighbours::operator=(NearestNeighbours&&) noexcept = default;

std::size_t NearestNeighbours::size() const {
  return impl_->centred.size();
}

bool NearestNeighbours::nearest(const Eigen::Vector3d& query, double maxDistance,
                                std::uint32_t& index, double& squaredDistance) const {
  if (!impl_->tree || !query.allFinite()) return false;
  if (!(maxDistance >= 0)) return false;
  const Eigen::Vector3d q = query - impl_->origin;
  // The bound just above maxDistance^2, so that a point at exactly maxDistance is found.
  std::uint32_t found = 0;
  double treeDistance = 0;
  if (!impl_->tree->nearestWithin(q, std::nextafter(maxDistance * maxDistance, INFINITY), found,
                                  treeDistance))
    return false;
  // Exact distance from the centred copy (the same numbers the tree compared).
  const double d = (impl_->centred[found] - q).squaredNorm();
  if (!(d <= maxDistance * maxDistance)) return false;
  index = found;
  squaredDistance = d;
  return true;
}

void NearestNeighbours::knn(const Eigen::Vector3d& query, int k, std::vector<int>& indices,
                            std::vector<float>& squaredDistances) const {
  indices.clear();
  squaredDistances.clear();
  if (!impl_->tree || k <= 0 || !query.allFinite()) return;
  const std::size_t kk = std::min<std::size_t>(std::size_t(k), size());
  std::vector<std::uint32_t> idx(kk);
  std::vector<double> d2(kk);
  const Eigen::Vector3d q = query - impl_->origin;
  const std::size_t found = impl_->tree->nearest(q, kk, idx.data(), d2.data());
  for (std::size_t i = 0; i < found; ++i) {
    indices.push_back(int(idx[i]));
    squaredDistances.push_back(float(d2[i]));
  }
}

std::vector<std::uint32_t> strideSample(std::size_t n, std::size_t maxCount) {
  std::vector<std::uint32_t> out;
  if (maxCount == 0 || maxCount >= n) {
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = std::uint32_t(i);
    return out;
  }
  out.reserve(maxCount);
  // Evenly spread over the whole index range so that a scan stored row by row is covered.
  for (std::size_t j = 0; j < maxCount; ++j) out.push_back(std::uint32_t((j * n) / maxCount));
  return out;
}

double medianSpacing(const std::vector<Eigen::Vector3d>& points, std::size_t maxQueries) {
  if (points.size() < 2) return 0.0;
  NearestNeighbours tree(points);
  std::vector<double> d;
  std::vector<int> idx;
  std::vector<float> d2;
  for (std::uint32_t i : strideSample(points.size(), maxQueries)) {
    tree.knn(points[i], 8, idx, d2);
    // The first neighbour at a non-zero distance: duplicates do not make the spacing zero.
    for (std::size_t j = 0; j < idx.size(); ++j) {
      const double dist = (points[std::size_t(idx[j])] - points[i]).norm();
      if (dist > 0.0) {
        d.push_back(dist);
        break;
      }
    }
  }
  if (d.empty()) return 0.0;
  auto mid = d.begin() + std::ptrdiff_t(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

}  // namespace pf::registration
