// Tests of pointcloud/knn.h: the Morton-ordered kd-tree against brute force.

#include "pointcloud/knn.h"
#include "pointcloud/morton.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

namespace pf::pointcloud {
namespace {

// Squared distances are recomputed in double from the same coordinates on both sides: they
// agree to the last bit.
constexpr double kExact = 0.0;

std::vector<Eigen::Vector3d> randomCube(std::size_t n, std::uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) x = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return p;
}

// Brute force: all other points by (squared distance, index), the first k.
std::vector<Neighbour> bruteForce(const std::vector<Eigen::Vector3d>& p, std::size_t i, int k) {
  std::vector<Neighbour> all;
  for (std::size_t j = 0; j < p.size(); ++j)
    if (j != i) all.push_back({std::uint32_t(j), (p[j] - p[i]).squaredNorm()});
  std::sort(all.begin(), all.end(), [](const Neighbour& a, const Neighbour& b) {
    return a.squaredDistance < b.squaredDistance ||
           (a.squaredDistance == b.squaredDistance && a.index < b.index);
  });
  all.resize(std::min<std::size_t>(all.size(), std::size_t(k)));
  return all;
}

TEST(Knn, MatchesBruteForceOnRandomPoints) {
  const auto p = randomCube(1500, 7);
  const KnnIndex index(p);
  const KnnGraph g = index.allNearest(10);
  ASSERT_EQ(g.k, 10);
  ASSERT_EQ(g.size(), p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto expected = bruteForce(p, i, 10);
    for (int j = 0; j < 10; ++j) {
      // Random doubles have no ties, so the indices must agree exactly.
      EXPECT_EQ(g.indices[i * 10 + j], expected[j].index) << "point " << i << " rank " << j;
      EXPECT_NEAR(g.squaredDistances[i * 10 + j], expected[j].squaredDistance, kExact);
    }
  }
}

TEST(Knn, TiesAndDuplicatesGiveTheBruteForceDistances) {
  // A grid (many equal distances) with every point present twice (distance 0).
  auto grid = test::planeGrid(9, 9).positions;
  std::vector<Eigen::Vector3d> p;
  for (const auto& x : grid) p.push_back(x), p.push_back(x);
  const KnnIndex index(p);
  const int k = 7;
  const KnnGraph g = index.allNearest(k);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto expected = bruteForce(p, i, k);
    for (int j = 0; j < k; ++j) {
      const std::uint32_t got = g.indices[i * k + j];
      EXPECT_NE(got, i) << "a point is not its own neighbour";
      EXPECT_EQ(g.squaredDistances[i * k + j], expected[j].squaredDistance) << i << " " << j;
      EXPECT_EQ((p[got] - p[i]).squaredNorm(), g.squaredDistances[i * k + j]);
    }
    // The duplicate comes first, at distance 0.
    EXPECT_EQ(g.indices[i * k], i ^ 1u);
    // Within a row the order is by distance, then index.
    for (int j = 1; j < k; ++j) {
      const double a = g.squaredDistances[i * k + j - 1], b = g.squaredDistances[i * k + j];
      EXPECT_TRUE(a < b || (a == b && g.indices[i * k + j - 1] < g.indices[i * k + j]));
    }
  }
}

TEST(Knn, AllPointsEqual) {
  const std::vector<Eigen::Vector3d> p(6, Eigen::Vector3d(1, 2, 3));
  const KnnGraph g = KnnIndex(p).allNearest(8);
  ASSERT_EQ(g.k, 5);  // capped at n - 1
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::vector<std::uint32_t> row(g.indices.begin() + i * 5, g.indices.begin() + (i + 1) * 5);
    std::sort(row.begin(), row.end());
    std::vector<std::uint32_t> others;
    for (std::uint32_t j = 0; j < 6; ++j)
      if (j != i) others.push_back(j);
    EXPECT_EQ(row, others);
  }
}

