// pointcloud/reduction.h: reduction by information content (Section 5.1), the detail vectors
// it records (5.2), and the paper's Figure 7 claim on the bunny.

#include "pointcloud/reduction.h"

#include "pointcloud/fan_distance.h"
#include "pointcloud/local_ring.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/neighbourhood.h"

#include "pointcloud/io.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>

namespace pf::pointcloud {
namespace {

// Reinsertion recomputes the same frame and base point from the same (or rigidly moved)
// doubles: the error is a few ulps of the coordinates times the ring size.
constexpr double kRestoreTolerance = 1e-9;

// The reference: after every deletion, recompute every ring, normal and M from scratch.
std::vector<std::uint32_t> bruteForceOrder(const PointCloud& cloud, const ReductionOptions& opt,
                                           std::size_t toDelete) {
  const std::size_t n = cloud.size();
  const auto& pos = cloud.positions;
  std::vector<bool> alive(n, true);
  std::vector<std::uint32_t> order;
  const bool colour = cloud.hasColors() && opt.weights.colour > 0;
  const bool angle = opt.rings == ReductionRings::Angle;
  for (std::size_t step = 0; step < toDelete; ++step) {
    const std::size_t present = n - step;
    // The candidate set: the k nearest present points, or the k' = 3k for angle rings.
    const std::size_t k = std::min<std::size_t>(std::size_t(opt.k) * (angle ? 3 : 1), present - 1);
    std::vector<LocalRing> rings(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!alive[i]) continue;
      std::vector<std::pair<double, std::uint32_t>> byDistance;
      for (std::size_t j = 0; j < n; ++j)
        if (alive[j] && j != i)
          byDistance.emplace_back(test::squaredLeftToRight(pos[i], pos[j]), std::uint32_t(j));
      std::sort(byDistance.begin(), byDistance.end());
      std::vector<std::uint32_t> nearest;
      for (std::size_t j = 0; j < k; ++j) nearest.push_back(byDistance[j].second);
      if (angle)
        selectAngleRingInto(pos, std::uint32_t(i), nearest.data(), nearest.size(), opt.k,
                            opt.maxAngle, rings[i]);
      else
        rings[i] = sortRing(pos, std::uint32_t(i), nearest, opt.maxAngle);
    }
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t bestId = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!alive[i] || (!opt.mask.empty() && !opt.mask[i])) continue;
      std::vector<Eigen::Vector3d> qs, ns;
      std::vector<Eigen::Vector3f> cs;
      for (std::uint32_t q : rings[i].ids) {
        qs.push_back(pos[q]);
        ns.push_back(rings[q].normal);
        if (colour) cs.push_back(cloud.colors[q]);
      }
      const double m = informationTerms(pos[i], rings[i].normal, qs, ns,
                                        colour ? &cloud.colors[i] : nullptr, colour ? &cs : nullptr)
                           .total(opt.weights);
      if (m < best) best = m, bestId = std::uint32_t(i);
    }
    alive[bestId] = false;
    order.push_back(bestId);
  }
  return order;
}

const ReductionRings kBothRings[] = {ReductionRings::Angle, ReductionRings::Nearest};

// The loop's second thread (refills ahead, background rebuilds) and the first kd-tree built
// beside the sweep change nothing: one thread and two give the same deletions and details.
TEST(Reduction, OneThreadOrTwoGiveTheSameResult) {
  const PointCloud c = test::bumpySurface(20000, 9);
  for (ReductionRings rings : kBothRings)
    for (int k : {4, 8}) {
      SCOPED_TRACE(ringsName(rings));
      ReductionOptions opt;
      opt.rings = rings;
      opt.k = k;
      opt.keepFraction = 0.1;
      opt.threads = 1;
      const auto one = reducePointCloud(c, opt);
      opt.threads = 2;
      const auto two = reducePointCloud(c, opt);
      EXPECT_EQ(one.deletionOrder, two.deletionOrder) << "k = " << k;
      EXPECT_EQ(one.keptIds, two.keptIds);
      EXPECT_EQ(one.hierarchy.ringIds, two.hierarchy.ringIds);
      ASSERT_EQ(one.hierarchy.details.size(), two.hierarchy.details.size());
      for (std::size_t i = 0; i < one.hierarchy.details.size(); ++i)
        ASSERT_EQ(one.hierarchy.details[i], two.hierarchy.details[i]) << "record " << i;
      EXPECT_GT(two.treeRebuilds, 1u);  // the background rebuilds did happen
    }
}

