// Tests of pointcloud/fan_selection.h: of the fan triangles (Linsen 2001, Section 3), a subset
// near a triangulation, against the definition computed plainly and on CGAL's and Stanford's
// data.

#include "pointcloud/fan_selection.h"

#include "pointcloud/fans.h"
#include "pointcloud/io.h"
#include "pointcloud/normals.h"

#include "tests/support/fan_support.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <iostream>
#include <random>
#include <set>
#include <string>
#include <tuple>

namespace pf::pointcloud {
namespace {

using Key = test::TriangleKey;
using test::Fans;
using test::fansOf;
using test::sortedKey;
using test::upNormals;
using test::usedPoints;

// A rhombus whose short diagonal b-d is the Delaunay one: the four fan triangles of both
// diagonals; the pair over the short one is kept, the other pair overlaps it at every corner.
TEST(FanSelection, OfAQuadWithBothDiagonalsTheDelaunayPairIsKept) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, -0.3, 0}, {2, 0, 0}, {1, 0.3, 0}};
  const std::vector<Triangle> all{{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {1, 2, 3}};
  const FanSelection s = selectFanTriangles(x, upNormals(4), all);
  const std::vector<Triangle> delaunay{{0, 1, 3}, {1, 2, 3}};
  EXPECT_EQ(s.triangles, delaunay);
  EXPECT_EQ(s.greedy, 2u);
  EXPECT_EQ(s.filled, 0u) << "the pair covers every corner's star: no gap";
  EXPECT_EQ(s.dropped, 2u);
  const std::vector<Eigen::Vector3d> y{{0, 0, 0}, {0.3, -1, 0}, {0.6, 0, 0}, {0.3, 1, 0}};
  const std::vector<Triangle> shortAc{{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(selectFanTriangles(y, upNormals(4), all).triangles, shortAc);
}

// Two triangles over the edge 0-1 on the same side, each sticking out of the other: they
// overlap at corners 0 and 1, so the first pass keeps only the better one; the other alone
// covers an arc of a corner's star (between the rays to 2 and to 3), and the second pass puts
// it back.
TEST(FanSelection, AGapAtACornerIsClosedByTheTriangleOverIt) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {0.2, 1, 0}, {0.8, 1, 0}};
  const std::vector<Triangle> t{{0, 1, 2}, {0, 1, 3}};
  const FanSelection s = selectFanTriangles(x, upNormals(4), t);
  EXPECT_EQ(s.greedy, 1u);
  EXPECT_EQ(s.filled, 1u);
  EXPECT_EQ(s.triangles, t);
  EXPECT_EQ(s.passes, 2u);
}

// A triangle facing away from all of its corners' normals is a fold: dropped, and counted.
TEST(FanSelection, TrianglesFacingNoCornerAreDropped) {
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const FanSelection s = selectFanTriangles(x, upNormals(3), {{0, 2, 1}});  // clockwise
  EXPECT_TRUE(s.triangles.empty());
  EXPECT_EQ(s.folded, 1u);
  EXPECT_EQ(s.dropped, 1u);
  const FanSelection up = selectFanTriangles(x, upNormals(3), {{0, 1, 2}});
  EXPECT_EQ(up.triangles.size(), 1u);
  EXPECT_EQ(up.folded, 0u);
}

TEST(FanSelection, DegenerateAndBadInputs) {
  EXPECT_TRUE(selectFanTriangles({}, {}, {}).triangles.empty());
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_TRUE(selectFanTriangles(x, upNormals(3), {}).triangles.empty());
  EXPECT_THROW(selectFanTriangles(x, upNormals(2), {{0, 1, 2}}), InputError);
  EXPECT_THROW(selectFanTriangles(x, upNormals(3), {{0, 1, 3}}), InputError);
}

