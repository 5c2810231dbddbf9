// Tests of pointcloud/tile_pipeline.h: one tile of a split cloud against computeFans on the
// whole cloud (the oracle), the halo check, and the degenerate tiles.

#include "pointcloud/tile_pipeline.h"

#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood_where.h"
#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>

namespace pf::pointcloud {
namespace {

// The tiles make the paper's fans (every distinct fan triangle): the single-machine oracle too.
FanOptions paperFans() {
  FanOptions o;
  o.triangles = FanTriangleSet::kAll;
  return o;
}

using Key = test::TriangleKey;

/// Normals of the same candidates fitted in the same order: equal up to float rounding.
constexpr double kSameNormalCosine = 1.0 - 1e-6;
/// A halo of this many mean spacings holds two candidate balls (k' = 24) of every own point.
constexpr double kWideHaloSpacings = 12.0;

using test::sortedKey;

/// A wavy height field of n random points over the unit square (fixed seed).
std::vector<Eigen::Vector3d> terrain(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& q : p) {
    const double x = u(rng), y = u(rng);
    q = {x, y, 0.05 * std::sin(6.0 * x) * std::cos(4.0 * y)};
  }
  return p;
}

/// The tile x < split (own) plus every point with x < split + halo, in index order.
struct Split {
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::uint8_t> own;
  std::vector<std::uint32_t> global;  // tile point -> index in the whole cloud
  TileFanOptions options;
};

Split leftTile(const std::vector<Eigen::Vector3d>& cloud, double split, double halo) {
  Split s;
  s.options.own.hi.x() = split;
  s.options.extended.hi.x() = split + halo;
  for (std::uint32_t i = 0; i < cloud.size(); ++i)
    if (cloud[i].x() <= split + halo) {
      s.positions.push_back(cloud[i]);
      s.own.push_back(cloud[i].x() < split ? 1 : 0);
      s.global.push_back(i);
    }
  return s;
}

TEST(TilePipeline, OwnTrianglesAndNormalsAreThoseOfTheWholeCloud) {
  const std::size_t n = 6000;
  const auto cloud = terrain(n, 7);
  PointCloud whole;
  whole.positions = cloud;
  const FanResult single = computeFans(whole, paperFans());
  const double spacing = 1.0 / std::sqrt(double(n));
  Split s = leftTile(cloud, 0.5, kWideHaloSpacings * spacing);
  const TileFanResult tile = computeTileFans(s.positions, s.own, s.options);
  ASSERT_EQ(tile.haloFailures, 0u);

  // Oracle: the whole cloud's triangles whose smallest corner is an own point.
  std::set<Key> expected, got;
  for (const Triangle& t : single.mesh.faces) {
    const Key k = sortedKey(t);
    if (cloud[k[0]].x() < 0.5) expected.insert(k);
  }
  for (const Triangle& t : tile.triangles)
    got.insert(sortedKey({s.global[t[0]], s.global[t[1]], s.global[t[2]]}));
  EXPECT_EQ(got.size(), tile.triangles.size()) << "a triangle emitted twice";
  EXPECT_EQ(got, expected);

  std::size_t ownCount = 0, computed = 0;
  for (std::size_t i = 0; i < s.positions.size(); ++i) {
    computed += tile.computed[i];
    if (!s.own[i]) continue;
    ++ownCount;
    EXPECT_TRUE(tile.exact[i] && tile.computed[i]) << i;
    // One piece, seeded +z at its top, on both sides: the same signs.
    const double cosine = double(tile.normals[i].dot(single.mesh.vertices.normals[s.global[i]]));
    EXPECT_GT(cosine, kSameNormalCosine) << "point " << s.global[i];
  }
  // Rings only where they can reach the own points: not for the outer halo.
  EXPECT_LT(computed, s.positions.size());
  EXPECT_GT(computed, ownCount);
  EXPECT_EQ(tile.components, 1u);
}

// computeNeighbourhoodsWhere (neighbourhood_where.h), the rings the tile pipeline is made of:
// the accepted points' rings are computeNeighbourhoods', every k'-th distance the kNN one's.
TEST(TilePipeline, SelectedRingsAreTheWholeCloudsRings) {
  const auto cloud = terrain(2000, 5);
  const NeighbourhoodOptions options;
  const Neighbourhoods all = computeNeighbourhoods(cloud, options);
  const KnnIndex index(cloud);
  std::vector<double> kth;
  const Neighbourhoods some = computeNeighbourhoodsWhere(
      index, cloud, options, [](std::uint32_t i, double) { return i % 3 == 0; }, kth);
  ASSERT_EQ(some.size(), cloud.size());
  ASSERT_EQ(kth.size(), cloud.size());
  const KnnGraph knn = index.allNearest(3 * options.k);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto a = all.ring(i), b = some.ring(i);
    if (i % 3 == 0) {
      EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << i;
      EXPECT_EQ(all.boundary[i], some.boundary[i]);
    } else {
      EXPECT_TRUE(b.empty());
      EXPECT_EQ(some.boundary[i], 1);
    }
    EXPECT_EQ(kth[i], std::sqrt(knn.squaredDistances[(i + 1) * std::size_t(knn.k) - 1]));
  }
}