TEST(Knn, EmptyAndOnePoint) {
  const std::vector<Eigen::Vector3d> none;
  const KnnIndex empty(none);
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_EQ(empty.allNearest(4).size(), 0u);
  EXPECT_TRUE(empty.nearest(Eigen::Vector3d::Zero(), 3).empty());
  const std::vector<Eigen::Vector3d> one{Eigen::Vector3d(1, 1, 1)};
  const KnnIndex single(one);
  EXPECT_EQ(single.allNearest(4).k, 0);
  ASSERT_EQ(single.nearest(Eigen::Vector3d::Zero(), 3).size(), 1u);
}

TEST(Knn, NonFiniteCoordinateIsNamed) {
  auto p = randomCube(10, 1);
  p[4].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    KnnIndex index(p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(KnnIndex(randomCube(5, 1)).allNearest(0), InputError);
}

TEST(Knn, ArbitraryQueriesMatchBruteForce) {
  const auto p = randomCube(800, 3);
  const KnnIndex index(p);
  const auto queries = randomCube(50, 4, 1.3);
  for (const auto& q : queries) {
    std::vector<Neighbour> expected;
    for (std::size_t j = 0; j < p.size(); ++j)
      expected.push_back({std::uint32_t(j), (p[j] - q).squaredNorm()});
    std::sort(expected.begin(), expected.end(), [](const Neighbour& a, const Neighbour& b) {
      return a.squaredDistance < b.squaredDistance;
    });
    const auto got = index.nearest(q, 6);
    ASSERT_EQ(got.size(), 6u);
    for (int j = 0; j < 6; ++j) EXPECT_EQ(got[j].index, expected[j].index);
  }
}

TEST(Knn, SurveyCoordinatesGiveTheSameNeighbours) {
  const auto p = randomCube(2000, 11, 0.1);
  auto far = p;
  for (auto& x : far) x += Eigen::Vector3d(1e6, -2e6, 1e6);
  const KnnGraph a = KnnIndex(p).allNearest(8), b = KnnIndex(far).allNearest(8);
  // Translation rounds coordinates by ~1e-10 of distances ~1e-2 apart: ranks may swap only
  // where two distances nearly tie, which random points in this test never do.
  EXPECT_EQ(a.indices, b.indices);
}

TEST(Knn, ResultDoesNotDependOnThreads) {
  const auto p = randomCube(5000, 5);
  const KnnIndex index(p);
  KnnOptions one, two;
  one.threads = 1;
  two.threads = 2;
  EXPECT_EQ(index.allNearest(8, one).indices, index.allNearest(8, two).indices);
}

// The sweep's rows for every point, and how many queries it answered through the tree.
std::pair<std::vector<std::vector<Neighbour>>, std::size_t> sweepAll(const KnnIndex& index, int k) {
  const KnnSweep sweep(index, k);
  std::vector<std::vector<Neighbour>> rows(index.size());
  std::size_t viaTree = 0;
  KnnScratch scratch;
  std::vector<Neighbour> block;
  // Uneven runs, so that runs start and end inside cells.
  for (std::size_t begin = 0, step = 1; begin < index.size();
       begin += step, step = step * 3 % 97 + 1) {
    const std::size_t end = std::min(index.size(), begin + step);
    viaTree += sweep.nearestOfSlots(begin, end, block, scratch);
    for (std::size_t s = begin; s < end; ++s) {
      const auto row = block.begin() + std::ptrdiff_t((s - begin) * std::size_t(sweep.k()));
      rows[index.order()[s]].assign(row, row + sweep.k());
    }
  }
  return {rows, viaTree};
}

void expectSweepIsBruteForce(const std::vector<Eigen::Vector3d>& p, int k, const char* what) {
  const KnnIndex index(p);
  const auto [rows, viaTree] = sweepAll(index, k);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto expected = bruteForce(p, i, k);
    ASSERT_EQ(rows[i].size(), expected.size()) << what << ": point " << i;
    for (std::size_t j = 0; j < expected.size(); ++j) {
      EXPECT_EQ(rows[i][j].index, expected[j].index) << what << ": point " << i << " rank " << j;
      EXPECT_EQ(rows[i][j].squaredDistance, expected[j].squaredDistance) << what << ": " << i;
    }
  }
}