// The definition in fan_selection.h computed plainly: one triangle after the other in the order
// "better", every corner's sector, circumcircle count and points above from scratch, passes
// until no gap.
namespace plain {

constexpr double kFacing = 0.5;
constexpr double kMargin = 1.0 - 0.99 * 0.99;
constexpr double kAboveSine = 0.05;
constexpr int kOverlap = 1, kGap = 16;
constexpr std::size_t kMaxPasses = 64;

double cross(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

double pseudoAngle(const Eigen::Vector2d& p) {
  const double s = std::abs(p.x()) + std::abs(p.y());
  if (s == 0) return 0;
  const double c = p.x() / s;
  return p.y() >= 0 ? 1 - c : 3 + c;
}

struct Sector {
  bool faces = false;
  int from = 0, length = 0;  // units, 16384 to a quarter turn
};

bool overlap(const Sector& s, const Sector& t) {
  auto within = [](int a, int b) { return (a - b + 65536) % 65536; };
  return within(t.from, s.from) + kOverlap < s.length ||
         within(s.from, t.from) + kOverlap < t.length;
}

// The widest part of sector t that none of `kept` covers.
int widestGap(const Sector& t, const std::vector<Sector>& kept) {
  std::vector<std::pair<int, int>> pieces;  // [start, end) within [0, t.length)
  for (const Sector& k : kept) {
    const int o = (k.from - t.from + 65536) % 65536;
    pieces.push_back({o, std::min(t.length, o + k.length)});
    if (o + k.length > 65536) pieces.push_back({0, std::min(t.length, o + k.length - 65536)});
  }
  std::sort(pieces.begin(), pieces.end());
  int reach = 0, widest = 0;
  for (const auto& [start, end] : pieces) {
    if (start >= t.length) break;
    widest = std::max(widest, start - reach);
    reach = std::max(reach, end);
  }
  return std::max(widest, t.length - reach);
}

std::vector<Triangle> select(const std::vector<Eigen::Vector3d>& x,
                             const std::vector<Eigen::Vector3f>& normals,
                             const std::vector<Triangle>& triangles) {
  const std::size_t n = x.size(), count = triangles.size();
  std::vector<std::vector<std::pair<std::uint32_t, int>>> at(n);  // (triangle, corner)
  for (std::uint32_t t = 0; t < count; ++t)
    for (int j = 0; j < 3; ++j) at[triangles[t][j]].push_back({t, j});
  std::vector<std::array<Sector, 3>> sectors(count);
  std::vector<std::uint32_t> circles(count, 0);
  for (std::uint32_t a = 0; a < n; ++a) {
    const Eigen::Vector3d nn = normals[a].cast<double>().normalized();
    const Eigen::Vector3d e1 =
        (std::abs(nn.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
            .cross(nn)
            .normalized();
    const Eigen::Vector3d e2 = nn.cross(e1);
    auto project = [&](std::uint32_t q) {
      const Eigen::Vector3d d = x[q] - x[a];
      return Eigen::Vector2d(d.dot(e1), d.dot(e2));
    };
    std::set<std::uint32_t> starPoints;
    for (const auto& [t, j] : at[a])
      for (int k = 1; k < 3; ++k) starPoints.insert(triangles[t][(j + k) % 3]);
    for (const auto& [t, j] : at[a]) {
      const std::uint32_t q1 = triangles[t][(j + 1) % 3], q2 = triangles[t][(j + 2) % 3];
      const Eigen::Vector2d p1 = project(q1), p2 = project(q2);
      if (cross(p1, p2) > 0) {
        const double d = 2 * cross(p1, p2);
        const double s1 = p1.squaredNorm(), s2 = p2.squaredNorm();
        const Eigen::Vector2d centre((p2.y() * s1 - p1.y() * s2) / d,
                                     (p1.x() * s2 - p2.x() * s1) / d);
        const double limit = centre.squaredNorm() * (1 - kMargin);
        auto inside = [&](const Eigen::Vector2d& q) {
          const double dx = q.x() - centre.x(), dy = q.y() - centre.y();
          return dx * dx + dy * dy < limit;
        };
        std::uint32_t c = 0;
        for (std::uint32_t q : starPoints) c += inside(project(q));
        const std::uint32_t own = inside(p1) + inside(p2);
        circles[t] += std::min<std::uint32_t>(c > own ? c - own : 0, 63);
      }
      const Eigen::Vector3d d1 = x[q1] - x[a], d2 = x[q2] - x[a];
      const Eigen::Vector3d facing = d1.cross(d2);
      std::uint32_t up = 0;  // star points above the plane, the corner's own two included
      for (std::uint32_t q : starPoints) {
        const Eigen::Vector3d d = x[q] - x[a];
        up += d.dot(facing) > kAboveSine * facing.norm() * d.norm();
      }
      circles[t] += std::min<std::uint32_t>(up, 63);
      const double along = facing.dot(nn);
      if (cross(p1, p2) > 0 && along > 0 &&
          along * along > kFacing * kFacing * facing.squaredNorm()) {
        auto units = [](double angle) { return int(std::lround(angle * 16384)) & 0xffff; };
        const int from = units(pseudoAngle(p1)), to = units(pseudoAngle(p2));
        if (from != to) sectors[t][j] = {true, from, (to - from + 65536) % 65536};
      }
    }
  }
  // The order: circumcircle counts, the longest edge's float, that edge, the index.
  std::vector<std::tuple<std::uint32_t, std::uint32_t, std::uint64_t, std::uint32_t>> order;
  for (std::uint32_t t = 0; t < count; ++t) {
    float best = -1;
    std::uint64_t bestKey = 0;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t lo = std::min(triangles[t][e], triangles[t][(e + 1) % 3]);
      const std::uint32_t hi = std::max(triangles[t][e], triangles[t][(e + 1) % 3]);
      const float l2 = float((x[hi] - x[lo]).squaredNorm());
      const std::uint64_t key = (std::uint64_t(lo) << 32) | hi;
      if (l2 > best || (l2 == best && key < bestKey)) best = l2, bestKey = key;
    }
    std::uint32_t bits;
    std::memcpy(&bits, &best, sizeof bits);
    order.push_back({circles[t], bits, bestKey, t});
  }
  std::sort(order.begin(), order.end());
  std::vector<char> kept(count, 0);
  auto keptSectorsAt = [&](std::uint32_t a, const std::vector<char>& set) {
    std::vector<Sector> s;
    for (const auto& [u, k] : at[a])
      if (set[u] && sectors[u][k].faces) s.push_back(sectors[u][k]);
    return s;
  };
  // One greedy pass over `candidates`: kept unless overlapping one kept in this pass.
  auto pass = [&](const std::vector<char>& candidates) {
    std::vector<char> now(count, 0);
    for (const auto& entry : order) {
      const std::uint32_t t = std::get<3>(entry);
      if (!candidates[t]) continue;
      bool free = true;
      for (int j = 0; j < 3 && free; ++j) {
        if (!sectors[t][j].faces) continue;
        for (const Sector& s : keptSectorsAt(triangles[t][j], now))
          if (overlap(sectors[t][j], s)) free = false;
      }
      if (free) now[t] = 1;
    }
    for (std::uint32_t t = 0; t < count; ++t) kept[t] |= now[t];
  };
  std::vector<char> first(count, 0);
  for (std::uint32_t t = 0; t < count; ++t)
    first[t] = sectors[t][0].faces || sectors[t][1].faces || sectors[t][2].faces;
  pass(first);
  for (std::size_t passes = 1;; ++passes) {
    std::vector<char> candidates(count, 0);
    bool any = false;
    for (std::uint32_t t = 0; t < count; ++t) {
      if (kept[t]) continue;
      for (int j = 0; j < 3; ++j)
        if (sectors[t][j].faces &&
            widestGap(sectors[t][j], keptSectorsAt(triangles[t][j], kept)) > kGap)
          candidates[t] = 1, any = true;
    }
    if (!any) break;
    if (passes >= kMaxPasses) {
      for (std::uint32_t t = 0; t < count; ++t) kept[t] |= candidates[t];
      break;
    }
    pass(candidates);
  }
  std::vector<Triangle> out;
  for (std::uint32_t t = 0; t < count; ++t)
    if (kept[t]) out.push_back(triangles[t]);
  return out;
}

}  // namespace plain

TEST(FanSelection, EqualsThePlainDefinition) {
  std::vector<std::pair<std::string, PointCloud>> clouds{
      {"torus", test::torus(2500, 1.0, 0.4, 3)},
      {"sphere", test::sphere(2500, 1.0, Eigen::Vector3d::Zero(), 4)},
      {"fibonacci", test::fibonacciSphere(2000)}};
  PointCloud grid;  // concyclic quads everywhere: the ties of the order
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) grid.positions.push_back({0.1 * i, 0.1 * j, 0});
  clouds.push_back({"grid", grid});
  for (const char* name : {"prim.off", "cow.off", "mask_cone.off"})
    if (const auto path = test::defaultData(std::string("meshes/") + name))
      clouds.push_back({name, readMesh(*path).vertices});
  for (const auto& [name, cloud] : clouds) {
    const Fans f = fansOf(cloud);
    const FanSelection fast =
        selectFanTriangles(cloud.positions, f.normals.normals, f.all.triangles);
    const std::vector<Triangle> oracle =
        plain::select(cloud.positions, f.normals.normals, f.all.triangles);
    EXPECT_EQ(fast.triangles, oracle) << name;
    EXPECT_LT(fast.triangles.size(), f.all.triangles.size()) << name;
    EXPECT_EQ(fast.greedy + fast.filled, fast.triangles.size()) << name;
  }
}

TEST(FanSelection, ResultDoesNotDependOnThreads) {
  const PointCloud c = test::sphere(8000, 1.0, Eigen::Vector3d::Zero(), 4);
  const Fans f = fansOf(c);
  FanSelectionOptions one, two;
  one.threads = 1;
  two.threads = 2;
  EXPECT_EQ(selectFanTriangles(c.positions, f.normals.normals, f.all.triangles, one).triangles,
            selectFanTriangles(c.positions, f.normals.normals, f.all.triangles, two).triangles);
}

// On a plane (every normal +z), rasterised: the kept triangles cover what all fan triangles
// cover (up to slivers at the boundary), in far fewer layers. Not one layer: on a random sample
// the fans often lack the triangles a triangulation would need, the first pass leaves gaps
// (about 1.76 n triangles where a triangulation has 2 n) and the triangles that close them also
// overlap kept ones.
TEST(FanSelection, OnAPlaneTheKeptTrianglesCoverTheFansInFewerLayers) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> x;
  for (int i = 0; i < 3000; ++i) x.push_back({u(rng), u(rng), 0});
  PointCloud cloud;
  cloud.positions = x;
  const Fans f = fansOf(cloud);
  const FanSelection s = selectFanTriangles(x, upNormals(x.size()), f.all.triangles);
  constexpr int kRaster = 1000;  // pixels per side of the unit square
  std::vector<std::uint8_t> all(kRaster * kRaster, 0), kept(kRaster * kRaster, 0);
  auto raster = [&](const Triangle& t, std::vector<std::uint8_t>& into) {
    const Eigen::Vector3d &a = x[t[0]], &b = x[t[1]], &c = x[t[2]];
    const int x0 = std::max(0, int(std::min({a.x(), b.x(), c.x()}) * kRaster));
    const int x1 = std::min(kRaster - 1, int(std::max({a.x(), b.x(), c.x()}) * kRaster));
    const int y0 = std::max(0, int(std::min({a.y(), b.y(), c.y()}) * kRaster));
    const int y1 = std::min(kRaster - 1, int(std::max({a.y(), b.y(), c.y()}) * kRaster));
    auto side = [](const Eigen::Vector3d& p, const Eigen::Vector3d& q, double px, double py) {
      return (q.x() - p.x()) * (py - p.y()) - (q.y() - p.y()) * (px - p.x());
    };
    for (int i = x0; i <= x1; ++i)
      for (int j = y0; j <= y1; ++j) {
        const double px = (i + 0.5) / kRaster, py = (j + 0.5) / kRaster;
        const double s0 = side(a, b, px, py), s1 = side(b, c, px, py), s2 = side(c, a, px, py);
        if ((s0 > 0 && s1 > 0 && s2 > 0) || (s0 < 0 && s1 < 0 && s2 < 0))
          into[std::size_t(j) * kRaster + i] =
              std::uint8_t(std::min(255, into[std::size_t(j) * kRaster + i] + 1));
      }
  };
  for (const Triangle& t : f.all.triangles) raster(t, all);
  for (const Triangle& t : s.triangles) raster(t, kept);
  std::size_t covered = 0, lost = 0, twice = 0, twiceAll = 0, layers = 0, layersAll = 0;
  for (std::size_t p = 0; p < all.size(); ++p) {
    covered += all[p] > 0;
    lost += all[p] > 0 && kept[p] == 0;
    twice += kept[p] > 1;
    twiceAll += all[p] > 1;
    layers += kept[p];
    layersAll += all[p];
  }
  std::cout << "covered " << covered << " px, lost " << lost << ", twice " << twice << " (all fans "
            << twiceAll << "), layers " << double(layers) / double(covered) << " (all fans "
            << double(layersAll) / double(covered) << "); greedy " << s.greedy << ", filled "
            << s.filled << " of " << f.all.triangles.size() << "\n";
  // Measured: 0.08 % of the fans' area lost, 1.40 layers on average (the paper's fans 3.47).
  constexpr double kMaxLost = 0.005, kMaxLayers = 1.6;
  EXPECT_LT(double(lost) / double(covered), kMaxLost);
  EXPECT_LT(double(layers) / double(covered), kMaxLayers);
  EXPECT_LT(twice, twiceAll / 2);
  EXPECT_LE(double(s.greedy), 2.0 * double(x.size())) << "angles at a point sum to one turn";
}

