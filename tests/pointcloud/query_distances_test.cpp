// pointcloud/query_distances.h: the k nearest distances of a few queries against brute force,
// on the layouts the tiled driver's chunks take (spread, flat, a strip far from most queries,
// duplicates), on both of its paths, and its errors.

#include "pointcloud/query_distances.h"

#include "pointcloud/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace pf::pointcloud {
namespace {

using Points = std::vector<Eigen::Vector3d>;

// The definition: sqrt of the k smallest squaredNorm over all points, +inf beyond n.
std::vector<double> bruteForce(const Points& points, const Points& queries, int k) {
  std::vector<double> out;
  for (const Eigen::Vector3d& q : queries) {
    std::vector<double> d2;
    for (const Eigen::Vector3d& p : points) d2.push_back((p - q).squaredNorm());
    std::sort(d2.begin(), d2.end());
    for (int j = 0; j < k; ++j)
      out.push_back(std::size_t(j) < d2.size() ? std::sqrt(d2[std::size_t(j)])
                                               : std::numeric_limits<double>::infinity());
  }
  return out;
}

Points uniform(std::size_t n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points p(n);
  for (auto& x : p) x = lo + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(hi - lo);
  return p;
}

// The same bits as the definition: both rank the same squaredNorm values.
void expectExact(const Points& points, const Points& queries, int k, int threads = 1) {
  const std::vector<double> got = queryNeighbourDistances(points, queries, k, threads);
  const std::vector<double> want = bruteForce(points, queries, k);
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i)
    ASSERT_EQ(got[i], want[i]) << "query " << i / std::size_t(k) << " rank " << i % std::size_t(k);
}

TEST(QueryDistances, SpreadPointsEqualBruteForce) {
  const Points points = uniform(30000, {-1, -1, -1}, {1, 1, 1}, 1);
  // Queries inside, on points, and outside the box (far ones included).
  Points queries = uniform(60, {-1.5, -1.5, -1.5}, {1.5, 1.5, 1.5}, 2);
  queries.push_back(points[17]);
  queries.push_back({40, -30, 5});
  expectExact(points, queries, 25);
  expectExact(points, queries, 1);
}

// A terrain chunk: z exactly 0 (the grid is one cell thick), queries on and above the plane.
TEST(QueryDistances, FlatChunkEqualsBruteForce) {
  Points points = uniform(40000, {0, 0, 0}, {100, 60, 0}, 3);
  Points queries = uniform(50, {0, 0, 0}, {100, 60, 0}, 4);
  for (const auto& q : uniform(20, {-10, -10, -5}, {110, 70, 5}, 5)) queries.push_back(q);
  expectExact(points, queries, 9);
}

// A chunk that is a thin strip of the file's area while the queries are spread over all of it:
// most queries are far from every point, their bounds reach across the whole strip.
TEST(QueryDistances, StripFarFromMostQueriesEqualsBruteForce) {
  const Points points = uniform(50000, {0, 0, 0}, {100, 1, 0.2}, 6);
  const Points queries = uniform(80, {0, 0, 0}, {100, 100, 0.2}, 7);
  expectExact(points, queries, 25);
}

// Many points at the same places: distance 0 for a query on one of them, ties everywhere.
TEST(QueryDistances, DuplicatesGiveZerosAndTies) {
  const Points sites = uniform(300, {0, 0, 0}, {1, 1, 1}, 8);
  Points points;
  for (int copy = 0; copy < 40; ++copy) points.insert(points.end(), sites.begin(), sites.end());
  Points queries(sites.begin(), sites.begin() + 10);
  for (const auto& q : uniform(10, {0, 0, 0}, {1, 1, 1}, 9)) queries.push_back(q);
  expectExact(points, queries, 50);
  const std::vector<double> got = queryNeighbourDistances(points, queries, 50);
  for (int j = 0; j < 40; ++j) EXPECT_EQ(got[std::size_t(j)], 0.0);  // query 0's 40 copies
}

// Few points, or as many queries as points: the KnnIndex path, the same answers.
TEST(QueryDistances, SmallSetsAndManyQueriesEqualBruteForce) {
  const Points points = uniform(500, {-1, -1, -1}, {1, 1, 1}, 10);
  expectExact(points, uniform(30, {-1, -1, -1}, {1, 1, 1}, 11), 8);
  expectExact(points, points, 8);
  const Points large = uniform(20000, {0, 0, 0}, {1, 1, 1}, 12);
  expectExact(large, uniform(1000, {0, 0, 0}, {1, 1, 1}, 13), 6);  // more than n / 64
}

TEST(QueryDistances, FewerPointsThanKAreInfinite) {
  const Points points = uniform(5, {0, 0, 0}, {1, 1, 1}, 14);
  const Points queries = {{0.5, 0.5, 0.5}};
  const std::vector<double> got = queryNeighbourDistances(points, queries, 8);
  ASSERT_EQ(got.size(), 8u);
  for (int j = 0; j < 5; ++j) EXPECT_TRUE(std::isfinite(got[std::size_t(j)]));
  for (int j = 5; j < 8; ++j)
    EXPECT_EQ(got[std::size_t(j)], std::numeric_limits<double>::infinity());
  expectExact(points, queries, 8);
  for (double d : queryNeighbourDistances(Points{}, queries, 3)) EXPECT_TRUE(std::isinf(d));
  EXPECT_TRUE(queryNeighbourDistances(points, Points{}, 3).empty());
  expectExact(Points{{1, 2, 3}}, queries, 2);
}

TEST(QueryDistances, ThreadsDoNotChangeTheAnswer) {
  const Points points = uniform(30000, {0, 0, 0}, {10, 10, 1}, 15);
  const Points queries = uniform(200, {0, 0, 0}, {10, 10, 1}, 16);
  EXPECT_EQ(queryNeighbourDistances(points, queries, 12, 1),
            queryNeighbourDistances(points, queries, 12, 2));
}

TEST(QueryDistances, BadInputIsRefused) {
  Points points = uniform(2000, {0, 0, 0}, {1, 1, 1}, 17);
  const Points queries = {{0.5, 0.5, 0.5}};
  EXPECT_THROW(queryNeighbourDistances(points, queries, 0), InputError);
  Points badQuery = {{0.5, std::nan(""), 0.5}};
  EXPECT_THROW(queryNeighbourDistances(points, badQuery, 3), InputError);
  points[1234].z() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(queryNeighbourDistances(points, queries, 3), InputError);
}

}  // namespace
}  // namespace pf::pointcloud
