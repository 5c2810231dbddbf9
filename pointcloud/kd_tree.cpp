// The core's one adaptor of nanoflann: the dataset adaptor, the index type and the result sets
// of every query the modules make (see kd_tree.h).

#include "pointcloud/kd_tree.h"

#include <nanoflann.hpp>

namespace pf::pointcloud {

namespace {

// nanoflann reads the points through this adaptor (the caller's array, by slot).
template <typename Scalar>
struct PointsAdaptor {
  const std::vector<Eigen::Matrix<Scalar, 3, 1>>* points = nullptr;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  Scalar kdtree_get_pt(std::uint32_t slot, std::size_t dim) const {
    return (*points)[slot][int(dim)];
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

template <typename Scalar>
using Index =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<Scalar, PointsAdaptor<Scalar>>,
                                        PointsAdaptor<Scalar>, 3, std::uint32_t>;

// The one nearest point within a bound: the search starts with the bound as its worst
// distance, so branches beyond it are never entered. Why: ICP asks for every source point,
// and the half of a scan outside the overlap used to search the whole tree for a nearest
// point far away, only to reject it (70 % of the ten-scan bunny registration's CPU time).
template <typename Scalar>
struct NearestWithin {
  Scalar worst;  // squared bound, then the squared distance of the best point so far
  std::uint32_t index = 0;
  bool found = false;
  std::size_t size() const { return found ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(Scalar d, std::uint32_t i) {
    if (d < worst) worst = d, index = i, found = true;
    return true;
  }
  Scalar worstDist() const { return worst; }
};

}  // namespace

template <typename Scalar>
struct KdTree<Scalar>::Impl {
  PointsAdaptor<Scalar> adaptor;
  std::unique_ptr<Index<Scalar>> index;  // null when there are no points
};

template <typename Scalar>
KdTree<Scalar>::KdTree(const std::vector<Point>& points, int leafSize)
    : impl_(std::make_unique<Impl>()) {
  impl_->adaptor.points = &points;
  // The constructor builds the index (nanoflann >= 1.4; a second buildIndex() would build the
  // same tree again).
  if (!points.empty())
    impl_->index = std::make_unique<Index<Scalar>>(
        3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(std::size_t(leafSize)));
}

template <typename Scalar>
KdTree<Scalar>::~KdTree() = default;

template <typename Scalar>
std::size_t KdTree<Scalar>::size() const {
  return impl_->adaptor.points->size();
}

template <typename Scalar>
std::size_t KdTree<Scalar>::nearest(const Point& query, std::size_t k, std::uint32_t* indices,
                                    Scalar* squaredDistances) const {
  if (!impl_->index || k == 0) return 0;
  nanoflann::KNNResultSet<Scalar, std::uint32_t, std::size_t> result(k);
  result.init(indices, squaredDistances);
  impl_->index->findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.size();
}

template <typename Scalar>
bool KdTree<Scalar>::nearestWithin(const Point& query, Scalar squaredBound, std::uint32_t& index,
                                   Scalar& squaredDistance) const {
  if (!impl_->index) return false;
  NearestWithin<Scalar> result{squaredBound};
  impl_->index->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (!result.found) return false;
  index = result.index;
  squaredDistance = result.worst;
  return true;
}

template <typename Scalar>
void KdTree<Scalar>::nearestRanked(const Point& query, RankedNearest& result) const {
  if (impl_->index) impl_->index->findNeighbors(result, query.data(), nanoflann::SearchParams());
}

template class KdTree<float>;
template class KdTree<double>;

}  // namespace pf::pointcloud