// The bound: at most 3 n triangles after removing duplicates, on CGAL's demo meshes and
// the Stanford scans, with the rings (so the boundary points) and the normals of the paper's
// fans, and every point with a triangle keeping one.
constexpr double kMaxTrianglesPerPoint = 3.0;

void expectSelectionOf(const PointCloud& cloud, const std::string& name) {
  FanOptions paperOptions;
  paperOptions.triangles = FanTriangleSet::kAll;
  const FanResult paper = computeFans(cloud, paperOptions), near = computeFans(cloud);
  const double n = double(cloud.size());
  EXPECT_LE(double(near.mesh.faces.size()), kMaxTrianglesPerPoint * n) << name;
  std::cout << name << ": " << near.mesh.faces.size() / n << " n (the paper's fans "
            << paper.mesh.faces.size() / n << " n)\n";
  EXPECT_EQ(near.trianglesBeforeCover, paper.mesh.faces.size()) << name;
  EXPECT_EQ(near.boundaryPoints, paper.boundaryPoints) << name;
  EXPECT_EQ(near.mesh.vertices.normals, paper.mesh.vertices.normals) << name;
  EXPECT_EQ(near.selectionGreedy + near.selectionFilled, near.mesh.faces.size()) << name;
  const std::set<Triangle> all(paper.mesh.faces.begin(), paper.mesh.faces.end());
  for (const Triangle& t : near.mesh.faces) ASSERT_TRUE(all.count(t)) << name;
  // A point loses all its triangles only if each of them faces none of its corners.
  const std::set<std::uint32_t> used = usedPoints(near.mesh.faces);
  const std::size_t lostPoints = usedPoints(paper.mesh.faces).size() - used.size();
  EXPECT_LE(lostPoints, near.selectionFolded) << name;
}