// Every recorded field of two results, bit for bit.
void expectSameResult(const ReductionResult& a, const ReductionResult& b) {
  EXPECT_EQ(a.deletionOrder, b.deletionOrder);
  EXPECT_EQ(a.keptIds, b.keptIds);
  EXPECT_EQ(a.ringUpdates, b.ringUpdates);
  EXPECT_EQ(a.informationUpdates, b.informationUpdates);
  const MultiresolutionHierarchy &ha = a.hierarchy, &hb = b.hierarchy;
  EXPECT_EQ(ha.recordIds, hb.recordIds);
  EXPECT_EQ(ha.recordClosed, hb.recordClosed);
  EXPECT_EQ(ha.ringOffsets, hb.ringOffsets);
  EXPECT_EQ(ha.ringIds, hb.ringIds);
  EXPECT_EQ(ha.gammas, hb.gammas);  // float ==: bit for bit but for NaN, which never occurs
  ASSERT_EQ(ha.details.size(), hb.details.size());
  for (std::size_t i = 0; i < ha.details.size(); ++i)
    ASSERT_EQ(ha.details[i], hb.details[i]) << "record " << i;
}

// The batches of the two-thread loop (deletions computed ahead, committed in the queue's order)
// against the one-at-a-time loop of one thread: the same deletions, rings, weights and detail
// vectors, with colours, a mask and a redundancy radius too, and the batches did carry the run.
TEST(Reduction, BatchesEqualTheOneAtATimeOrder) {
  PointCloud c = test::bumpySurface(12000, 21);
  for (std::size_t i = 0; i < 50; ++i) c.positions.push_back(c.positions[7 * i]);  // duplicates
  for (std::size_t i = 0; i < c.size(); ++i)
    c.colors.emplace_back(float(i % 5 == 0), 0.5f, c.positions[i].y() > 0.5 ? 1.0f : 0.0f);
  for (int variant = 0; variant < 3; ++variant) {
    SCOPED_TRACE(variant);
    ReductionOptions opt;
    opt.keepFraction = 0.1;
    if (variant == 1) {
      opt.mask.assign(c.size(), true);
      for (std::size_t i = 0; i < c.size(); i += 3) opt.mask[i] = false;
    }
    if (variant == 2) opt.redundancyRadius = 0.006;  // about the spacing: stops early
    opt.threads = 1;
    const auto one = reducePointCloud(c, opt);
    opt.threads = 2;
    const auto two = reducePointCloud(c, opt);
    expectSameResult(one, two);
    EXPECT_EQ(one.batchedDeletions, 0u);
    if (variant == 2) {
      EXPECT_LT(two.deletionOrder.size(), c.size() - c.size() / 10);  // stopped early
    }
    // Most deletions came from batches (the rest: batches cut short, the last few points).
    EXPECT_GT(two.batchedDeletions, two.deletionOrder.size() / 2);
  }
}

