// pointcloud/refinement.h: refinement without detail information (Section 5.3).

#include "pointcloud/refinement.h"

#include "pointcloud/local_ring.h"
#include "pointcloud/smoothing.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace pf::pointcloud {
namespace {

const ReductionRings kBothRings[] = {ReductionRings::Angle, ReductionRings::Nearest};

// The `count` nearest of `positions` to x other than `exclude`, nearest first, ties by index
// (distances left to right, as the kd-trees compute them).
std::vector<std::uint32_t> bruteNearest(const std::vector<Eigen::Vector3d>& positions,
                                        const Eigen::Vector3d& x, std::uint32_t exclude,
                                        std::size_t count) {
  std::vector<std::pair<double, std::uint32_t>> byDistance;
  for (std::uint32_t j = 0; j < positions.size(); ++j)
    if (j != exclude) byDistance.emplace_back(test::squaredLeftToRight(x, positions[j]), j);
  std::sort(byDistance.begin(), byDistance.end());
  std::vector<std::uint32_t> ids;
  for (std::size_t j = 0; j < std::min(count, byDistance.size()); ++j)
    ids.push_back(byDistance[j].second);
  return ids;
}

// The reference: before every insertion, every ring, normal and M recomputed from scratch
// (brute-force candidates: the 2k nearest for nearest rings, 3k for angle rings), then the
// step refinePointCloud documents: p of highest M among the points not retired, q, r, s, the
// normal move where the ring of s closes, the two coincidence checks.
PointCloud bruteForceRefinement(const PointCloud& cloud, const RefinementOptions& opt,
                                std::size_t* retiredCount) {
  PointCloud out = cloud;
  auto& pos = out.positions;
  const bool angle = opt.rings == ReductionRings::Angle;
  const std::size_t setSize = std::size_t(opt.k) * (angle ? 3 : 2);
  const std::size_t target = std::size_t(std::llround(opt.factor * double(cloud.size())));
  const bool colour = cloud.hasColors(), normals = cloud.hasNormals();
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  constexpr double kCoincident = 0.05;  // refinement.cpp's
  auto ringOf = [&](std::uint32_t centre, const std::vector<std::uint32_t>& candidates) {
    LocalRing r;
    if (angle)
      selectAngleRingInto(pos, centre, candidates.data(), candidates.size(), opt.k, opt.maxAngle,
                          r);
    else
      r = sortRing(pos, centre, candidates, opt.maxAngle, std::size_t(opt.k));
    return r;
  };
  std::vector<char> retired(cloud.size(), 0);
  *retiredCount = 0;
  while (pos.size() < target) {
    const std::size_t n = pos.size();
    std::vector<LocalRing> rings(n);
    for (std::uint32_t i = 0; i < n; ++i)
      rings[i] = ringOf(i, bruteNearest(pos, pos[i], i, setSize));
    std::vector<double> m(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      std::vector<Eigen::Vector3d> qs, ns;
      std::vector<Eigen::Vector3f> cs;
      for (std::uint32_t q : rings[i].ids) {
        qs.push_back(pos[q]);
        ns.push_back(rings[q].normal);
        if (colour) cs.push_back(out.colors[q]);
      }
      m[i] = informationTerms(pos[i], rings[i].normal, qs, ns, colour ? &out.colors[i] : nullptr,
                              colour ? &cs : nullptr)
                 .total(opt.weights);
    }
    std::uint32_t p = kNone;
    for (std::uint32_t i = 0; i < n; ++i)
      if (!retired[i] && (p == kNone || m[i] > m[p])) p = i;
    if (p == kNone) break;
    const std::vector<std::uint32_t>& ring = rings[p].ids;
    auto retire = [&] { retired[p] = 1, ++*retiredCount; };
    if (ring.size() < 2) {
      retire();
      continue;
    }
    std::size_t qi = 0;
    for (std::size_t j = 1; j < ring.size(); ++j)
      if (m[ring[j]] > m[ring[qi]] || (m[ring[j]] == m[ring[qi]] && ring[j] < ring[qi])) qi = j;
    const std::size_t size = ring.size();
    const bool closed = rings[p].closed;
    const bool hasPrev = closed || qi > 0, hasNext = closed || qi + 1 < size;
    const std::uint32_t prev = ring[(qi + size - 1) % size], next = ring[(qi + 1) % size];
    std::uint32_t r;
    if (hasPrev && hasNext)
      r = (m[prev] > m[next] || (m[prev] == m[next] && prev < next)) ? prev : next;
    else
      r = hasPrev ? prev : next;
    const std::uint32_t q = ring[qi];
    const double sum = m[p] + m[q] + m[r];
    const Eigen::Vector3d P = pos[p];
    Eigen::Vector3d s = sum > 0
                            ? Eigen::Vector3d(P + (m[q] * (pos[q] - P) + m[r] * (pos[r] - P)) / sum)
                            : Eigen::Vector3d(P + ((pos[q] - P) + (pos[r] - P)) / 3.0);
    double reach2 = 0;
    for (std::uint32_t x : ring) reach2 = std::max(reach2, (pos[x] - P).squaredNorm());
    const auto near = bruteNearest(pos, s, kNone, setSize);
    if ((pos[near[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2) {
      retire();
      continue;
    }
    pos.push_back(s);
    const LocalRing sr = ringOf(std::uint32_t(n), near);
    std::vector<Eigen::Vector3d> rp;
    for (std::uint32_t x : sr.ids) rp.push_back(pos[x]);
    const Eigen::Vector3d move = (linsenPoint(s, rp, sr.closed) - s).dot(sr.normal) * sr.normal;
    if (sr.closed && move.allFinite()) s += move;
    pos.pop_back();
    const auto nearest = bruteNearest(pos, s, kNone, 1);
    if ((pos[nearest[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2) {
      retire();
      continue;
    }
    pos.push_back(s);
    retired.push_back(0);
    if (colour) {
      const Eigen::Vector3f c =
          sum > 0 ? Eigen::Vector3f((float(m[p]) * out.colors[p] + float(m[q]) * out.colors[q] +
                                     float(m[r]) * out.colors[r]) /
                                    float(sum))
                  : Eigen::Vector3f((out.colors[p] + out.colors[q] + out.colors[r]) / 3.0f);
      out.colors.push_back(c.cwiseMax(0.0f).cwiseMin(1.0f));
    }
    if (normals) {
      Eigen::Vector3f normal =
          ringOf(std::uint32_t(n), bruteNearest(pos, s, std::uint32_t(n), setSize))
              .normal.cast<float>();
      if (normal.dot(out.normals[p]) < 0) normal = -normal;
      out.normals.push_back(normal);
    }
  }
  return out;
}

// The incremental updates (candidates of the points whose candidate ball holds s, rings, M of
// the points whose ring holds a changed one) give exactly the from-scratch result, for both
// ring kinds: on a bumpy patch with colours and normals, a duplicate and a far point whose
// candidates reach across the patch (the reverse of kNN is not local), on a grid (ties in
// distance and angle), and on a cloud so small that every point has all others as candidates
// at first.
TEST(Refinement, InsertionsEqualBruteForceRecomputation) {
  PointCloud bumpy = test::bumpySurface(90, 4);
  bumpy.positions.push_back(bumpy.positions[7]);  // a duplicate
  bumpy.positions.emplace_back(0.5, 0.5, 1.5);    // far above the patch
  bumpy.normals.assign(bumpy.size(), Eigen::Vector3f::UnitZ());
  for (std::size_t i = 0; i < bumpy.size(); ++i)
    bumpy.colors.emplace_back(float(i % 3 == 0), 0.5f, bumpy.positions[i].x() > 0.5 ? 1.0f : 0.0f);
  const PointCloud grid = test::planeGrid(9, 8, 0.1);
  const PointCloud few = test::bumpySurface(12, 2);
  for (ReductionRings rings : kBothRings)
    for (int k : {4, 8}) {
      SCOPED_TRACE(std::string(ringsName(rings)) + ", k = " + std::to_string(k));
      RefinementOptions opt;
      opt.rings = rings;
      opt.k = k;
      opt.factor = 2;
      for (const PointCloud* c : std::initializer_list<const PointCloud*>{&bumpy, &grid, &few}) {
        const auto fast = refinePointCloud(*c, opt);
        std::size_t retired = 0;
        const PointCloud brute = bruteForceRefinement(*c, opt, &retired);
        ASSERT_EQ(fast.cloud.size(), brute.size());
        EXPECT_EQ(fast.cloud.positions, brute.positions);
        EXPECT_EQ(fast.cloud.normals, brute.normals);
        EXPECT_EQ(fast.cloud.colors, brute.colors);
        EXPECT_EQ(fast.retired, retired);
        EXPECT_GT(fast.inserted, c->size() / 2);
      }
    }
}

// Linsen (2001), Figure 1, in refinement: p lies between a patch of spacing 0.5 one unit to its
// north and a coarser one (0.6) 1.3 to its south, so its k = 4 nearest all lie north (its
// nearest ring is one-sided). p, far from both, has the highest M (M_d alone: the sum of its
// squared ring distances) and takes the first insertion. With the nearest ring q and r are
// north and s lands between p and the north patch; the angle ring reaches the south patch,
// whose points (the coarser spacing: larger M) give q, and s lands in the gap to the south that
// the nearest ring cannot see.
TEST(Refinement, Figure1OneSidedNearestRingIsTwoSidedWithAngleRings) {
  PointCloud c;
  c.positions.emplace_back(0, 0, 0);  // p
  for (int row = 0; row < 3; ++row)
    for (int x = -9; x <= 9; x += 2) c.positions.emplace_back(0.25 * x, 1.0 + 0.5 * row, 0.0);
  for (int row = 0; row < 3; ++row)
    for (int x = -7; x <= 7; x += 2) c.positions.emplace_back(0.3 * x, -1.3 - 0.6 * row, 0.0);
  const auto nearest = bruteNearest(c.positions, c.positions[0], 0, 4);
  for (std::uint32_t q : nearest) ASSERT_GT(c.positions[q].y(), 0.0) << "one-sided by design";
  for (ReductionRings rings : kBothRings) {
    SCOPED_TRACE(ringsName(rings));
    RefinementOptions opt;
    opt.rings = rings;
    opt.k = 4;
    opt.weights = parseInformationWeights("d=1");
    opt.factor = double(c.size() + 1) / double(c.size());
    const auto r = refinePointCloud(c, opt);
    ASSERT_EQ(r.cloud.size(), c.size() + 1);
    const Eigen::Vector3d s = r.cloud.positions.back();
    // Inserted next to p, in the gap between the patches (1 and 1.3 from p), on the plane.
    constexpr double kNearP = 0.5;
    EXPECT_LT(s.norm(), kNearP) << s.transpose();
    EXPECT_EQ(s.z(), 0.0);
    if (rings == ReductionRings::Nearest)
      EXPECT_GT(s.y(), 0.0) << "toward the k nearest, all north";
    else
      EXPECT_LT(s.y(), 0.0) << "into the gap south of p";
  }
}

// Both kinds refine a sphere onto the sphere, and they differ; a kind's k is checked.
TEST(Refinement, BothRingKindsStayOnTheSphere) {
  const PointCloud c = test::fibonacciSphere(400, 1.0, Eigen::Vector3d::Zero(), true);
  PointCloud results[2];
  for (int kind = 0; kind < 2; ++kind) {
    RefinementOptions opt;
    opt.rings = kBothRings[kind];
    opt.factor = 4;
    const auto r = refinePointCloud(c, opt);
    ASSERT_EQ(r.cloud.size(), 1600u);
    // Spacing h ~ sqrt(4 pi / 400) = 0.18: a point in a chord triangle of that size lies at
    // most h^2 / (2 R) = 0.016 below the sphere before the normal move.
    constexpr double kChordDepth = 0.016;
    for (std::size_t i = 400; i < r.cloud.size(); ++i)
      EXPECT_LT(std::abs(r.cloud.positions[i].norm() - 1.0), kChordDepth) << i;
    EXPECT_GT(r.ringUpdates, r.inserted);
    EXPECT_GT(r.informationUpdates, r.inserted);
    results[kind] = r.cloud;
  }
  EXPECT_NE(results[0].positions, results[1].positions);
  RefinementOptions opt;
  opt.rings = ReductionRings::Angle;
  opt.k = 2;
  EXPECT_THROW(refinePointCloud(c, opt), InputError);
  opt.rings = ReductionRings::Nearest;
  EXPECT_NO_THROW(refinePointCloud(c, opt));
}

TEST(Refinement, TenfoldOnASphereStaysOnTheSphere) {
  const double radius = 1.0;
  const PointCloud c = test::fibonacciSphere(500, radius, Eigen::Vector3d::Zero(), true);
  RefinementOptions opt;
  opt.factor = 10;
  const auto r = refinePointCloud(c, opt);
  ASSERT_EQ(r.cloud.size(), 5000u);
  EXPECT_EQ(r.inserted, 4500u);
  // Original spacing h ~ sqrt(4 pi / 500) = 0.16: a point inside a chord triangle of that size
  // lies at most h^2 / (2 R) = 0.013 below the sphere before the normal move. The move brings
  // it closer; every point must be within that depth, and on average far closer.
  constexpr double kChordDepth = 0.013;
  constexpr double kMeanDepth = 0.004;
  double worst = 0, mean = 0;
  for (std::size_t i = 500; i < r.cloud.size(); ++i) {
    const double e = std::abs(r.cloud.positions[i].norm() - radius);
    worst = std::max(worst, e);
    mean += e;
  }
  mean /= 4500.0;
  EXPECT_LT(worst, kChordDepth * radius);
  EXPECT_LT(mean, kMeanDepth * radius);
  // Spread out, not piled up: no two points closer than 1/25 of the new spacing h / sqrt(10) ~
  // 0.05 (refinement refuses candidates within a tenth of a spacing of an existing point).
  constexpr double kMinSeparation = 0.002;
  for (std::size_t i = 500; i < r.cloud.size(); i += 37)
    for (std::size_t j = 0; j < r.cloud.size(); ++j)
      if (j != i) {
        EXPECT_GT((r.cloud.positions[i] - r.cloud.positions[j]).norm(), kMinSeparation);
      }
  // Inserted normals are the sphere's, outward.
  for (std::size_t i = 500; i < r.cloud.size(); ++i)
    EXPECT_GT(r.cloud.normals[i].cast<double>().dot(r.cloud.positions[i].normalized()), 0.95);
}

TEST(Refinement, InputPointsAndAttributesAreKept) {
  PointCloud c = test::sphere(300, 2.0, Eigen::Vector3d(1, 2, 3), 4, true);
  for (std::size_t i = 0; i < c.size(); ++i) c.colors.emplace_back(0.5f, float(i % 2), 0.0f);
  RefinementOptions opt;
  opt.factor = 1.5;
  const auto r = refinePointCloud(c, opt);
  ASSERT_EQ(r.cloud.size(), 450u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(r.cloud.positions[i], c.positions[i]);
    EXPECT_EQ(r.cloud.normals[i], c.normals[i]);
    EXPECT_EQ(r.cloud.colors[i], c.colors[i]);
  }
  EXPECT_TRUE(r.cloud.hasColors());
  EXPECT_TRUE(r.cloud.hasNormals());
  for (std::size_t i = c.size(); i < r.cloud.size(); ++i) {
    EXPECT_GE(r.cloud.colors[i].minCoeff(), 0.0f);
    EXPECT_LE(r.cloud.colors[i].maxCoeff(), 1.0f);
  }
}

TEST(Refinement, PlaneStaysPlanarAndFactorOneIsIdentity) {
  PointCloud grid = test::planeGrid(12, 12, 0.5);
  RefinementOptions opt;
  opt.factor = 3;
  const auto r = refinePointCloud(grid, opt);
  ASSERT_EQ(r.cloud.size(), 432u);
  constexpr double kPlanar = 1e-12;
  for (const auto& p : r.cloud.positions) {
    EXPECT_NEAR(p.z(), 0.0, kPlanar);
    EXPECT_GE(p.x(), -kPlanar);  // inserted inside the hull of the grid
    EXPECT_LE(p.x(), 5.5 + kPlanar);
  }
  opt.factor = 1;
  EXPECT_EQ(refinePointCloud(grid, opt).cloud.positions, grid.positions);
}

TEST(Refinement, DegenerateAndBadInput) {
  PointCloud two;
  two.positions = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(refinePointCloud(two), InputError);
  EXPECT_THROW(refinePointCloud(PointCloud{}), InputError);
  PointCloud grid = test::planeGrid(5, 5);
  RefinementOptions opt;
  opt.factor = 11;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  opt.factor = 0.5;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  opt = {};
  opt.k = 1;
  EXPECT_THROW(refinePointCloud(grid, opt), InputError);
  grid.positions[3].x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(refinePointCloud(grid), InputError);
  // Duplicates and collinear points: defined, finite, no crash.
  PointCloud dup = test::planeGrid(6, 6);
  for (int i = 0; i < 6; ++i) dup.positions.push_back(dup.positions[i]);
  opt = {};
  opt.factor = 2;
  const auto d = refinePointCloud(dup, opt);
  EXPECT_LE(d.cloud.size(), 84u);
  for (const auto& p : d.cloud.positions) EXPECT_TRUE(p.allFinite());
  PointCloud line;
  for (int i = 0; i < 20; ++i) line.positions.emplace_back(i, 2.0 * i, 0);
  const auto l = refinePointCloud(line, opt);
  for (const auto& p : l.cloud.positions) {
    EXPECT_TRUE(p.allFinite());
    EXPECT_NEAR(p.y(), 2 * p.x(), 1e-9);  // stays on the line
  }
}

}  // namespace
}  // namespace pf::pointcloud
