// Tests of pointcloud/neighbourhood.h: the angle criterion of Linsen (2001), Section 3.

#include "pointcloud/neighbourhood.h"

#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/normals.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <string>

namespace pf::pointcloud {
namespace {

// Angles of exact grid directions come out of atan2 within a few ulps of pi/2.
constexpr double kAngleSlack = 1e-9;

// Gaps of ring `i` measured in the xy plane, counter-clockwise in ring order when `sign` is +1.
std::vector<double> xyGaps(const std::vector<Eigen::Vector3d>& p, const Neighbourhoods& nb,
                           std::size_t i, double sign) {
  std::vector<double> gaps;
  const auto ring = nb.ring(i);
  for (std::size_t j = 0; j < ring.size(); ++j) {
    const Eigen::Vector3d a = p[ring[j]] - p[i], b = p[ring[(j + 1) % ring.size()]] - p[i];
    double g = std::atan2(sign * (a.x() * b.y() - a.y() * b.x()), a.x() * b.x() + a.y() * b.y());
    if (g < 0) g += 2 * M_PI;
    gaps.push_back(g);
  }
  return gaps;
}

TEST(Neighbourhoods, PlanarGridInteriorRingsCloseForK4To8) {
  const int nx = 12, ny = 11;
  const auto p = test::planeGrid(nx, ny).positions;
  for (int k = 4; k <= 8; ++k) {
    NeighbourhoodOptions o;
    o.k = k;
    const Neighbourhoods nb = computeNeighbourhoods(p, o);
    ASSERT_EQ(nb.size(), p.size());
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const std::size_t i = std::size_t(y * nx + x);
        const Eigen::Vector3f n = nb.planeNormals[i];
        // The fitted plane of exactly planar points is the plane itself.
        EXPECT_EQ(n.x(), 0.0f) << "k " << k << " point " << i;
        EXPECT_EQ(n.y(), 0.0f);
        EXPECT_EQ(std::abs(n.z()), 1.0f);
        const bool border = x == 0 || y == 0 || x == nx - 1 || y == ny - 1;
        EXPECT_EQ(nb.isBoundary(i), border) << "k " << k << " point " << i;
        if (border) continue;
        EXPECT_EQ(nb.ring(i).size(), std::size_t(k));
        const auto gaps = xyGaps(p, nb, i, n.z());
        double total = 0;
        for (double g : gaps) {
          EXPECT_LE(g, M_PI / 2 + kAngleSlack) << "k " << k << " point " << i;
          EXPECT_GT(g, 0.0) << "counter-clockwise about the plane normal";
          total += g;
        }
        EXPECT_NEAR(total, 2 * M_PI, 1e-9) << "one turn: the ring is sorted";
      }
  }
}

// Figure 1(a) of the paper: the k nearest neighbours all lie on one side of p.
std::vector<Eigen::Vector3d> figure1Case() {
  std::vector<Eigen::Vector3d> p{Eigen::Vector3d::Zero()};
  for (int j = 0; j < 6; ++j) {  // near, within +-50 degrees of the x axis
    const double a = (-50.0 + 20.0 * j) * M_PI / 180.0;
    const double r = 1.0 + 0.02 * j;
    p.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
  }
  for (double deg : {110.0, 180.0, 250.0}) {  // farther, on the other side
    const double a = deg * M_PI / 180.0;
    p.emplace_back(2.0 * std::cos(a), 2.0 * std::sin(a), 0.0);
  }
  return p;
}

TEST(Neighbourhoods, Figure1CaseIsRepaired) {
  const auto p = figure1Case();
  NeighbourhoodOptions o;
  o.k = 6;
  o.candidates = 9;
  // Without the criterion the ring would be points 1..6, all with x > 0: a gap of 260 degrees.
  const Neighbourhoods nb = computeNeighbourhoods(p, o);
  EXPECT_FALSE(nb.isBoundary(0));
  EXPECT_EQ(nb.ring(0).size(), 6u);
  bool behind = false;
  for (std::uint32_t q : nb.ring(0)) behind = behind || p[q].x() < 0;
  EXPECT_TRUE(behind);
  for (double g : xyGaps(p, nb, 0, nb.planeNormals[0].z())) EXPECT_LE(g, M_PI / 2 + kAngleSlack);
}

TEST(Neighbourhoods, SelectionRuleIsPinned) {
  // Candidates (angle in degrees, distance): A 0 1.0, B 20 1.1, C 40 1.2, D 60 1.3, E 150 2.0,
  // F 240 2.1, G 300 2.2; k = 4. The 4 nearest A-D leave a 300 degree gap; E, F, G fill it
  // (each lies in a gap above 90 degrees when its turn comes). Thinning: removing B or C merges
  // to 40 degrees, a tie, so the farther C goes; then B (merged gap 60); every further removal
  // would open a gap above 90 degrees, so the ring stays at five: F, G, A, D, E.
  const double deg[] = {0, 20, 40, 60, 150, 240, 300};
  const double dist[] = {1.0, 1.1, 1.2, 1.3, 2.0, 2.1, 2.2};
  std::vector<Eigen::Vector3d> p{Eigen::Vector3d::Zero()};
  for (int j = 0; j < 7; ++j)
    p.emplace_back(dist[j] * std::cos(deg[j] * M_PI / 180), dist[j] * std::sin(deg[j] * M_PI / 180),
                   0.0);
  NeighbourhoodOptions o;
  o.k = 4;
  const Neighbourhoods nb = computeNeighbourhoods(p, o);
  ASSERT_FALSE(nb.isBoundary(0));
  std::vector<std::uint32_t> ring(nb.ring(0).begin(), nb.ring(0).end());
  std::vector<std::uint32_t> expected{6, 7, 1, 4, 5};  // F G A D E, counter-clockwise about +z
  if (nb.planeNormals[0].z() < 0) std::reverse(expected.begin(), expected.end());
  ASSERT_EQ(ring.size(), expected.size());
  const auto start = std::find(ring.begin(), ring.end(), expected[0]);
  ASSERT_NE(start, ring.end());
  std::rotate(ring.begin(), start, ring.end());
  EXPECT_EQ(ring, expected);
}

TEST(Neighbourhoods, BoundaryRingHasItsGapLastToFirst) {
  // p on the straight edge of a half disc: its neighbours span only the upper half plane.
  std::vector<Eigen::Vector3d> p{Eigen::Vector3d::Zero()};
  for (int j = 0; j <= 8; ++j) {
    const double a = M_PI * j / 8.0;
    p.emplace_back(std::cos(a), std::sin(a), 0.0);
  }
  NeighbourhoodOptions o;
  o.k = 5;
  const Neighbourhoods nb = computeNeighbourhoods(p, o);
  ASSERT_TRUE(nb.isBoundary(0));
  const auto gaps = xyGaps(p, nb, 0, nb.planeNormals[0].z());
  ASSERT_GE(gaps.size(), 2u);
  EXPECT_EQ(std::max_element(gaps.begin(), gaps.end()) - gaps.begin(),
            std::ptrdiff_t(gaps.size() - 1));
  EXPECT_GT(gaps.back(), M_PI / 2);
}

TEST(Neighbourhoods, CollinearPointsAreBoundaryWithFiniteNormals) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 20; ++i) p.emplace_back(0.5 * i, 0.25 * i, -0.1 * i);
  const Neighbourhoods nb = computeNeighbourhoods(p);
  const Eigen::Vector3d dir = (p[1] - p[0]).normalized();
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_TRUE(nb.isBoundary(i));
    EXPECT_TRUE(nb.planeNormals[i].allFinite());
    EXPECT_NEAR(nb.planeNormals[i].norm(), 1.0f, 1e-6f);
    EXPECT_NEAR(nb.planeNormals[i].cast<double>().dot(dir), 0.0, 1e-6)
        << "the normal is perpendicular to the line";
  }
}