// Batches against the brute-force reference, down to where the loop leaves them (fewer than
// 2 (16 + k + 2) points present), with the rings each deleted point had: those of the brute
// force at its step.
TEST(Reduction, BatchedOrderAndRingsEqualBruteForce) {
  PointCloud c = test::bumpySurface(260, 8);
  c.positions.push_back(c.positions[3]);  // a duplicate
  ReductionOptions opt;
  opt.threads = 2;
  opt.targetPoints = 40;
  const auto fast = reducePointCloud(c, opt);
  ASSERT_EQ(fast.deletionOrder.size(), c.size() - 40);
  EXPECT_GT(fast.batchedDeletions, 0u);
  EXPECT_EQ(fast.deletionOrder, bruteForceOrder(c, opt, c.size() - 40));
  // The ring recorded with each deletion is the brute-force one (k nearest present, by angle).
  std::vector<bool> alive(c.size(), true);
  const auto& h = fast.hierarchy;
  for (std::size_t r = 0; r < h.recordIds.size(); ++r) {
    const std::uint32_t d = h.recordIds[r];
    std::vector<std::pair<double, std::uint32_t>> byDistance;
    for (std::uint32_t j = 0; j < c.size(); ++j)
      if (alive[j] && j != d)
        byDistance.emplace_back(test::squaredLeftToRight(c.positions[d], c.positions[j]), j);
    std::sort(byDistance.begin(), byDistance.end());
    std::vector<std::uint32_t> nearest;
    for (std::size_t j = 0; j < std::size_t(opt.k); ++j) nearest.push_back(byDistance[j].second);
    const LocalRing ring = sortRing(c.positions, d, nearest, opt.maxAngle);
    const std::vector<std::uint32_t> recorded(
        h.ringIds.begin() + std::ptrdiff_t(h.ringOffsets[r]),
        h.ringIds.begin() + std::ptrdiff_t(h.ringOffsets[r + 1]));
    ASSERT_EQ(recorded, ring.ids) << "record " << r;
    alive[d] = false;
  }
}

TEST(Reduction, QueueOrderEqualsBruteForceRecomputation) {
  PointCloud c = test::bumpySurface(160, 1);
  c.positions.push_back(c.positions[10]);  // a duplicate
  for (std::size_t i = 0; i < c.size(); ++i)
    c.colors.emplace_back(float(i % 3 == 0), 0.5f, c.positions[i].x() > 0.5 ? 1.0f : 0.0f);
  for (ReductionRings rings : kBothRings) {
    SCOPED_TRACE(ringsName(rings));
    ReductionOptions opt;
    opt.rings = rings;
    opt.targetPoints = 20;
    const auto fast = reducePointCloud(c, opt);
    ASSERT_EQ(fast.deletionOrder.size(), c.size() - 20);
    EXPECT_EQ(fast.deletionOrder, bruteForceOrder(c, opt, c.size() - 20));
    EXPECT_GT(fast.informationUpdates, 0u);  // M did change under deletions
    // With a mask, only masked points go, and the order is still exact.
    opt.mask.assign(c.size(), false);
    for (std::size_t i = 0; i < c.size(); i += 2) opt.mask[i] = true;
    opt.targetPoints = 100;
    const auto masked = reducePointCloud(c, opt);
    EXPECT_EQ(masked.deletionOrder, bruteForceOrder(c, opt, masked.deletionOrder.size()));
    for (std::uint32_t d : masked.deletionOrder) EXPECT_TRUE(opt.mask[d]);
  }
}

// On a grid kNN distances tie everywhere, also across the end of the cached candidate lists
// (their first fill then comes from the tree, not the sweep): the order must still be exact.
// Angle rings on a grid also tie in angle, and their candidate sets reach across the edges.
TEST(Reduction, QueueOrderEqualsBruteForceRecomputationOnAGrid) {
  const PointCloud grid = test::planeGrid(14, 12, 0.1);
  for (ReductionRings rings : kBothRings)
    for (int k : {4, 8}) {
      ReductionOptions opt;
      opt.rings = rings;
      opt.k = k;
      opt.targetPoints = 30;
      const auto fast = reducePointCloud(grid, opt);
      ASSERT_EQ(fast.deletionOrder.size(), grid.size() - 30);
      EXPECT_EQ(fast.deletionOrder, bruteForceOrder(grid, opt, grid.size() - 30))
          << ringsName(rings) << ", k = " << k;
    }
}