// A surface of very uneven density: a sphere sampled densely on one cap and sparsely elsewhere,
// with a few far outliers, so that some queries' k-th neighbours lie beyond their cell block.
std::vector<Eigen::Vector3d> unevenSphere(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> p;
  while (p.size() < n) {
    Eigen::Vector3d x(g(rng), g(rng), g(rng));
    x.normalize();
    if (x.z() < 0.8 && u(rng) < 0.9) continue;  // ten times denser above z = 0.8
    p.push_back(x);
  }
  for (int i = 0; i < 5; ++i) p.push_back(Eigen::Vector3d(3 + i, -4, 2 * i));
  return p;
}

TEST(KnnSweep, MatchesBruteForce) {
  expectSweepIsBruteForce(randomCube(3000, 21), 10, "random cube, k = 10");
  expectSweepIsBruteForce(randomCube(3000, 22), 27, "random cube, k = 27");
  expectSweepIsBruteForce(unevenSphere(4000, 23), 1, "uneven sphere, k = 1");
  expectSweepIsBruteForce(unevenSphere(4000, 24), 11, "uneven sphere, k = 11");
  expectSweepIsBruteForce(unevenSphere(4000, 25), 27, "uneven sphere, k = 27");
}

TEST(KnnSweep, TiesDuplicatesAndTinyClouds) {
  // A grid with every point twice: equal distances everywhere, ties broken by index.
  auto grid = test::planeGrid(12, 12).positions;
  std::vector<Eigen::Vector3d> twice;
  for (const auto& x : grid) twice.push_back(x), twice.push_back(x);
  expectSweepIsBruteForce(twice, 7, "doubled grid");
  // 500 copies of one point beside a small grid: a crowded block the sweep hands to the tree.
  std::vector<Eigen::Vector3d> crowded(500, Eigen::Vector3d(0.5, 0.5, 0));
  for (const auto& x : grid) crowded.push_back(x);
  expectSweepIsBruteForce(crowded, 8, "crowded");
  expectSweepIsBruteForce(std::vector<Eigen::Vector3d>(7, Eigen::Vector3d(1, 2, 3)), 9, "equal");
  expectSweepIsBruteForce(randomCube(2, 26), 5, "two points");
  expectSweepIsBruteForce(randomCube(5, 27), 3, "five points");
  auto far = randomCube(1000, 28, 0.1);
  for (auto& x : far) x += Eigen::Vector3d(1e6, -2e6, 1e6);
  expectSweepIsBruteForce(far, 8, "survey coordinates");
  const KnnIndex one(std::vector<Eigen::Vector3d>{Eigen::Vector3d::Zero()});
  EXPECT_EQ(KnnSweep(one, 4).k(), 0);
}

TEST(KnnSweep, AnswersMostQueriesItselfAndHandsTheRestToTheTree) {
  // Near-uniform surface data: the cells answer (nearly) everything; the outliers and the
  // sparse part of an uneven cloud need the tree. Both paths give the brute-force rows above.
  std::vector<Eigen::Vector3d> sphere;
  std::mt19937_64 rng(29);
  std::normal_distribution<double> g;
  for (int i = 0; i < 20000; ++i)
    sphere.push_back(Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized());
  EXPECT_LT(sweepAll(KnnIndex(sphere), 27).second, sphere.size() / 100);
  const auto uneven = unevenSphere(20000, 30);
  const std::size_t viaTree = sweepAll(KnnIndex(uneven), 27).second;
  EXPECT_GE(viaTree, 5u);  // at least the outliers
  EXPECT_LT(viaTree, uneven.size() / 2);
  EXPECT_THROW(KnnSweep(KnnIndex(sphere), 0), InputError);
}

TEST(Morton, IsAPermutationAndSpatiallyCoherent) {
  const auto p = randomCube(4096, 9);
  const auto order = mortonOrder(p);
  std::vector<std::uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::uint32_t> identity(p.size());
  std::iota(identity.begin(), identity.end(), 0u);
  EXPECT_EQ(sorted, identity);
  // Successive points along the curve are far closer than successive points in random order.
  double along = 0, random = 0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    along += (p[order[i]] - p[order[i - 1]]).norm();
    random += (p[i] - p[i - 1]).norm();
  }
  EXPECT_LT(along, 0.25 * random);
  EXPECT_TRUE(mortonOrder({}).empty());
}

}  // namespace
}  // namespace pf::pointcloud