TEST(Neighbourhoods, AllPointsEqualGiveEmptyBoundaryRings) {
  const std::vector<Eigen::Vector3d> p(10, Eigen::Vector3d(3, 3, 3));
  const Neighbourhoods nb = computeNeighbourhoods(p);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_TRUE(nb.ring(i).empty());
    EXPECT_TRUE(nb.isBoundary(i));
    EXPECT_TRUE(nb.planeNormals[i].allFinite());
  }
}

TEST(Neighbourhoods, DuplicatedPointsAreNotRingMembersOfTheirTwins) {
  const auto grid = test::planeGrid(10, 10).positions;
  std::vector<Eigen::Vector3d> p;
  for (const auto& x : grid) p.push_back(x), p.push_back(x);
  NeighbourhoodOptions o;
  o.k = 6;
  const Neighbourhoods nb = computeNeighbourhoods(p, o);
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::uint32_t q : nb.ring(i)) EXPECT_GT((p[q] - p[i]).norm(), 0.0);
    const std::size_t g = i / 2, x = g % 10, y = g / 10;
    const bool border = x == 0 || y == 0 || x == 9 || y == 9;
    EXPECT_EQ(nb.isBoundary(i), border) << i;
  }
}

TEST(Neighbourhoods, EmptyOnePointAndFewerThanKPoints) {
  EXPECT_EQ(computeNeighbourhoods({}).size(), 0u);
  const Neighbourhoods one = computeNeighbourhoods({Eigen::Vector3d(1, 2, 3)});
  ASSERT_EQ(one.size(), 1u);
  EXPECT_TRUE(one.ring(0).empty());
  EXPECT_TRUE(one.isBoundary(0));
  // Four points of a square, k = 8: every point takes the other three.
  const std::vector<Eigen::Vector3d> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const Neighbourhoods few = computeNeighbourhoods(square);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(few.ring(i).size(), 3u);
    EXPECT_TRUE(few.isBoundary(i)) << "a corner's neighbours span 90 degrees, the gap is 270";
  }
}