// Down to the last few points, where the candidate sets are all the other points and shrink at
// every deletion, and on the paper's Figure 1 sampling (a row denser than the grid around it).
TEST(Reduction, AngleRingOrderEqualsBruteForceDownToThreePoints) {
  PointCloud c = test::bumpySurface(40, 5);
  for (int i = 0; i < 6; ++i) c.positions.emplace_back(0.3 + 0.04 * i, 0.52, 0.0);
  ReductionOptions opt;
  opt.rings = ReductionRings::Angle;
  opt.k = 4;
  opt.targetPoints = 3;
  const auto fast = reducePointCloud(c, opt);
  EXPECT_EQ(fast.deletionOrder, bruteForceOrder(c, opt, c.size() - 3));
}

// The reduction's angle rings are the rings of `pointfan fans` (computeNeighbourhoods) on the
// same candidates: members, their order and the boundary flag.
TEST(Reduction, AngleRingsAreTheSection3Neighbourhoods) {
  const PointCloud c = test::bumpySurface(3000, 3);
  NeighbourhoodOptions no;
  no.k = 6;
  const Neighbourhoods nb = computeNeighbourhoods(c.positions, no);
  const MutableKnn knn(c.positions);
  std::vector<std::uint32_t> candidates;
  LocalRing ring;
  std::size_t boundary = 0;
  for (std::uint32_t i = 0; i < c.size(); ++i) {
    knn.nearest(c.positions[i], 3 * std::size_t(no.k), i, candidates);
    selectAngleRingInto(c.positions, i, candidates.data(), candidates.size(), no.k, no.maxAngle,
                        ring);
    const IndexRange expected = nb.ring(i);
    ASSERT_EQ(ring.ids, std::vector<std::uint32_t>(expected.begin(), expected.end()))
        << "point " << i;
    ASSERT_EQ(!ring.closed, nb.isBoundary(i)) << "point " << i;
    // Float normals in Neighbourhoods: the same plane to single precision.
    EXPECT_GT(std::abs(ring.normal.dot(nb.planeNormals[i].cast<double>())), 1 - 1e-6);
    boundary += nb.isBoundary(i);
  }
  EXPECT_GT(boundary, 0u);  // the patch's edge was covered too
}

// Linsen (2001), Figure 1: p lies beside a row of points denser than the grid around it, so
// its k nearest all lie on the row's side. Its nearest ring is one-sided (open, every member
// above p); its angle ring reaches the grid points below p and closes. Observed through the
// record of p, the only point the mask lets go.
TEST(Reduction, Figure1OneSidedNearestRingIsTwoSidedWithAngleRings) {
  PointCloud c;
  for (int y = -4; y <= 4; ++y)
    for (int x = -4; x <= 4; ++x) c.positions.emplace_back(x, y, 0.0);
  const std::uint32_t p = 40;  // (0, 0)
  ASSERT_EQ(c.positions[p], Eigen::Vector3d(0, 0, 0));
  for (int j = -5; j <= 5; ++j) c.positions.emplace_back(0.1 * j + 0.05, 0.3, 0.0);
  for (ReductionRings rings : kBothRings) {
    ReductionOptions opt;
    opt.rings = rings;
    opt.k = 8;
    opt.mask.assign(c.size(), false);
    opt.mask[p] = true;
    opt.targetPoints = c.size() - 1;
    const auto r = reducePointCloud(c, opt);
    ASSERT_EQ(r.deletionOrder, std::vector<std::uint32_t>{p});
    const MultiresolutionHierarchy& h = r.hierarchy;
    ASSERT_EQ(h.records(), 1u);
    std::size_t below = 0;
    for (std::uint64_t j = h.ringOffsets[0]; j < h.ringOffsets[1]; ++j)
      below += c.positions[h.ringIds[j]].y() < 0;
    if (rings == ReductionRings::Nearest) {
      EXPECT_EQ(below, 0u) << "the k nearest lie on the row";
      EXPECT_EQ(h.recordClosed[0], 0);
    } else {
      EXPECT_GT(below, 0u) << "the angle criterion fills the gap below p";
      EXPECT_EQ(h.recordClosed[0], 1);
    }
  }
}