TEST(FanSelection, AtMostThreeTrianglesPerPointOnCgalMeshes) {
  // Evenly sampled ones, and the uneven ones on which the cover keeps more than 3 n.
  for (const char* name : {"bunny00.off", "larger_sphere.off", "fandisk.off", "armadillo.off",
                           "refined_elephant.off", "mushroom.off", "elephant.off", "cow.off",
                           "ChineseDragon-10kv.off", "cheese.off", "anchor.off", "turbine.off"}) {
    const auto path = test::defaultData(std::string("meshes/") + name);
    if (!path) {
      std::cout << "[ SKIPPED  ] " << name << " not in the default data\n";
      continue;
    }
    expectSelectionOf(readMesh(*path).vertices, name);
  }
}

TEST(FanSelection, AtMostThreeTrianglesPerPointOnStanfordScans) {
  PF_REQUIRE_DATA(bunny, test::sharedData("stanford-bunny/data/bun000.ply"));
  expectSelectionOf(readPointCloud(bunny), "bun000.ply");
  for (const char* scan : {"stanford-dragon-stand/dragonStandRight_0.ply",
                           "stanford-happy-stand/happyStandRight_0.ply"})
    if (const auto path = test::sharedData(scan)) expectSelectionOf(readPointCloud(*path), scan);
}

}  // namespace
}  // namespace pf::pointcloud