TEST(Neighbourhoods, BadInputIsRefused) {
  const auto p = test::planeGrid(5, 5).positions;
  NeighbourhoodOptions o;
  o.k = 2;
  EXPECT_THROW(computeNeighbourhoods(p, o), InputError);
  o = {};
  o.candidates = o.k;
  EXPECT_THROW(computeNeighbourhoods(p, o), InputError);
  o = {};
  o.maxAngle = M_PI;
  EXPECT_THROW(computeNeighbourhoods(p, o), InputError);
  o.maxAngle = 0;
  EXPECT_THROW(computeNeighbourhoods(p, o), InputError);
  auto bad = p;
  bad[7].x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(computeNeighbourhoods(bad), InputError);
}

// The message validate() throws for `o`, or "" when it accepts them.
std::string refusal(const NeighbourhoodOptions& o) {
  try {
    validate(o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Neighbourhoods, ValidateNamesTheOptionAndItsRangeAtTheLimits) {
  NeighbourhoodOptions o;
  EXPECT_EQ(refusal(o), "") << "the defaults are valid";
  o.k = kMinNeighbours - 1;
  EXPECT_EQ(refusal(o), "k = 2: must be 3 to 255");
  o.k = kMinNeighbours;
  EXPECT_EQ(refusal(o), "");
  o.k = kMaxNeighbours;
  EXPECT_EQ(refusal(o), "");
  o.k = 300;  // accepted by the Python module before the limits moved into the core
  EXPECT_EQ(refusal(o), "k = 300: must be 3 to 255");

  o = {};
  o.candidates = o.k;
  EXPECT_EQ(refusal(o), "candidates = 8: must exceed k = 8 and be at most 1024 (or 0 for 3k)");
  o.candidates = -1;
  EXPECT_EQ(refusal(o), "candidates = -1: must exceed k = 8 and be at most 1024 (or 0 for 3k)");
  o.candidates = o.k + 1;
  EXPECT_EQ(refusal(o), "");
  o.candidates = kMaxCandidates;
  EXPECT_EQ(refusal(o), "");
  o.candidates = kMaxCandidates + 1;
  EXPECT_EQ(refusal(o), "candidates = 1025: must exceed k = 8 and be at most 1024 (or 0 for 3k)");

  o = {};
  o.maxAngle = M_PI;  // shown in degrees, the unit of --max-angle-deg and max_angle_deg
  EXPECT_EQ(refusal(o), "max angle = 180 degrees: must lie strictly between 0 and 180");
  o.maxAngle = 0.0;
  EXPECT_EQ(refusal(o), "max angle = 0 degrees: must lie strictly between 0 and 180");
  o.maxAngle = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refusal(o), "max angle = nan degrees: must lie strictly between 0 and 180");
  o.maxAngle = 200.0 * M_PI / 180.0;
  EXPECT_EQ(refusal(o), "max angle = 200 degrees: must lie strictly between 0 and 180");
  o.maxAngle = std::nextafter(M_PI, 0.0);
  EXPECT_EQ(refusal(o), "");
}

// The neighbourhoods' own entry points, and normals' and fans', which check before any work.
TEST(Neighbourhoods, EveryEntryPointRefusesWhatValidateRefuses) {
  const auto p = test::planeGrid(5, 5).positions;
  NeighbourhoodOptions o;
  o.k = 300;
  const KnnIndex index(p);
  PointCloud cloud;
  cloud.positions = p;
  cloud.positions[3].x() = std::numeric_limits<double>::quiet_NaN();  // the options come first
  NormalOptions normals;
  normals.neighbourhood = o;
  FanOptions fans;
  fans.normals = normals;
  for (int entry = 0; entry < 6; ++entry) {
    try {
      if (entry == 0) computeNeighbourhoods(p, o);
      if (entry == 1) computeNeighbourhoods(index, p, o);
      if (entry == 2) computeNeighbourhoodsBySlot(index, p, o);
      if (entry == 3) computeOrientedNormals(cloud, normals);
      if (entry == 4) computeOrientedNormalsInGivenOrder(cloud, normals);
      if (entry == 5) computeFans(cloud, fans);
      ADD_FAILURE() << "entry point " << entry << " accepted k = 300";
    } catch (const InputError& e) {
      EXPECT_STREQ(e.what(), "k = 300: must be 3 to 255") << "entry point " << entry;
    }
  }
}

TEST(Neighbourhoods, SurveyCoordinatesGiveTheSameResult) {
  const auto s = test::sphere(3000, 0.05, Eigen::Vector3d::Zero(), 3).positions;
  auto far = s;
  for (auto& x : far) x += Eigen::Vector3d(1e6, 1e6, 1e6);
  const Neighbourhoods a = computeNeighbourhoods(s), b = computeNeighbourhoods(far);
  // Translation by 1e6 rounds each coordinate by up to 1.2e-10, 5e-7 of the spacing: a
  // ring can change only where candidates nearly tie. Normals are compared to what that
  // rounding moves a plane fit over ~24 points spaced 2e-3 apart.
  constexpr double kNormalTolerance = 1e-5;
  constexpr double kSameRingShare = 0.999;
  std::size_t same = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto ra = a.ring(i), rb = b.ring(i);
    same += std::equal(ra.begin(), ra.end(), rb.begin(), rb.end()) &&
            a.isBoundary(i) == b.isBoundary(i);
    EXPECT_NEAR(std::abs(a.planeNormals[i].dot(b.planeNormals[i])), 1.0, kNormalTolerance);
  }
  EXPECT_GE(double(same) / double(s.size()), kSameRingShare);
}