TEST(Reduction, PlaneLosesInteriorBeforeBoundaryAndKeepsCorners) {
  // On a plane M_p and M_c vanish, so under M_d + M_p + M_c the order is that of M_d:
  // boundary points have one-sided, farther neighbours and a larger M_d. Asserted: M_p and M_c
  // are 0 for every point; the first tenth of the deletions are interior points; all four
  // corners survive a reduction to 40 %; the share of boundary points kept exceeds the share of
  // interior points kept.
  const int nx = 24, ny = 20;
  PointCloud grid = test::planeGrid(nx, ny, 0.1);
  ReductionOptions opt;
  opt.weights = InformationWeights{1, 1, 1, 0, 0};
  opt.keepFraction = 0.4;
  auto onBoundary = [&](std::uint32_t i) {
    const int x = int(i) % nx, y = int(i) / nx;
    return x == 0 || y == 0 || x == nx - 1 || y == ny - 1;
  };
  {
    MutableKnn knn(grid.positions);
    std::vector<LocalRing> rings(grid.size());
    for (std::uint32_t i = 0; i < grid.size(); ++i) {
      std::vector<std::uint32_t> near;
      knn.nearest(grid.positions[i], 8, i, near);
      rings[i] = sortRing(grid.positions, i, near);
    }
    for (std::uint32_t i = 0; i < grid.size(); ++i) {
      std::vector<Eigen::Vector3d> qs, ns;
      for (auto q : rings[i].ids) qs.push_back(grid.positions[q]), ns.push_back(rings[q].normal);
      const auto t = informationTerms(grid.positions[i], rings[i].normal, qs, ns);
      EXPECT_LT(t.p, 1e-20);
      EXPECT_LT(t.c, 1e-20);
    }
  }
  const auto r = reducePointCloud(grid, opt);
  ASSERT_EQ(r.cloud.size(), std::size_t(std::llround(0.4 * nx * ny)));
  const std::size_t firstTenth = r.deletionOrder.size() / 10;
  for (std::size_t s = 0; s < firstTenth; ++s) EXPECT_FALSE(onBoundary(r.deletionOrder[s])) << s;
  const std::set<std::uint32_t> kept(r.keptIds.begin(), r.keptIds.end());
  for (std::uint32_t corner :
       {0u, std::uint32_t(nx - 1), std::uint32_t(nx * (ny - 1)), std::uint32_t(nx * ny - 1)})
    EXPECT_TRUE(kept.count(corner)) << "corner " << corner;
  double boundaryKept = 0, boundary = 0, interiorKept = 0, interior = 0;
  for (std::uint32_t i = 0; i < grid.size(); ++i) {
    (onBoundary(i) ? boundary : interior) += 1;
    if (kept.count(i)) (onBoundary(i) ? boundaryKept : interiorKept) += 1;
  }
  EXPECT_GT(boundaryKept / boundary, interiorKept / interior);
}

TEST(Reduction, ReinsertionRestoresEveryPoint) {
  PointCloud c = test::sphere(3000, 2.0, Eigen::Vector3d(5, -3, 1), 9);
  for (ReductionRings rings : kBothRings) {
    SCOPED_TRACE(ringsName(rings));
    ReductionOptions opt;
    opt.rings = rings;
    opt.keepFraction = 0.1;
    const auto r = reducePointCloud(c, opt);
    ASSERT_EQ(r.hierarchy.records(), c.size() - r.cloud.size());
    const LevelCloud full = reinsert(r.hierarchy, c.size());
    ASSERT_EQ(full.cloud.size(), c.size());
    double worst = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      EXPECT_EQ(full.ids[i], i);
      worst = std::max(worst, (full.cloud.positions[i] - c.positions[i]).norm());
    }
    EXPECT_LT(worst, kRestoreTolerance);
    // An intermediate level holds the last-deleted points exactly too.
    const LevelCloud half = reinsert(r.hierarchy, c.size() / 2);
    ASSERT_EQ(half.cloud.size(), c.size() / 2);
    for (std::size_t i = 0; i < half.cloud.size(); ++i)
      EXPECT_LT((half.cloud.positions[i] - c.positions[half.ids[i]]).norm(), kRestoreTolerance);
  }
}

