// Degenerate geometry through every core algorithm: the empty cloud, one and two points, all
// points equal, collinear, coplanar, duplicated points, k larger than n, and clouds at the
// 1e-9 and 1e9 scales (and far from the origin). Each algorithm must give a defined result
// (right counts, finite numbers, unit normals, indices in range) or refuse with
// std::invalid_argument (InputError) and a message; never crash, hang or return NaN.

#include "pointcloud/fans.h"
#include "pointcloud/hierarchy.h"
#include "pointcloud/information.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/normals.h"
#include "pointcloud/orientation.h"
#include "pointcloud/reduction.h"
#include "pointcloud/refinement.h"
#include "pointcloud/sampling.h"
#include "pointcloud/smoothing.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace pf::pointcloud {
namespace {

using Eigen::Vector3d;

/// A degenerate cloud and its name (for the trace of a failure).
struct Shape {
  std::string name;
  PointCloud cloud;
};

PointCloud fromPositions(std::vector<Vector3d> positions) {
  PointCloud c;
  c.positions = std::move(positions);
  return c;
}

PointCloud scaled(PointCloud c, double scale, const Vector3d& offset = Vector3d::Zero()) {
  for (auto& p : c.positions) p = p * scale + offset;
  return c;
}

/// Every shape the task names. `n` of the larger ones is above the default k = 8 so that the
/// algorithms that need k + 1 points run their full code path on them.
std::vector<Shape> shapes() {
  std::vector<Shape> s;
  s.push_back({"empty", PointCloud{}});
  s.push_back({"one point", fromPositions({Vector3d(1, 2, 3)})});
  s.push_back({"two points", fromPositions({Vector3d(0, 0, 0), Vector3d(1, 0, 0)})});
  s.push_back({"three points (k > n)",
               fromPositions({Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)})});
  s.push_back({"five points (k > n)", scaled(test::planeGrid(5, 1), 1.0)});
  s.push_back({"all equal", fromPositions(std::vector<Vector3d>(20, Vector3d(0.5, -1, 2)))});
  {
    std::vector<Vector3d> line;
    for (int i = 0; i < 20; ++i) line.push_back(Vector3d(i, 2.0 * i, -0.5 * i));
    s.push_back({"collinear", fromPositions(line)});
  }
  s.push_back({"coplanar grid", test::planeGrid(6, 6, 0.1)});
  {
    PointCloud twice = test::planeGrid(5, 5, 1.0);
    const auto copy = twice.positions;
    twice.positions.insert(twice.positions.end(), copy.begin(), copy.end());
    s.push_back({"duplicated points", twice});
  }
  {
    // Two clusters of exact duplicates: each point's nearest neighbours are all at distance 0.
    std::vector<Vector3d> p(10, Vector3d(0, 0, 0));
    p.insert(p.end(), 10, Vector3d(1, 1, 1));
    s.push_back({"two duplicate clusters", fromPositions(p)});
  }
  s.push_back({"sphere at 1e-9", scaled(test::fibonacciSphere(200), 1e-9)});
  s.push_back({"sphere at 1e9", scaled(test::fibonacciSphere(200), 1e9)});
  s.push_back({"sphere 1e9 from the origin",
               scaled(test::fibonacciSphere(200), 1.0, Vector3d(1e9, -1e9, 1e9))});
  s.push_back({"plane at 1e-9", scaled(test::planeGrid(8, 8), 1e-9)});
  s.push_back({"plane at 1e9", scaled(test::planeGrid(8, 8), 1e9)});
  return s;
}

bool allFinite(const std::vector<Vector3d>& v) {
  for (const auto& p : v)
    if (!p.allFinite()) return false;
  return true;
}

/// Normals are unit length to float precision: 1e-5 covers the float rounding of a
/// normalised double vector (about 1e-7) with room for the accumulation in a plane fit.
constexpr double kUnitTolerance = 1e-5;

void expectUnitNormals(const std::vector<Eigen::Vector3f>& normals) {
  for (std::size_t i = 0; i < normals.size(); ++i) {
    ASSERT_TRUE(normals[i].allFinite()) << "normal " << i;
    EXPECT_NEAR(normals[i].norm(), 1.0, kUnitTolerance) << "normal " << i;
  }
}

/// The longest edge a smoothing / refinement step may move a point, relative to the cloud's
/// extent: a point may not leave the cloud's bounding box grown by its own size (no blow-up).
void expectWithinGrownBox(const std::vector<Vector3d>& out, const std::vector<Vector3d>& in) {
  if (in.empty()) return;
  const BoundingBox box = boundingBox(in);
  const Vector3d grow = Vector3d::Constant((box.max - box.min).norm());
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].allFinite()) << "point " << i;
    EXPECT_TRUE((out[i].array() >= (box.min - grow).array()).all() &&
                (out[i].array() <= (box.max + grow).array()).all())
        << "point " << i << " left the cloud: " << out[i].transpose();
  }
}

