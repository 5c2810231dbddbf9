#include "registration/nearest.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>

namespace pf::registration {

namespace {

// nanoflann reads the points through this adaptor: the centred copy held by the Impl.
struct Points {
  std::vector<Eigen::Vector3d> centred;
  std::size_t kdtree_get_point_count() const { return centred.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return centred[i][int(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};

// The one nearest point within a bound (nanoflann's result-set interface): the search starts
// with the bound as its worst distance, so branches beyond it are never entered. Why: ICP asks
// for every source point, and the half of a scan outside the overlap used to search the whole
// tree for a nearest point far away, only to reject it: 70 % of the ten-scan bunny
// registration's CPU time was in those searches.
struct NearestWithin {
  double worst;  // squared bound, then the squared distance of the best point so far
  std::uint32_t index = 0;
  bool found = false;
  std::size_t size() const { return found ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(double d, std::uint32_t i) {
    if (d < worst) worst = d, index = i, found = true;
    return true;
  }
  double worstDist() const { return worst; }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Points>,
                                                 Points, 3, std::uint32_t>;

}  // namespace

// A kd-tree in double precision over the points centred on their centroid (nanoflann; PCL's
// FLANN tree was several times slower per query here, and ICP makes millions of them).
struct NearestNeighbours::Impl {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Points points;
  std::unique_ptr<Tree> tree;
};

NearestNeighbours::NearestNeighbours(const std::vector<Eigen::Vector3d>& points)
    : impl_(std::make_unique<Impl>()) {
  if (points.empty()) return;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  impl_->origin = sum / double(points.size());
  impl_->points.centred.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    impl_->points.centred[i] = points[i] - impl_->origin;
  impl_->tree =
      std::make_unique<Tree>(3, impl_->points, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl_->tree->buildIndex();
}

NearestNeighbours::~NearestNeighbours() = default;
NearestNeighbours::NearestNeighbours(NearestNeighbours&&) noexcept = default;
NearestNeighbours& NearestNeighbours::operator=(NearestNeighbours&&) noexcept = default;

std::size_t NearestNeighbours::size() const {
  return impl_->points.centred.size();
}

bool NearestNeighbours::nearest(const Eigen::Vector3d& query, double maxDistance,
                                std::uint32_t& index, double& squaredDistance) const {
  if (!impl_->tree || !query.allFinite()) return false;
  if (!(maxDistance >= 0)) return false;
  const Eigen::Vector3d q = query - impl_->origin;
  // The bound just above maxDistance^2, so that a point at exactly maxDistance is found.
  NearestWithin result{std::nextafter(maxDistance * maxDistance, INFINITY)};
  impl_->tree->findNeighbors(result, q.data(), nanoflann::SearchParams());
  if (!result.found) return false;
  // Exact distance from the centred copy (the same numbers the tree compared).
  const double d = (impl_->points.centred[result.index] - q).squaredNorm();
  if (!(d <= maxDistance * maxDistance)) return false;
  index = result.index;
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
  nanoflann::KNNResultSet<double, std::uint32_t> result(kk);
  result.init(idx.data(), d2.data());
  const Eigen::Vector3d q = query - impl_->origin;
  impl_->tree->findNeighbors(result, q.data(), nanoflann::SearchParams());
  const std::size_t found = result.size();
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