TEST(Reduction, DetailsFollowARigidMotionOfTheCoarseLevel) {
  PointCloud c = test::torus(2500, 1.0, 0.35, 4);
  ReductionOptions opt;
  opt.keepFraction = 0.15;
  const auto r = reducePointCloud(c, opt);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.3, -1, 2).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(10, 20, -5);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& p : r.cloud.positions) moved.push_back(R * p + t);
  const LevelCloud full = reinsert(r.hierarchy, c.size(), &moved);
  ASSERT_EQ(full.cloud.size(), c.size());
  double worst = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    worst = std::max(worst, (full.cloud.positions[i] - (R * c.positions[i] + t)).norm());
  // Frames are refitted from rotated coordinates: eigenvectors agree to ~1e-13, amplified a
  // little through the chain of reinsertions.
  constexpr double kMotionTolerance = 1e-7;
  EXPECT_LT(worst, kMotionTolerance);
}

TEST(Reduction, KeptPointsKeepEveryAttribute) {
  PointCloud c = test::sphere(800, 1.0, Eigen::Vector3d::Zero(), 2, true);
  ScalarField conf{"confidence", "float", {}};
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.colors.emplace_back(float(i % 5) / 5.0f, 0.25f, 1.0f);
    c.scanIds.push_back(std::uint32_t(i % 3));
    conf.values.push_back(double(i) * 0.5);
  }
  c.scalars.push_back(conf);
  c.scanners = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(0, 5, 0)};
  ReductionOptions opt;
  opt.keepFraction = 0.3;
  const auto r = reducePointCloud(c, opt);
  ASSERT_EQ(r.cloud.size(), r.keptIds.size());
  for (std::size_t j = 0; j < r.cloud.size(); ++j) {
    const std::uint32_t i = r.keptIds[j];
    EXPECT_EQ(r.cloud.positions[j], c.positions[i]);
    EXPECT_EQ(r.cloud.normals[j], c.normals[i]);
    EXPECT_EQ(r.cloud.colors[j], c.colors[i]);
    EXPECT_EQ(r.cloud.scanIds[j], c.scanIds[i]);
    EXPECT_EQ(r.cloud.scalars[0].values[j], c.scalars[0].values[i]);
  }
  EXPECT_EQ(r.cloud.scanners, c.scanners);
  const LevelCloud full = reinsert(r.hierarchy, c.size());
  EXPECT_EQ(full.cloud.normals, c.normals);
  EXPECT_EQ(full.cloud.colors, c.colors);
  EXPECT_EQ(full.cloud.scanIds, c.scanIds);
  EXPECT_EQ(full.cloud.scalars[0].values, c.scalars[0].values);
}

TEST(Reduction, ColourTermKeepsPointsAlongAColourEdge) {
  // A plane, red for x < 1.45, blue beyond: with M_colour the points next to the edge carry more
  // information and more of them survive.
  const int nx = 30, ny = 30;
  const double h = 0.1;
  PointCloud c = test::planeGrid(nx, ny, h);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.2 * h, 0.2 * h);
  for (auto& p : c.positions) p += Eigen::Vector3d(jitter(rng), jitter(rng), 0);
  const double edge = 1.45;
  for (const auto& p : c.positions)
    c.colors.push_back(p.x() < edge ? Eigen::Vector3f(1, 0, 0) : Eigen::Vector3f(0, 0, 1));
  auto nearEdge = [&](const PointCloud& r) {
    int count = 0;
    for (const auto& p : r.positions) count += std::abs(p.x() - edge) < 1.5 * h;
    return count;
  };
  ReductionOptions opt;
  opt.keepFraction = 0.3;
  opt.weights = InformationWeights{1, 1, 1, 1, 0};
  const auto without = reducePointCloud(c, opt);
  opt.weights.colour = 1;
  const auto with = reducePointCloud(c, opt);
  ASSERT_EQ(with.cloud.size(), without.cloud.size());
  // The edge band holds 3 of 30 columns; without colour it keeps about its share, with colour
  // clearly more: asked for at least 1.5 times as many.
  constexpr double kEdgeGain = 1.5;
  EXPECT_GT(nearEdge(with.cloud), kEdgeGain * nearEdge(without.cloud));
}