/// Runs `work` on each shape: a result is checked by `check` inside `work`; a refusal must be
/// an std::invalid_argument with a message (any other exception fails the test). Returns the
/// names of the shapes refused, for the caller to compare with what the algorithm documents.
std::set<std::string> forEachShape(const std::function<void(const Shape&)>& work) {
  std::set<std::string> refused;
  for (const Shape& shape : shapes()) {
    SCOPED_TRACE(shape.name);
    try {
      work(shape);
    } catch (const std::invalid_argument& e) {
      EXPECT_GT(std::string(e.what()).size(), 0u);
      refused.insert(shape.name);
    }
  }
  return refused;
}

/// The shapes with fewer than `n` points.
std::set<std::string> shapesSmallerThan(std::size_t n) {
  std::set<std::string> names;
  for (const Shape& s : shapes())
    if (s.cloud.size() < n) names.insert(s.name);
  return names;
}

const std::set<std::string> kNone;

void expectRingsValid(const Neighbourhoods& nb, std::size_t n) {
  ASSERT_EQ(nb.size(), n);
  ASSERT_EQ(nb.boundary.size(), n);
  ASSERT_EQ(nb.planeNormals.size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t q : nb.ring(i)) {
      EXPECT_LT(q, n) << "ring of " << i;
      EXPECT_NE(q, i) << "a point is not its own neighbour";
    }
  }
  expectUnitNormals(nb.planeNormals);
}

TEST(Degenerate, KnnGraph) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    const KnnIndex index(s.cloud.positions);
    const KnnGraph g = index.allNearest(8);
    const std::size_t n = s.cloud.size();
    EXPECT_EQ(g.k, n == 0 ? 0 : std::min<int>(8, int(n) - 1));
    ASSERT_EQ(g.indices.size(), n * std::size_t(g.k));
    for (std::size_t j = 0; j < g.indices.size(); ++j) {
      EXPECT_LT(g.indices[j], n);
      EXPECT_NE(g.indices[j], j / std::size_t(g.k));
      EXPECT_TRUE(std::isfinite(g.squaredDistances[j]) && g.squaredDistances[j] >= 0);
    }
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, Neighbourhoods) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    const Neighbourhoods nb = computeNeighbourhoods(s.cloud.positions);
    expectRingsValid(nb, s.cloud.size());
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, NeighbourhoodsOfAllEqualPointsAreEmptyBoundaryRings) {
  // Documented: duplicates have no direction and are never ring members; a point without
  // usable candidates has an empty boundary ring and the plane normal +z.
  const Neighbourhoods nb = computeNeighbourhoods(std::vector<Vector3d>(12, Vector3d(3, 3, 3)));
  ASSERT_EQ(nb.size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_TRUE(nb.ring(i).empty());
    EXPECT_TRUE(nb.isBoundary(i));
    EXPECT_EQ(nb.planeNormals[i], Eigen::Vector3f::UnitZ());
  }
}

TEST(Degenerate, NormalsAndOrientation) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    const NormalResult r = computeOrientedNormals(s.cloud);
    ASSERT_EQ(r.normals.size(), s.cloud.size());
    expectUnitNormals(r.normals);
    expectRingsValid(r.neighbourhoods, s.cloud.size());
    if (!s.cloud.empty()) {
      EXPECT_GE(r.components, 1u);
    }
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
  const std::set<std::string> refusedUnoriented = forEachShape([](const Shape& s) {
    NormalOptions o;
    o.orientation = Orientation::None;
    const NormalResult r = computeOrientedNormals(s.cloud, o);
    ASSERT_EQ(r.normals.size(), s.cloud.size());
    expectUnitNormals(r.normals);
  });
  EXPECT_EQ(refusedUnoriented, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, NormalsOfAPlaneAtAnyScaleAreItsNormal) {
  // Analytic: the plane z = 0 at 1e-9 and 1e9 scale, and 1e9 from the origin, has normals
  // +-z. Tolerance: a float normal of an exact plane fit.
  for (double scale : {1e-9, 1.0, 1e9}) {
    for (const Vector3d& offset : {Vector3d(0, 0, 0), Vector3d(1e9, 1e9, 0)}) {
      SCOPED_TRACE(std::to_string(scale) + " offset " + std::to_string(offset.x()));
      const PointCloud plane = scaled(test::planeGrid(8, 8), scale, offset);
      const NormalResult r = computeOrientedNormals(plane);
      for (const auto& n : r.normals) EXPECT_NEAR(std::abs(n.z()), 1.0, kUnitTolerance);
    }
  }
}

