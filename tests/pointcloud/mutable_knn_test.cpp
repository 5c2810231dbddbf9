// pointcloud/mutable_knn.h: exact k nearest over a point set that loses and gains points,
// against brute force (distance, then index or tie rank).

#include "pointcloud/mutable_knn.h"

#include "pointcloud/point_cloud.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace pf::pointcloud {
namespace {

// Both ways of rebuilding the tree: in the caller's thread and on a thread of its own (whose
// build is put in place whenever it is done, so the checks see either tree).
class MutableKnnRebuilds : public ::testing::TestWithParam<bool> {};

TEST_P(MutableKnnRebuilds, MatchesBruteForceThroughRemovalsAndAdditions) {
  PointCloud c = test::bumpySurface(600, 3);
  // Exact ties: duplicates and a regular row.
  for (int i = 0; i < 20; ++i) c.positions.push_back(c.positions[i]);
  for (int i = 0; i < 10; ++i) c.positions.emplace_back(0.5 + 0.01 * i, 0.5, 0.0);
  std::vector<Eigen::Vector3d> pos = c.positions;
  pos.reserve(pos.size() + 2000);  // appended below
  MutableKnnOptions options;
  options.backgroundRebuild = GetParam();
  MutableKnn knn(pos, options);
  std::vector<bool> alive(pos.size(), true);
  std::mt19937 rng(5);
  auto check = [&](std::size_t k) {
    for (std::uint32_t i = 0; i < pos.size(); i += 7) {
      std::vector<std::pair<double, std::uint32_t>> all;
      for (std::uint32_t j = 0; j < pos.size(); ++j)
        if (alive[j] && j != i) all.emplace_back(test::squaredLeftToRight(pos[i], pos[j]), j);
      std::sort(all.begin(), all.end());
      std::vector<std::uint32_t> want, got;
      for (std::size_t j = 0; j < std::min(k, all.size()); ++j) want.push_back(all[j].second);
      knn.nearest(pos[i], k, i, got);
      ASSERT_EQ(got, want) << "query " << i;
    }
  };
  check(8);
  for (int round = 0; round < 5; ++round) {
    for (int r = 0; r < 100; ++r) {
      const std::uint32_t i = std::uniform_int_distribution<std::uint32_t>(0, pos.size() - 1)(rng);
      knn.remove(i);
      alive[i] = false;
    }
    for (int a = 0; a < 150; ++a) {
      pos.push_back(pos[std::uniform_int_distribution<std::size_t>(0, 600)(rng)] +
                    Eigen::Vector3d(0.001 * a, 0, 0));
      alive.push_back(true);
      knn.add(std::uint32_t(pos.size() - 1));
    }
    check(8);
    check(3);
  }
  EXPECT_EQ(knn.presentCount(), std::size_t(std::count(alive.begin(), alive.end(), true)));
  EXPECT_GT(knn.rebuilds(), 1u);
}

INSTANTIATE_TEST_SUITE_P(InCallerOrBackground, MutableKnnRebuilds, ::testing::Bool());

// Points at one distance are ordered by tieRank, not by index; absent points (the `present`
// option) and the excluded query point never appear; nearestConcurrently skips what the
// caller's flags say is removed.
TEST(MutableKnn, TiesFollowTheRankAndAbsentPointsAreSkipped) {
  // The centre and eight points at distance 1 from it (two places, four times each).
  std::vector<Eigen::Vector3d> pos{{0, 0, 0}};
  for (int j = 0; j < 8; ++j) pos.emplace_back(j % 2 ? 1.0 : -1.0, 0.0, 0.0);
  // Rank: reverse index order for the ring members.
  std::vector<std::uint32_t> rank(pos.size());
  for (std::uint32_t i = 0; i < pos.size(); ++i) rank[i] = std::uint32_t(pos.size()) - i;
  std::vector<bool> present(pos.size(), true);
  present[8] = false;
  MutableKnnOptions options;
  options.present = &present;
  options.tieRank = &rank;
  MutableKnn knn(pos, options);
  EXPECT_EQ(knn.presentCount(), 8u);
  EXPECT_FALSE(knn.present(8));
  std::vector<std::uint32_t> got;
  knn.nearest(pos[0], 3, 0, got);
  EXPECT_EQ(got, (std::vector<std::uint32_t>{7, 6, 5}));
  std::vector<char> removed(pos.size(), 0);
  removed[7] = 1;
  knn.nearestConcurrently(pos[0], 3, 0, removed.data(), got);
  // Concurrent queries search the tree as built (8 was absent then) with the caller's flags.
  EXPECT_EQ(got, (std::vector<std::uint32_t>{6, 5, 4}));
  knn.remove(6);
  knn.add(8);
  knn.nearest(pos[0], 3, 0, got);
  EXPECT_EQ(got, (std::vector<std::uint32_t>{8, 7, 5}));
}

TEST(MutableKnn, EmptyAndSinglePointSets) {
  std::vector<Eigen::Vector3d> none;
  MutableKnn empty(none);
  std::vector<std::uint32_t> got{1, 2};
  empty.nearest(Eigen::Vector3d::Zero(), 4, 0, got);
  EXPECT_TRUE(got.empty());
  std::vector<Eigen::Vector3d> one{{1, 2, 3}};
  MutableKnn single(one);
  single.nearest(Eigen::Vector3d::Zero(), 4, std::uint32_t(-1), got);
  EXPECT_EQ(got, std::vector<std::uint32_t>{0});
  single.nearest(one[0], 4, 0, got);
  EXPECT_TRUE(got.empty());
}

}  // namespace
}  // namespace pf::pointcloud