TEST(Reduction, DegenerateInputsAreDefined) {
  PointCloud empty;
  const auto e = reducePointCloud(empty);
  EXPECT_TRUE(e.cloud.empty());
  EXPECT_TRUE(e.deletionOrder.empty());

  PointCloud one;
  one.positions = {{1, 2, 3}};
  ReductionOptions opt;
  opt.keepFraction = 0.1;
  const auto o = reducePointCloud(one, opt);
  EXPECT_EQ(o.cloud.size(), 1u);  // a non-empty input keeps at least one point

  // Fewer than k + 1 points: everybody is everybody's neighbour; still exact reinsertion.
  PointCloud few;
  few.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.2}, {0.5, 0.5, 0.5}};
  opt.targetPoints = 2;
  const auto f = reducePointCloud(few, opt);
  EXPECT_EQ(f.cloud.size(), 2u);
  EXPECT_EQ(f.deletionOrder, bruteForceOrder(few, opt, 3));
  const auto fr = reinsert(f.hierarchy, few.size());
  for (std::size_t i = 0; i < few.size(); ++i)
    EXPECT_LT((fr.cloud.positions[i] - few.positions[i]).norm(), kRestoreTolerance);

  // Collinear points.
  PointCloud line;
  for (int i = 0; i < 30; ++i) line.positions.emplace_back(0.1 * i, 0.2 * i, 0.0);
  opt.targetPoints = 5;
  const auto l = reducePointCloud(line, opt);
  EXPECT_EQ(l.cloud.size(), 5u);
  const auto lr = reinsert(l.hierarchy, line.size());
  for (std::size_t i = 0; i < line.size(); ++i)
    EXPECT_LT((lr.cloud.positions[i] - line.positions[i]).norm(), kRestoreTolerance);

  // Duplicates: a point with a twin has M_d of only k - 1 real distances, so the twins go first
  // (one of each pair), and reinsertion puts them back on top of each other.
  PointCloud dup = test::fibonacciSphere(400);
  for (std::uint32_t i = 0; i < 5; ++i) dup.positions.push_back(dup.positions[i * 50]);
  ReductionOptions d;
  d.weights = InformationWeights{1, 0, 0, 0, 0};
  d.targetPoints = 400;
  const auto dr = reducePointCloud(dup, d);
  std::set<std::uint32_t> pairs;
  for (std::uint32_t x : dr.deletionOrder) pairs.insert(x >= 400 ? (x - 400) * 50 : x);
  EXPECT_EQ(pairs, (std::set<std::uint32_t>{0, 50, 100, 150, 200}));
  const auto drr = reinsert(dr.hierarchy, dup.size());
  for (std::size_t i = 0; i < dup.size(); ++i)
    EXPECT_LT((drr.cloud.positions[i] - dup.positions[i]).norm(), kRestoreTolerance);
}