TEST(Degenerate, ScannerOrientationWithoutScannersIsAnError) {
  NormalOptions o;
  o.orientation = Orientation::TowardsScanner;
  EXPECT_THROW(computeOrientedNormals(test::planeGrid(4, 4), o), std::invalid_argument);
}

TEST(Degenerate, Fans) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    const FanResult r = computeFans(s.cloud);
    const std::size_t n = s.cloud.size();
    ASSERT_EQ(r.mesh.vertices.size(), n);
    ASSERT_EQ(r.mesh.vertices.normals.size(), n);
    expectUnitNormals(r.mesh.vertices.normals);
    EXPECT_LE(r.mesh.faces.size(), r.trianglesBeforeDedup);
    EXPECT_LE(r.boundaryPoints, n);
    for (const Triangle& t : r.mesh.faces) {
      for (int k = 0; k < 3; ++k) EXPECT_LT(t[k], n);
      // No degenerate triangle: three distinct corners, not collinear (the documented
      // filter).
      EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
      const Vector3d& a = s.cloud.positions[t[0]];
      const Vector3d e1 = s.cloud.positions[t[1]] - a, e2 = s.cloud.positions[t[2]] - a;
      EXPECT_GT(e1.cross(e2).norm(), 0.0) << "a triangle without area";
    }
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, CollinearAndEqualPointsGiveNoTriangles) {
  // Points on a line span no area; equal points have no directions: no triangle either way.
  for (const Shape& s : shapes()) {
    if (s.name != "collinear" && s.name != "all equal") continue;
    SCOPED_TRACE(s.name);
    EXPECT_TRUE(computeFans(s.cloud).mesh.faces.empty());
  }
}

SmoothingOptions smoothingOptions(SmoothingOperator op) {
  SmoothingOptions o;
  o.op = op;
  o.iterations = 3;
  if (op == SmoothingOperator::Laplace) o.mu = 0;
  return o;
}

TEST(Degenerate, Smoothing) {
  for (SmoothingOperator op :
       {SmoothingOperator::Linsen, SmoothingOperator::Taubin, SmoothingOperator::Laplace}) {
    SCOPED_TRACE(int(op));
    const std::set<std::string> refused = forEachShape([op](const Shape& s) {
      const SmoothingResult r = smoothPointCloud(s.cloud, smoothingOptions(op));
      ASSERT_EQ(r.cloud.size(), s.cloud.size());
      expectWithinGrownBox(r.cloud.positions, s.cloud.positions);
      EXPECT_TRUE(std::isfinite(r.meanDisplacement) && std::isfinite(r.maxDisplacement));
      if (r.cloud.hasNormals()) expectUnitNormals(r.cloud.normals);
    });
    EXPECT_EQ(refused, shapesSmallerThan(9)) << "the shapes refused (the rest must give a result)";
  }
}

TEST(Degenerate, SmoothingRefusesTooFewPoints) {
  // Documented: an empty cloud or one with fewer than k + 1 points is an InputError.
  for (const Shape& s : shapes()) {
    if (s.cloud.size() > 8) continue;
    SCOPED_TRACE(s.name);
    EXPECT_THROW(smoothPointCloud(s.cloud), std::invalid_argument);
  }
}

TEST(Degenerate, SmoothingKeepsAPlaneFlatAndEqualPointsInPlace) {
  // Analytic: every operator moves points of a plane within the plane (z stays 0 up to
  // rounding of coordinates of size 1e9 * 1e-15); points that are all equal cannot move.
  for (SmoothingOperator op :
       {SmoothingOperator::Linsen, SmoothingOperator::Taubin, SmoothingOperator::Laplace}) {
    for (double scale : {1e-9, 1e9}) {
      SCOPED_TRACE(std::to_string(int(op)) + " at " + std::to_string(scale));
      const SmoothingResult r =
          smoothPointCloud(scaled(test::planeGrid(8, 8), scale), smoothingOptions(op));
      const double kFlat = 1e-12 * scale;  // relative rounding of a plane fit and the steps
      for (const auto& p : r.cloud.positions) EXPECT_NEAR(p.z(), 0.0, kFlat);
    }
    const PointCloud equal = fromPositions(std::vector<Vector3d>(20, Vector3d(0.5, -1, 2)));
    try {
      const SmoothingResult r = smoothPointCloud(equal, smoothingOptions(op));
      for (const auto& p : r.cloud.positions) EXPECT_EQ(p, Vector3d(0.5, -1, 2));
    } catch (const std::invalid_argument&) {
    }
  }
}