// computeNeighbourhoodsWithinHops (neighbourhood_where.h), the rings of a smoothing tile: the
// depth of every point is the breadth-first hop count from the seeds over the whole cloud's
// rings, the points within `hops` get exactly those rings, the others none, and the k'-th
// distance of every point within `hops` is the kNN one's (the others' where searched, else
// infinite).
TEST(TilePipeline, RingsWithinHopsAreTheWholeCloudsRings) {
  const auto cloud = terrain(12000, 13);
  const NeighbourhoodOptions options;
  const Neighbourhoods all = computeNeighbourhoods(cloud, options);
  const KnnIndex index(cloud);
  const KnnGraph knn = index.allNearest(3 * options.k);
  std::vector<std::uint8_t> seeds(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) seeds[i] = cloud[i].x() < 0.15 ? 1 : 0;
  for (int hops : {0, 1, 4}) {
    // The expected depths: breadth first over every point's full ring.
    std::vector<int> expected(cloud.size(), -1);
    std::vector<std::uint32_t> frontier;
    for (std::uint32_t i = 0; i < cloud.size(); ++i)
      if (seeds[i]) expected[i] = 0, frontier.push_back(i);
    for (int h = 1; h <= hops + 1; ++h) {
      std::vector<std::uint32_t> next;
      for (std::uint32_t i : frontier)
        for (std::uint32_t j : all.ring(i))
          if (expected[j] < 0) expected[j] = h, next.push_back(j);
      frontier.swap(next);
    }
    std::vector<double> kth;
    std::vector<std::uint16_t> depth;
    const Neighbourhoods near =
        computeNeighbourhoodsWithinHops(index, cloud, options, seeds, hops, kth, depth);
    ASSERT_EQ(near.size(), cloud.size());
    std::size_t withRings = 0, searched = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const int d = depth[i] == kBeyondHops ? -1 : int(depth[i]);
      EXPECT_EQ(d, expected[i]) << "point " << i << ", hops " << hops;
      const auto a = all.ring(i), b = near.ring(i);
      if (expected[i] >= 0 && expected[i] <= hops) {
        ++withRings;
        EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << i;
        EXPECT_EQ(all.boundary[i], near.boundary[i]);
        EXPECT_EQ(all.planeNormals[i], near.planeNormals[i]);
      } else {
        EXPECT_TRUE(b.empty()) << i;
        EXPECT_EQ(near.boundary[i], 1);
      }
      const double exact = std::sqrt(knn.squaredDistances[(i + 1) * std::size_t(knn.k) - 1]);
      if (expected[i] >= 0 && expected[i] <= hops)
        EXPECT_EQ(kth[i], exact) << i;
      else
        EXPECT_TRUE(kth[i] == exact || std::isinf(kth[i])) << i;
      searched += std::isinf(kth[i]) ? 0 : 1;
    }
    // Only the blocks the hops reach were searched (12,000 points: 12 blocks of 1,024).
    if (hops == 0) {
      EXPECT_LT(searched, cloud.size());
    }
    // Some points beyond the hops were left out; at 0 hops the seeds alone have rings.
    const std::size_t seedCount = std::size_t(std::count(seeds.begin(), seeds.end(), 1));
    EXPECT_LT(withRings, cloud.size()) << hops;
    if (hops == 0)
      EXPECT_EQ(withRings, seedCount);
    else
      EXPECT_GT(withRings, seedCount) << hops;
  }
  std::vector<double> kth;
  std::vector<std::uint16_t> depth;
  EXPECT_THROW(computeNeighbourhoodsWithinHops(index, cloud, options, seeds, -1, kth, depth),
               InputError);
  seeds.pop_back();
  EXPECT_THROW(computeNeighbourhoodsWithinHops(index, cloud, options, seeds, 1, kth, depth),
               InputError);
}