TEST(Neighbourhoods, ResultDoesNotDependOnThreads) {
  const auto s = test::torus(6000, 1.0, 0.3, 2).positions;
  NeighbourhoodOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const Neighbourhoods a = computeNeighbourhoods(s, one), b = computeNeighbourhoods(s, two);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.boundary, b.boundary);
}

// computeNeighbourhoodsBySlot is computeNeighbourhoods renamed to the index's Morton order,
// also where kNN distances tie everywhere (a grid: ties still go by the caller's indices).
TEST(Neighbourhoods, BySlotIsTheSameRingsRenamed) {
  for (const auto& p :
       {test::planeGrid(40, 30).positions, test::torus(5000, 1.0, 0.3, 3).positions}) {
    for (int k : {6, 8}) {
      NeighbourhoodOptions options;
      options.k = k;
      const KnnIndex index(p);
      const Neighbourhoods byIndex = computeNeighbourhoods(index, p, options);
      const Neighbourhoods bySlot = computeNeighbourhoodsBySlot(index, p, options);
      const auto& order = index.order();
      ASSERT_EQ(bySlot.size(), p.size());
      ASSERT_EQ(bySlot.indices.size(), byIndex.indices.size());
      std::size_t differ = 0;
      for (std::size_t s = 0; s < p.size(); ++s) {
        const std::uint32_t i = order[s];
        const auto a = byIndex.ring(i), b = bySlot.ring(s);
        bool same = a.size() == b.size() && byIndex.boundary[i] == bySlot.boundary[s] &&
                    byIndex.planeNormals[i] == bySlot.planeNormals[s];
        for (std::size_t x = 0; same && x < a.size(); ++x) same = a[x] == order[b[x]];
        differ += same ? 0 : 1;
      }
      EXPECT_EQ(differ, 0u) << "k = " << k << ", " << p.size() << " points";
    }
  }
}

// Every neighbour's slot names it in the index's order.
TEST(Neighbourhoods, NeighbourSlotsNameTheirPoints) {
  const auto p = test::torus(3000, 1.0, 0.3, 4).positions;
  const KnnIndex index(p);
  KnnScratch scratch;
  std::vector<Neighbour> row;
  for (std::uint32_t i = 0; i < p.size(); i += 7) {
    index.nearestOfPoint(i, 12, row, scratch);
    for (const Neighbour& nb : row) EXPECT_EQ(index.order()[nb.slot], nb.index);
  }
  const KnnSweep sweep(index, 12);
  std::vector<Neighbour> rows;
  sweep.nearestOfSlots(0, p.size(), rows, scratch);
  for (const Neighbour& nb : rows) EXPECT_EQ(index.order()[nb.slot], nb.index);
}

}  // namespace
}  // namespace pf::pointcloud