TEST(Degenerate, InformationTerms) {
  // No neighbours, neighbours on the point, and huge / tiny offsets: finite, non-negative terms.
  const Vector3d p(1, 2, 3), n(0, 0, 1);
  const std::vector<std::vector<Vector3d>> neighbourSets = {
      {},
      {p, p, p},
      {p + Vector3d(1e-9, 0, 0)},
      {p + Vector3d(1e9, 0, 1e9), p - Vector3d(0, 1e9, 0)}};
  for (const auto& q : neighbourSets) {
    const std::vector<Vector3d> qn(q.size(), n);
    const InformationTerms t = informationTerms(p, n, q, qn);
    for (double v : {t.d, t.p, t.c, t.u, t.colour}) EXPECT_TRUE(std::isfinite(v) && v >= 0) << v;
  }
  // A least-squares normal of nothing, of equal points and of collinear points is still a unit
  // vector (any direction is a valid answer there; it must not be NaN).
  const std::vector<std::vector<Vector3d>> fits = {
      {}, {p, p}, {p + Vector3d(1, 1, 1), p + Vector3d(2, 2, 2), p - Vector3d(1, 1, 1)}};
  for (const auto& q : fits) {
    const Vector3d m = leastSquaresNormal(p, q);
    ASSERT_TRUE(m.allFinite());
    EXPECT_NEAR(m.norm(), 1.0, kUnitTolerance);
  }
}

TEST(Degenerate, ReductionAndHierarchyReinsertion) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    ReductionOptions o;
    o.keepFraction = 0.5;
    const ReductionResult r = reducePointCloud(s.cloud, o);
    const std::size_t n = s.cloud.size();
    const std::size_t expected =
        n == 0 ? 0 : std::clamp<std::size_t>(std::size_t(std::llround(0.5 * double(n))), 1, n);
    ASSERT_EQ(r.cloud.size(), expected);
    ASSERT_EQ(r.keptIds.size(), expected);
    EXPECT_EQ(r.deletionOrder.size(), n - expected);
    EXPECT_TRUE(allFinite(r.cloud.positions));
    const MultiresolutionHierarchy& h = r.hierarchy;
    EXPECT_EQ(h.totalPoints, n);
    EXPECT_EQ(h.coarse.size() + h.records(), n);
    for (const auto& d : h.details) EXPECT_TRUE(d.allFinite());
    for (float g : h.gammas) EXPECT_TRUE(std::isfinite(g));
    // Reinserting every record gives back the original cloud. Tolerance: 1e-9 of the cloud's
    // extent (detail vectors in local frames, rounded once each way, through float weights)
    // plus 1e-14 of the largest coordinate (about 50 ulps: the rounding of positions far from
    // the origin, where the extent is much smaller than the coordinates).
    const LevelCloud full = reinsert(h, levelPoints(h, 1.0));
    ASSERT_EQ(full.cloud.size(), n);
    double extent = 0, largest = 0;
    if (n > 0) {
      const BoundingBox box = boundingBox(s.cloud.positions);
      extent = (box.max - box.min).norm();
      largest = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
    }
    const double kRoundTrip = 1e-9 * extent + 1e-14 * largest;
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(full.ids[i], i);
      EXPECT_LE((full.cloud.positions[i] - s.cloud.positions[i]).norm(), kRoundTrip)
          << "point " << i;
    }
    const LevelCloud half = reinsert(h, levelPoints(h, 0.75));
    EXPECT_TRUE(allFinite(half.cloud.positions));
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, ReductionToOnePointAndKLargerThanN) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    ReductionOptions o;
    o.targetPoints = 1;
    o.k = 50;  // more neighbours than points
    const ReductionResult r = reducePointCloud(s.cloud, o);
    EXPECT_EQ(r.cloud.size(), std::min<std::size_t>(1, s.cloud.size()));
    EXPECT_TRUE(allFinite(r.cloud.positions));
  });
  EXPECT_EQ(refused, kNone) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, Refinement) {
  const std::set<std::string> refused = forEachShape([](const Shape& s) {
    RefinementOptions o;
    o.factor = 1.5;
    const RefinementResult r = refinePointCloud(s.cloud, o);
    const std::size_t n = s.cloud.size();
    ASSERT_GE(r.cloud.size(), n);
    EXPECT_LE(r.cloud.size(), std::size_t(std::llround(1.5 * double(n))));
    EXPECT_EQ(r.cloud.size(), n + r.inserted);
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(r.cloud.positions[i], s.cloud.positions[i]);
    expectWithinGrownBox(r.cloud.positions, s.cloud.positions);
  });
  EXPECT_EQ(refused, shapesSmallerThan(3)) << "the shapes refused (the rest must give a result)";
}

