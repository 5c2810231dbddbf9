// pointcloud/kd_tree.h: the core's kd-tree against brute force (as nanoflann's own tests do),
// in both precisions, and the ranked query's tie order and presence filter.

#include "pointcloud/kd_tree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

namespace pf::pointcloud {
namespace {

template <typename Scalar>
std::vector<Eigen::Matrix<Scalar, 3, 1>> randomPoints(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Matrix<Scalar, 3, 1>> p(n);
  for (auto& x : p) x = Eigen::Vector3d(u(rng), u(rng), u(rng)).cast<Scalar>();
  return p;
}

template <typename Scalar>
class KdTreeOracle : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(KdTreeOracle, Precisions);

// Random points have no ties: the k nearest are one list, and their distances are exactly
// treeSquaredDistance's.
TYPED_TEST(KdTreeOracle, NearestMatchesBruteForce) {
  using Point = Eigen::Matrix<TypeParam, 3, 1>;
  const auto pts = randomPoints<TypeParam>(2000, 7);
  const KdTree<TypeParam> tree(pts, 10);
  EXPECT_EQ(tree.size(), pts.size());
  const auto queries = randomPoints<TypeParam>(100, 8);
  for (const Point& q : queries) {
    std::vector<std::pair<TypeParam, std::uint32_t>> all;
    for (std::uint32_t i = 0; i < pts.size(); ++i)
      all.emplace_back(treeSquaredDistance(q, pts[i]), i);
    std::sort(all.begin(), all.end());
    for (std::size_t k : {1, 5, 16}) {
      std::vector<std::uint32_t> idx(k);
      std::vector<TypeParam> d2(k);
      ASSERT_EQ(tree.nearest(q, k, idx.data(), d2.data()), k);
      for (std::size_t j = 0; j < k; ++j) {
        EXPECT_EQ(idx[j], all[j].second);
        EXPECT_EQ(d2[j], all[j].first);
      }
    }
    // Within a bound: the nearest when it is strictly inside, nothing otherwise.
    std::uint32_t index = 0;
    TypeParam d = 0;
    ASSERT_TRUE(tree.nearestWithin(q, all[0].first * TypeParam(1.01), index, d));
    EXPECT_EQ(index, all[0].second);
    EXPECT_EQ(d, all[0].first);
    EXPECT_FALSE(tree.nearestWithin(q, all[0].first, index, d));
  }
}

TEST(KdTree, EmptyAndSmallSets) {
  const std::vector<Eigen::Vector3d> none;
  const KdTree<double> empty(none);
  std::uint32_t idx[4];
  double d2[4];
  EXPECT_EQ(empty.nearest(Eigen::Vector3d::Zero(), 4, idx, d2), 0u);
  std::uint32_t i = 0;
  double d = 0;
  EXPECT_FALSE(empty.nearestWithin(Eigen::Vector3d::Zero(), 1e300, i, d));
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {1, 0, 0}};
  const KdTree<double> small(two);
  EXPECT_EQ(small.nearest(Eigen::Vector3d(0.9, 0, 0), 4, idx, d2), 2u);
  EXPECT_EQ(idx[0], 1u);
  EXPECT_EQ(idx[1], 0u);
}

// Duplicates and equidistant points: nearestRanked orders them by rank (then id), skips the
// absent and the excluded, and maps tree slots to ids.
TEST(KdTree, RankedQueryOrdersTiesAndFilters) {
  std::vector<Eigen::Vector3d> pts = randomPoints<double>(300, 9);
  // Slot s holds id ids[s]; slots 300..309 are ten copies of one point.
  for (int j = 0; j < 10; ++j) pts.emplace_back(0.25, 0.25, 0.25);
  const std::size_t n = pts.size();
  std::vector<std::uint32_t> ids(n), rank(n);
  for (std::uint32_t s = 0; s < n; ++s) ids[s] = std::uint32_t(n - 1 - s);  // reversed
  for (std::uint32_t id = 0; id < n; ++id) rank[id] = std::uint32_t((id * 7) % n);
  std::vector<char> flags(n, 0);
  flags[ids[303]] = 1;  // absent
  const KdTree<double> tree(pts, 10);
  std::vector<std::pair<double, std::uint64_t>> items;
  const Eigen::Vector3d q(0.25, 0.25, 0.26);
  RankedNearest result(6, flags.data(), 1, ids.data(), rank.data(), ids[305], items);
  tree.nearestRanked(q, result);
  std::vector<std::uint32_t> got;
  result.ids(got);
  // Brute force: (distance, rank, id) over the present, non-excluded ids.
  std::vector<std::tuple<double, std::uint32_t, std::uint32_t>> all;
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t id = ids[s];
    if (flags[id] == 1 || id == ids[305]) continue;
    all.emplace_back(treeSquaredDistance(q, pts[s]), rank[id], id);
  }
  std::sort(all.begin(), all.end());
  std::vector<std::uint32_t> want;
  for (std::size_t j = 0; j < 6; ++j) want.push_back(std::get<2>(all[j]));
  EXPECT_EQ(got, want);
}

}  // namespace
}  // namespace pf::pointcloud