// The limits the command line and the Python module share, with the words both show.
TEST(Reduction, ValidateNamesTheOptionAndItsRange) {
  auto refusal = [](const ReductionOptions& o) -> std::string {
    try {
      validate(o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  ReductionOptions o;
  EXPECT_EQ(refusal(o), "");
  o.k = kMaxReductionNeighbours + 45;
  EXPECT_EQ(refusal(o), "k = 300: must be 1 to 255");
  o.k = 0;
  EXPECT_EQ(refusal(o), "k = 0: must be 1 to 255");
  o.k = 1;
  EXPECT_EQ(refusal(o), "");
  o.rings = ReductionRings::Angle;  // rings of up to 3k members, a byte in a .pfh
  EXPECT_EQ(refusal(o), "k = 1: must be 3 to 85 with angle rings");
  o.k = 86;
  EXPECT_EQ(refusal(o), "k = 86: must be 3 to 85 with angle rings");
  o.k = 85;
  EXPECT_EQ(refusal(o), "");
  EXPECT_STREQ(ringsName(parseReductionRings("angle")), "angle");
  EXPECT_STREQ(ringsName(parseReductionRings("nearest")), "nearest");
  try {
    parseReductionRings("knn");
    ADD_FAILURE() << "rings = knn accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "rings = knn: must be angle or nearest");
  }
  o = {};
  o.keepFraction = 1.5;
  EXPECT_EQ(refusal(o), "keep = 1.5: must be in (0, 1]");
  o.targetPoints = 10;
  EXPECT_EQ(refusal(o), "") << "the fraction is not used when a point count is given";
  o = {};
  o.maxAngle = M_PI;
  EXPECT_EQ(refusal(o), "max angle = 180 degrees: must lie strictly between 0 and 180");
  o.k = 300;
  try {
    reducePointCloud(PointCloud{}, o);
    ADD_FAILURE() << "k = 300 accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "k = 300: must be 1 to 255") << "checked first, even for no points";
  }
}

TEST(Reduction, BadInputIsAnInputError) {
  PointCloud c = test::bumpySurface(50, 2);
  ReductionOptions opt;
  opt.k = 0;
  EXPECT_THROW(reducePointCloud(c, opt), InputError);
  opt = {};
  opt.keepFraction = 0;
  EXPECT_THROW(reducePointCloud(c, opt), InputError);
  opt = {};
  opt.keepFraction = 1.5;
  EXPECT_THROW(reducePointCloud(c, opt), InputError);
  opt = {};
  opt.mask.assign(3, true);
  EXPECT_THROW(reducePointCloud(c, opt), InputError);
  c.positions[7].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    reducePointCloud(c);
    FAIL() << "NaN accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 7"), std::string::npos) << e.what();
  }
}

TEST(Reduction, CancelledWhenProgressSaysStop) {
  PointCloud c = test::bumpySurface(5000, 8);
  ReductionOptions opt;
  opt.keepFraction = 0.1;
  opt.progress = [](const std::string& stage, double f) {
    return !(stage == "reduction" && f > 0);
  };
  EXPECT_THROW(reducePointCloud(c, opt), Cancelled);
}

// Linsen (2001), Figure 7: reducing to 42 % by M_d alone loses fine detail that the full M keeps.
// Measured as the distance from the original vertices to the fans of the reduced cloud.
TEST(Reduction, Figure7FullInformationBeatsDistancesAloneOnTheBunny) {
  PF_REQUIRE_DATA(path, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  const PointCloud bunny = readPointCloud(path);
  ReductionOptions opt;
  opt.keepFraction = 0.42;
  opt.recordDetails = false;
  opt.weights = InformationWeights{1, 0, 0, 0, 0};
  const auto byDistance = reducePointCloud(bunny, opt);
  opt.weights = InformationWeights{};
  const auto byInformation = reducePointCloud(bunny, opt);
  const auto dd = distanceToFans(bunny.positions, byDistance.cloud);
  const auto di = distanceToFans(bunny.positions, byInformation.cloud);
  RecordProperty("mean_d_only", std::to_string(dd.mean));
  RecordProperty("mean_full", std::to_string(di.mean));
  std::cout << "bunny 42 %: M_d only mean " << dd.mean << " p95 " << dd.p95 << "; full M mean "
            << di.mean << " p95 " << di.p95 << "\n";
  // The full M must win by a clear margin, not by rounding.
  constexpr double kMargin = 0.05;
  EXPECT_LT(di.mean, (1 - kMargin) * dd.mean);
  EXPECT_LT(di.p95, (1 - kMargin) * dd.p95);
}

}  // namespace
}  // namespace pf::pointcloud