TEST(Degenerate, RefinementRefusesFewerThanThreePoints) {
  for (const Shape& s : shapes()) {
    if (s.cloud.size() >= 3) continue;
    SCOPED_TRACE(s.name);
    EXPECT_THROW(refinePointCloud(s.cloud), std::invalid_argument);
  }
}

TEST(Degenerate, RefinementOfAPlaneStaysInThePlane) {
  // Analytic: inserted points lie in the triangle p q r, moved along the plane normal by the
  // normal part of the geometric operator, which is 0 on a plane. Tolerance as in smoothing.
  for (double scale : {1e-9, 1e9}) {
    SCOPED_TRACE(scale);
    const RefinementResult r = refinePointCloud(scaled(test::planeGrid(8, 8), scale));
    EXPECT_GT(r.inserted, 0u);
    for (const auto& p : r.cloud.positions) EXPECT_NEAR(p.z(), 0.0, 1e-12 * scale);
  }
}

TEST(Degenerate, NonFiniteCoordinatesAreRefusedEverywhere) {
  // Documented by each algorithm: a coordinate that is not finite is an InputError naming the
  // point (here point 7 of a grid).
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE(bad);
    PointCloud c = test::planeGrid(5, 5);
    c.positions[7].y() = bad;
    const std::vector<std::function<void()>> algorithms = {
        [&] { KnnIndex index(c.positions); }, [&] { computeNeighbourhoods(c.positions); },
        [&] { computeOrientedNormals(c); },   [&] { computeFans(c); },
        [&] { smoothPointCloud(c); },         [&] { reducePointCloud(c); },
        [&] { refinePointCloud(c); },
    };
    for (std::size_t a = 0; a < algorithms.size(); ++a) {
      SCOPED_TRACE("algorithm " + std::to_string(a));
      try {
        algorithms[a]();
        ADD_FAILURE() << "a non-finite coordinate was accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find('7'), std::string::npos) << e.what();
      }
    }
  }
}

TEST(Degenerate, SamplingDegenerateMeshes) {
  TriangleMesh none;
  none.vertices = fromPositions({Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)});
  EXPECT_THROW(sampleSurface(none, 10), std::invalid_argument) << "no face";
  TriangleMesh flat = none;
  flat.faces = {{0, 0, 1}, {0, 1, 1}};  // faces without area
  EXPECT_THROW(sampleSurface(flat, 10), std::invalid_argument) << "no area";
  TriangleMesh line;
  line.vertices = fromPositions({Vector3d(0, 0, 0), Vector3d(1, 1, 1), Vector3d(2, 2, 2)});
  line.faces = {{0, 1, 2}};
  EXPECT_THROW(sampleSurface(line, 10), std::invalid_argument) << "collinear corners";
  TriangleMesh outOfRange = none;
  outOfRange.faces = {{0, 1, 7}};
  EXPECT_THROW(sampleSurface(outOfRange, 10), std::invalid_argument) << "index out of range";

  // One good face among degenerate ones, at both scales: every sample on the good face.
  for (double scale : {1e-9, 1e9}) {
    SCOPED_TRACE(scale);
    TriangleMesh mixed;
    mixed.vertices = scaled(
        fromPositions({Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0), Vector3d(2, 2, 2)}),
        scale);
    mixed.faces = {{0, 0, 0}, {0, 1, 2}, {3, 3, 1}};
    const PointCloud c = sampleSurface(mixed, 100);
    ASSERT_EQ(c.size(), 100u);
    ASSERT_EQ(c.normals.size(), 100u);
    expectUnitNormals(c.normals);
    const double kOnFace = 1e-12 * scale;  // barycentric rounding
    for (const auto& p : c.positions) {
      ASSERT_TRUE(p.allFinite());
      EXPECT_NEAR(p.z(), 0.0, kOnFace);
      EXPECT_GE(p.x(), -kOnFace);
      EXPECT_GE(p.y(), -kOnFace);
      EXPECT_LE(p.x() + p.y(), scale + kOnFace);
    }
  }
  TriangleMesh good = none;
  good.faces = {{0, 1, 2}};
  EXPECT_EQ(sampleSurface(good, 0).size(), 0u) << "zero samples asked";
}

}  // namespace
}  // namespace pf::pointcloud