TEST(TilePipeline, ANarrowHaloIsReported) {
  const auto cloud = terrain(4000, 3);
  const double spacing = 1.0 / std::sqrt(4000.0);
  Split s = leftTile(cloud, 0.5, 0.5 * spacing);
  const std::size_t fans = computeTileFans(s.positions, s.own, s.options).haloFailures;
  EXPECT_GT(fans, 0u);
  // Normals alone need the own points' neighbourhoods only, not those of the halo points
  // with rings: no more failures than with fans.
  s.options.fans = false;
  const std::size_t normals = computeTileFans(s.positions, s.own, s.options).haloFailures;
  EXPECT_GT(normals, 0u);
  EXPECT_LE(normals, fans);
  Split wide = leftTile(cloud, 0.5, kWideHaloSpacings * spacing);
  EXPECT_EQ(computeTileFans(wide.positions, wide.own, wide.options).haloFailures, 0u);
}

TEST(TilePipeline, AnUnboundedTileIsTheWholeCloud) {
  const auto cloud = terrain(3000, 11);
  PointCloud whole;
  whole.positions = cloud;
  const FanResult single = computeFans(whole, paperFans());
  const std::vector<std::uint8_t> own(cloud.size(), 1);
  const TileFanResult tile = computeTileFans(cloud, own, TileFanOptions{});
  EXPECT_EQ(tile.haloFailures, 0u);
  EXPECT_EQ(tile.trianglesBeforeDedup, single.trianglesBeforeDedup);
  std::set<Key> a, b;
  for (const Triangle& t : single.mesh.faces) a.insert(sortedKey(t));
  for (const Triangle& t : tile.triangles) b.insert(sortedKey(t));
  EXPECT_EQ(a, b);
}

TEST(TilePipeline, EmptyOneAndDuplicatePoints) {
  TileFanOptions options;
  EXPECT_TRUE(computeTileFans({}, {}, options).triangles.empty());
  const TileFanResult one = computeTileFans({{0, 0, 0}}, {1}, options);
  EXPECT_EQ(one.normals.size(), 1u);
  EXPECT_TRUE(one.triangles.empty());
  // Fewer points than k' + 1: every point's k'-th distance is infinite, so a bounded tile
  // cannot vouch for them.
  options.extended.hi.x() = 10;
  options.own.hi.x() = 5;
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 1, 1));
  const TileFanResult dup = computeTileFans(same, std::vector<std::uint8_t>(5, 1), options);
  EXPECT_EQ(dup.haloFailures, 5u);
  EXPECT_TRUE(dup.triangles.empty());
}

TEST(TilePipeline, BadInputIsRefused) {
  TileFanOptions options;
  options.extended.hi.x() = 1;
  EXPECT_THROW(computeTileFans({{0, 0, 0}}, {1, 1}, options), InputError);
  EXPECT_THROW(computeTileFans({{2, 0, 0}}, {1}, options), InputError);
  EXPECT_THROW(computeTileFans({{NAN, 0, 0}}, {1}, options), InputError);
  options.neighbourhood.k = 1;
  EXPECT_THROW(computeTileFans({{0, 0, 0}}, {1}, options), InputError);
}

}  // namespace
}  // namespace pf::pointcloud
