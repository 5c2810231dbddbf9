// Tests of pointcloud/csg.h (Linsen 2001, Section 6.3): union, intersection and difference of two
// overlapping sampled spheres against the analytic inside/outside; clouds apart and nested;
// open inputs refused or warned about; empty clouds and bad input. And its building blocks
// against brute force: the triangle BVH's hits (pointcloud/triangle_bvh.h) and the cell grid's
// answers (pointcloud/cell_grid.h), kept here rather than in files of their own because they
// exist for CSG only.

#include "pointcloud/csg.h"

#include "pointcloud/cell_grid.h"
#include "pointcloud/triangle_bvh.h"

#include "pointcloud/io.h"
#include "pointcloud/sampling.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace pf::pointcloud {
namespace {

// The fans approximate a sphere by chords, inside it by up to the ring's sag, and a tree edge
// near the other surface may cross it where the fans and the true sphere disagree; points
// within two sample spacings of the other sphere are not held to the analytic answer.
// Spacing of n points on the unit sphere: sqrt(4 pi / n).
double band(std::size_t n, double radius) {
  return 2.0 * radius * std::sqrt(4 * M_PI / double(n));
}

struct Sphere {
  Eigen::Vector3d center;
  double radius;
  bool inside(const Eigen::Vector3d& p) const { return (p - center).norm() < radius; }
  double distance(const Eigen::Vector3d& p) const { return std::abs((p - center).norm() - radius); }
};

// Checks the classification of `points` against `other`, away from the band; returns the
// points in the band that disagree.
template <typename Solid>
std::size_t expectAnalytic(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<std::uint8_t>& inside, const Solid& other,
                           double width, const char* what) {
  std::size_t bandMisses = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool want = other.inside(points[i]);
    if (other.distance(points[i]) > width)
      EXPECT_EQ(inside[i] != 0, want) << what << " point " << i;
    else
      bandMisses += (inside[i] != 0) != want ? 1 : 0;
  }
  return bandMisses;
}

class TwoSpheres : public ::testing::Test {
 protected:
  void SetUp() override {
    a_ = test::fibonacciSphere(6000, sa_.radius, sa_.center, true);
    b_ = test::fibonacciSphere(5000, sb_.radius, sb_.center, true);
  }
  const Sphere sa_{Eigen::Vector3d(0, 0, 0), 1.0};
  const Sphere sb_{Eigen::Vector3d(0.9, 0.3, -0.2), 0.8};
  PointCloud a_, b_;
};

TEST_F(TwoSpheres, ClassificationMatchesTheAnalyticSpheres) {
  const CsgResult r = csg(a_, b_, CsgOperation::Union);
  EXPECT_TRUE(r.warning.empty()) << r.warning;
  EXPECT_GE(r.componentsA, 1u);  // pieces of the tree away from B, each voted by rays
  EXPECT_GE(r.componentsB, 1u);
  EXPECT_GT(r.crossingsA, 0u);
  EXPECT_GT(r.crossingsB, 0u);
  // A ray that grazes the other sphere meets it twice closer than the merge distance and counts
  // one crossing, so a few votes are not unanimous; the majority decides.
  EXPECT_LT(10 * r.splitVotes, r.componentsA + r.componentsB + r.bandVotes);
  const std::size_t missA =
      expectAnalytic(a_.positions, r.aInsideB, sb_, band(b_.size(), sb_.radius), "A in B");
  const std::size_t missB =
      expectAnalytic(b_.positions, r.bInsideA, sa_, band(a_.size(), sa_.radius), "B in A");
  // Within the band the answer is still right for almost every point (a wrong tree edge there
  // would flip a whole subtree, which the exact checks outside the band would catch).
  EXPECT_LT(missA, a_.size() / 100);
  EXPECT_LT(missB, b_.size() / 100);
  // classifyInside is the same classification.
  EXPECT_EQ(classifyInside(a_.positions, b_.positions), r.aInsideB);
}

TEST_F(TwoSpheres, UnionIntersectionDifferenceKeepTheRightParts) {
  const CsgResult u = csg(a_, b_, CsgOperation::Union);
  const CsgResult i = csg(a_, b_, CsgOperation::Intersection);
  const CsgResult d = csg(a_, b_, CsgOperation::Difference);
  std::size_t aIn = 0, bIn = 0;
  for (auto x : u.aInsideB) aIn += x;
  for (auto x : u.bInsideA) bIn += x;
  EXPECT_EQ(u.keptA, a_.size() - aIn);  // A outside B
  EXPECT_EQ(u.keptB, b_.size() - bIn);  // B outside A
  EXPECT_EQ(i.keptA, aIn);
  EXPECT_EQ(i.keptB, bIn);
  EXPECT_EQ(d.keptA, a_.size() - aIn);
  EXPECT_EQ(d.keptB, bIn);
  EXPECT_EQ(u.cloud.size(), u.keptA + u.keptB);
  EXPECT_EQ(i.cloud.size(), i.keptA + i.keptB);
  EXPECT_EQ(d.cloud.size(), d.keptA + d.keptB);
  // The analytic answer away from the band, point by point in the output.
  const double wa = band(a_.size(), sa_.radius), wb = band(b_.size(), sb_.radius);
  for (const auto& p : u.cloud.positions) {
    if (sa_.distance(p) > wa && sb_.distance(p) > wb) {
      EXPECT_FALSE(sa_.inside(p) && sb_.inside(p)) << "union kept an interior point";
    }
  }
  for (const auto& p : i.cloud.positions)
    if (sa_.distance(p) > wa && sb_.distance(p) > wb) {
      EXPECT_TRUE(sa_.inside(p) || sb_.inside(p));
    }
  for (std::size_t k = 0; k < d.cloud.size(); ++k) {
    const Eigen::Vector3d& p = d.cloud.positions[k];
    const bool fromA = k < d.keptA;
    if (fromA && sb_.distance(p) > wb) {
      EXPECT_FALSE(sb_.inside(p));
    }
    if (!fromA && sa_.distance(p) > wa) {
      EXPECT_TRUE(sa_.inside(p));
    }
    // Normals point out of the result: B's part is the wall of the cavity, facing B's centre.
    if (!fromA)
      EXPECT_LT(d.cloud.normals[k].cast<double>().dot(p - sb_.center), 0.0);
    else
      EXPECT_GT(d.cloud.normals[k].cast<double>().dot(p - sa_.center), 0.0);
  }
  ASSERT_TRUE(u.cloud.hasNormals());
}

TEST(Csg, RandomlySampledSpheresMatchTheAnalyticAnswerOutsideTheBand) {
  // Uniformly random samples give irregular fans with gaps and long edges, where an edge test
  // can fail near the surface; points clear of it must still all come out right.
  const Sphere sa{Eigen::Vector3d(0, 0, 0), 1.0}, sb{Eigen::Vector3d(0.9, 0.3, -0.2), 0.8};
  for (const std::uint64_t seed : {11u, 12u, 13u}) {
    const PointCloud a = test::sphere(30000, sa.radius, sa.center, seed, true);
    const PointCloud b = test::sphere(20000, sb.radius, sb.center, seed + 100, true);
    const CsgResult r = csg(a, b, CsgOperation::Union);
    const std::size_t missA =
        expectAnalytic(a.positions, r.aInsideB, sb, band(b.size(), sb.radius), "A in B");
    const std::size_t missB =
        expectAnalytic(b.positions, r.bInsideA, sa, band(a.size(), sa.radius), "B in A");
    EXPECT_LT(missA, a.size() / 100) << seed;
    EXPECT_LT(missB, b.size() / 100) << seed;
  }
}

// Both classifiers, for the tests that hold for each.
class BothClassifiers : public ::testing::TestWithParam<CsgClassifier> {
 protected:
  CsgOptions options() const {
    CsgOptions o;
    o.classifier = GetParam();
    return o;
  }
};

INSTANTIATE_TEST_SUITE_P(Csg, BothClassifiers,
                         ::testing::Values(CsgClassifier::Tree, CsgClassifier::Rays),
                         [](const auto& info) {
                           return std::string(csgClassifierName(info.param));
                         });

struct Torus {  // about the z axis, radii R > r
  double R, r;
  double tube(const Eigen::Vector3d& p) const {
    return std::hypot(std::hypot(p.x(), p.y()) - R, p.z());
  }
  bool inside(const Eigen::Vector3d& p) const { return tube(p) < r; }
  double distance(const Eigen::Vector3d& p) const { return std::abs(tube(p) - r); }
};

// Points of `c` wrong against `other` farther than `width` from it.
template <typename Solid>
std::size_t wrongBeyond(const PointCloud& c, const std::vector<std::uint8_t>& inside,
                        const Solid& other, double width) {
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (other.distance(c.positions[i]) > width)
      wrong += (inside[i] != 0) != other.inside(c.positions[i]) ? 1 : 0;
  return wrong;
}

// Union, intersection and difference of the solids of `a` (sampling `sa`) and `b` (`sb`):
// every point farther than its band from the other surface is classified, and kept or left
// out, as the analytic solids say; the classification is the same for every operation.
template <typename SolidA, typename SolidB>
void expectOperations(const PointCloud& a, const SolidA& sa, double widthA, const PointCloud& b,
                      const SolidB& sb, double widthB, const CsgOptions& o) {
  const CsgResult u = csg(a, b, CsgOperation::Union, o);
  EXPECT_TRUE(u.warning.empty()) << u.warning;
  expectAnalytic(a.positions, u.aInsideB, sb, widthB, "A in B");
  expectAnalytic(b.positions, u.bInsideA, sa, widthA, "B in A");
  for (const CsgOperation op :
       {CsgOperation::Union, CsgOperation::Intersection, CsgOperation::Difference}) {
    const CsgResult r = op == CsgOperation::Union ? u : csg(a, b, op, o);
    EXPECT_EQ(r.aInsideB, u.aInsideB);
    EXPECT_EQ(r.bInsideA, u.bInsideA);
    const bool keepAInside = op == CsgOperation::Intersection;
    const bool keepBInside = op != CsgOperation::Union;
    // The result is A's kept points in order, then B's: walk both clouds alongside it.
    std::size_t at = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const bool kept = at < r.keptA && r.cloud.positions[at] == a.positions[i];
      at += kept ? 1 : 0;
      if (sb.distance(a.positions[i]) > widthB) {
        EXPECT_EQ(kept, sb.inside(a.positions[i]) == keepAInside) << "A point " << i;
      }
    }
    EXPECT_EQ(at, r.keptA);
    for (std::size_t i = 0; i < b.size(); ++i) {
      const bool kept = at < r.cloud.size() && r.cloud.positions[at] == b.positions[i];
      at += kept ? 1 : 0;
      if (sa.distance(b.positions[i]) > widthA) {
        EXPECT_EQ(kept, sa.inside(b.positions[i]) == keepBInside) << "B point " << i;
      }
    }
    EXPECT_EQ(at, r.cloud.size());
  }
}

TEST_P(BothClassifiers, TwoSpheresMatchTheAnalyticAnswerBeyondTwoSpacings) {
  // Near-uniform samples, and uniformly random ones (irregular fans with gaps and long edges).
  const Sphere sa{Eigen::Vector3d(0, 0, 0), 1.0}, sb{Eigen::Vector3d(0.9, 0.3, -0.2), 0.8};
  {
    const PointCloud a = test::fibonacciSphere(6000, sa.radius, sa.center, true);
    const PointCloud b = test::fibonacciSphere(5000, sb.radius, sb.center, true);
    expectOperations(a, sa, band(a.size(), sa.radius), b, sb, band(b.size(), sb.radius), options());
  }
  const PointCloud a = test::sphere(30000, sa.radius, sa.center, 11, true);
  const PointCloud b = test::sphere(20000, sb.radius, sb.center, 111, true);
  expectOperations(a, sa, band(a.size(), sa.radius), b, sb, band(b.size(), sb.radius), options());
}

TEST_P(BothClassifiers, ATorusAndASphereMatchTheAnalyticAnswerBeyondTwoSpacings) {
  // A random torus through a sphere: the sphere's tree edges cross the tube in and out again,
  // and the torus's tree crosses the sphere on both sides of the hole.
  const Torus st{1.0, 0.35};
  const Sphere ss{Eigen::Vector3d(1.0, 0.0, 0.2), 0.5};
  const PointCloud a = test::torus(40000, st.R, st.r, 7, true);
  const PointCloud b = test::fibonacciSphere(20000, ss.radius, ss.center, true);
  // Two spacings of the torus: sqrt(area / n) with the area 4 pi^2 R r.
  const double widthA = 2.0 * std::sqrt(4 * M_PI * M_PI * st.R * st.r / double(a.size()));
  expectOperations(a, st, widthA, b, ss, band(b.size(), ss.radius), options());
}

TEST(Csg, TheTreeWalkTrustingEveryEdgeFlipsSubtreesFarFromTheSurface) {
  // Why the tree classifier counts a passage through the shell near the other surface once
  // (classifyAlongSection3Tree): trusting every edge test, as Section 6.3 does, a tree point
  // lying between two overlapping fans of the other cloud flips everything below it. Seed 11 is
  // one of the samples where that happens (bench/csg: 8,040 of 48,000 points wrong).
  const Sphere sa{Eigen::Vector3d(0, 0, 0), 1.0}, sb{Eigen::Vector3d(0.9, 0.3, -0.2), 0.8};
  const PointCloud a = test::sphere(30000, sa.radius, sa.center, 11, true);
  const PointCloud b = test::sphere(20000, sb.radius, sb.center, 111, true);
  CsgOptions o;
  o.classifier = CsgClassifier::Tree;
  const CsgResult shell = csg(a, b, CsgOperation::Union, o);
  o.everyEdge = true;
  const CsgResult every = csg(a, b, CsgOperation::Union, o);
  const double wa = band(a.size(), sa.radius), wb = band(b.size(), sb.radius);
  EXPECT_EQ(wrongBeyond(a, shell.aInsideB, sb, wb) + wrongBeyond(b, shell.bInsideA, sa, wa), 0u);
  EXPECT_GT(wrongBeyond(a, every.aInsideB, sb, wb) + wrongBeyond(b, every.bInsideA, sa, wa),
            (a.size() + b.size()) / 100);
  // The same tree and seeds: the walks differ only in how they count crossings.
  EXPECT_EQ(shell.componentsA, every.componentsA);
  EXPECT_EQ(shell.componentsB, every.componentsB);
}

TEST(Csg, TheRayClassifierIsTheDefault) {
  // Chosen by bench/csg: on a sample of the closed bunny (bunny00.off) with a sphere the tree
  // walk still misclassified points of the sphere far inside the bunny, the ray votes none.
  EXPECT_EQ(CsgOptions{}.classifier, CsgClassifier::Rays);
  const PointCloud a = test::fibonacciSphere(3000), b = test::fibonacciSphere(2000, 0.5);
  CsgOptions rays;
  rays.classifier = CsgClassifier::Rays;
  EXPECT_EQ(csg(a, b, CsgOperation::Union).aInsideB, csg(a, b, CsgOperation::Union, rays).aInsideB);
  CsgOptions tree;
  tree.classifier = CsgClassifier::Tree;
  EXPECT_EQ(classifyInside(b.positions, a.positions, tree),
            csg(b, a, CsgOperation::Union, tree).aInsideB);
}

TEST_P(BothClassifiers, SameResultOnOneThreadAndOnAll) {
  // Large enough that the fans' hierarchies are built in parallel (over 2^15 triangles each).
  const PointCloud a = test::sphere(20000, 1.0, Eigen::Vector3d::Zero(), 3, true);
  const PointCloud b = test::sphere(15000, 0.8, Eigen::Vector3d(0.9, 0.3, -0.2), 4, true);
  CsgOptions one = options();
  one.threads = 1;
  const CsgResult r1 = csg(a, b, CsgOperation::Union, one);
  const CsgResult rAll = csg(a, b, CsgOperation::Union, options());
  EXPECT_GT(r1.trianglesA, std::size_t(1) << 15);
  EXPECT_EQ(r1.aInsideB, rAll.aInsideB);
  EXPECT_EQ(r1.bInsideA, rAll.bInsideA);
  EXPECT_EQ(r1.cloud.positions, rAll.cloud.positions);
}

TEST_P(BothClassifiers, TheInputOrderDoesNotMatter) {
  // csg works on Morton-ordered copies of the clouds; the labels must follow the points
  // whatever order they come in (here: reversed).
  const PointCloud a = test::sphere(20000, 1.0, Eigen::Vector3d::Zero(), 5, true);
  const PointCloud b = test::sphere(15000, 0.8, Eigen::Vector3d(0.9, 0.3, -0.2), 6, true);
  PointCloud ra = a, rb = b;
  std::reverse(ra.positions.begin(), ra.positions.end());
  std::reverse(ra.normals.begin(), ra.normals.end());
  std::reverse(rb.positions.begin(), rb.positions.end());
  std::reverse(rb.normals.begin(), rb.normals.end());
  const CsgResult r = csg(a, b, CsgOperation::Union, options());
  const CsgResult rr = csg(ra, rb, CsgOperation::Union, options());
  ASSERT_EQ(rr.aInsideB.size(), a.size());
  ASSERT_EQ(rr.bInsideA.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_EQ(r.aInsideB[i], rr.aInsideB[a.size() - 1 - i]) << "A point " << i;
  for (std::size_t i = 0; i < b.size(); ++i)
    EXPECT_EQ(r.bInsideA[i], rr.bInsideA[b.size() - 1 - i]) << "B point " << i;
  EXPECT_EQ(r.keptA, rr.keptA);
  EXPECT_EQ(r.keptB, rr.keptB);
}

TEST_P(BothClassifiers, CloudsApartAndNested) {
  const CsgOptions o = options();
  const PointCloud a = test::fibonacciSphere(3000);
  const PointCloud far = test::fibonacciSphere(2000, 1.0, Eigen::Vector3d(3, 0.5, 0));
  CsgResult u = csg(a, far, CsgOperation::Union, o);
  EXPECT_EQ(u.cloud.size(), 5000u);
  EXPECT_TRUE(csg(a, far, CsgOperation::Intersection, o).cloud.empty());
  CsgResult d = csg(a, far, CsgOperation::Difference, o);
  EXPECT_EQ(d.keptA, 3000u);
  EXPECT_EQ(d.keptB, 0u);
  EXPECT_EQ(u.crossingsA + u.crossingsB, 0u);

  // A small sphere inside A: the union is A, the intersection the small one, the difference a
  // hollow ball (both).
  const PointCloud small = test::fibonacciSphere(1500, 0.4, Eigen::Vector3d(0.2, -0.1, 0.1));
  u = csg(a, small, CsgOperation::Union, o);
  EXPECT_EQ(u.keptA, 3000u);
  EXPECT_EQ(u.keptB, 0u);
  const CsgResult i = csg(a, small, CsgOperation::Intersection, o);
  EXPECT_EQ(i.keptA, 0u);
  EXPECT_EQ(i.keptB, 1500u);
  d = csg(a, small, CsgOperation::Difference, o);
  EXPECT_EQ(d.keptA, 3000u);
  EXPECT_EQ(d.keptB, 1500u);
  // And the other way round: the small one minus the big one is empty.
  EXPECT_TRUE(csg(small, a, CsgOperation::Difference, o).cloud.empty());
}

TEST(Csg, OpenCloudsAreRefusedOrWarnedAbout) {
  const PointCloud a = test::fibonacciSphere(3000);
  PointCloud cap;  // the upper half of a sphere: an open surface with a boundary circle
  for (const auto& p : test::fibonacciSphere(3000, 1.0, Eigen::Vector3d(0.8, 0, 0)).positions)
    if (p.z() > 0) cap.positions.push_back(p);
  CsgOptions o;
  o.nameB = "cap.ply";
  try {
    csg(a, cap, CsgOperation::Union, o);
    ADD_FAILURE() << "an open cloud was taken";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("cap.ply: ", 0), 0u) << m;
    EXPECT_NE(m.find("not closed"), std::string::npos) << m;
  }
  o.allowOpen = true;
  const CsgResult r = csg(a, cap, CsgOperation::Union, o);
  EXPECT_NE(r.warning.find("cap.ply"), std::string::npos) << r.warning;
  EXPECT_GT(r.boundaryB, 0u);
  EXPECT_EQ(r.boundaryA, 0u);
}

TEST(Csg, ClosedMeshesWithThinPartsAreTaken) {
  // Real closed meshes (no border edge) with ears, horns, legs and tails: at the fold of a thin
  // part the rings do not close, which is no rim. These were refused as open before; CSG with
  // a sphere must take them and classify their points clear of the sphere as it says.
  for (const char* name : {"cow.off", "camel.off"}) {
    PF_REQUIRE_DATA(mesh, test::defaultData(std::string("meshes/") + name));
    const PointCloud a = sampleSurface(readMesh(mesh), 200000, 5);
    Eigen::Vector3d lo = a.positions[0], hi = lo;
    for (const auto& p : a.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const Sphere sb{0.5 * (lo + hi), 0.25 * (hi - lo).maxCoeff()};
    const PointCloud b = test::fibonacciSphere(60000, sb.radius, sb.center, true);
    const CsgResult r = csg(a, b, CsgOperation::Union);  // throws if refused as open
    EXPECT_TRUE(r.warning.empty()) << name << ": " << r.warning;
    EXPECT_LT(r.boundaryRunA, CsgOptions{}.maxBoundaryRun) << name;
    const std::size_t miss =
        expectAnalytic(a.positions, r.aInsideB, sb, band(b.size(), sb.radius), name);
    EXPECT_LT(miss, a.size() / 100) << name;
  }
}

TEST_P(BothClassifiers, EmptyTinyAndBadInput) {
  const CsgOptions o = options();
  const PointCloud a = test::fibonacciSphere(1000, 1.0, Eigen::Vector3d::Zero(), true);
  const CsgResult u = csg(a, PointCloud{}, CsgOperation::Union, o);
  EXPECT_EQ(u.cloud.size(), a.size());
  EXPECT_FALSE(u.cloud.hasNormals());  // B has none: attributes only where both have them
  EXPECT_TRUE(csg(a, PointCloud{}, CsgOperation::Intersection, o).cloud.empty());
  EXPECT_TRUE(csg(PointCloud{}, PointCloud{}, CsgOperation::Union, o).cloud.empty());
  PointCloud two;
  two.positions = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0)};  // duplicates, inside A
  CsgOptions open = o;
  open.allowOpen = true;  // two points make no closed surface
  const CsgResult i = csg(a, two, CsgOperation::Intersection, open);
  EXPECT_EQ(i.keptB, 2u);
  EXPECT_EQ(i.keptA, 0u);

  PointCloud bad = test::fibonacciSphere(100);
  bad.positions[5].y() = std::nan("");
  CsgOptions named = o;
  named.nameA = "bad.ply";
  try {
    csg(bad, a, CsgOperation::Union, named);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.ply: point 5"), std::string::npos) << e.what();
  }
  CsgOptions even = o;
  even.rays = 4;
  EXPECT_THROW(csg(a, a, CsgOperation::Union, even), InputError);
  EXPECT_EQ(parseCsgOperation("difference"), CsgOperation::Difference);
  EXPECT_THROW(parseCsgOperation("xor"), InputError);
  EXPECT_EQ(parseCsgClassifier(csgClassifierName(GetParam())), GetParam());
  try {
    parseCsgClassifier("mst");
    ADD_FAILURE() << "an unknown classifier was taken";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--classifier mst: must be tree or rays");
  }
}

// Brute force for TriangleBvh::hits: Moeller-Trumbore on every triangle grown by kGrow in
// barycentric terms, as the BVH documents.
std::vector<double> allHits(const std::vector<Eigen::Vector3d>& v,
                            const std::vector<Triangle>& tris, const Eigen::Vector3d& o,
                            const Eigen::Vector3d& d, double tmax) {
  std::vector<double> hits;
  for (const Triangle& tri : tris) {
    const Eigen::Vector3d a = v[tri[0]], e1 = v[tri[1]] - a, e2 = v[tri[2]] - a;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (!(std::abs(det) > 1e-14 * e1.norm() * p.norm())) continue;
    const Eigen::Vector3d s = o - a, q = s.cross(e1);
    const double u = s.dot(p) / det, w = d.dot(q) / det, t = e2.dot(q) / det;
    const double g = TriangleBvh::kGrow;
    if (u >= -g && w >= -g && u + w <= 1 + g && t >= 0 && t <= tmax) hits.push_back(t);
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

TEST(TriangleBvh, HitsAgreeWithEveryTriangleTestedInTurn) {
  // 3,000 random small triangles in the unit cube (deep enough a tree: leaves of 4), segments
  // of every length and rays from inside and outside the cube.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0), small(-0.05, 0.05);
  std::vector<Eigen::Vector3d> v;
  std::vector<Triangle> tris;
  for (std::uint32_t i = 0; i < 3000; ++i) {
    const Eigen::Vector3d c(unit(rng), unit(rng), unit(rng));
    for (int k = 0; k < 3; ++k)
      v.push_back(c + Eigen::Vector3d(small(rng), small(rng), small(rng)));
    tris.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  const TriangleBvh bvh(v, tris, 0);
  ASSERT_FALSE(bvh.empty());
  // Hit parameters of the BVH and of the brute force come from the same formula on the same
  // doubles up to the order of operations: equal within rounding.
  constexpr double kParameterTolerance = 1e-9;
  std::size_t total = 0;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d o(2 * unit(rng) - 0.5, 2 * unit(rng) - 0.5, 2 * unit(rng) - 0.5);
    const Eigen::Vector3d d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    const double tmax = i % 2 ? INFINITY : 4 * unit(rng);
    std::vector<double> got;
    bvh.hits(o, d, tmax, got);
    std::sort(got.begin(), got.end());
    const std::vector<double> want = allHits(v, tris, o, d, tmax);
    ASSERT_EQ(got.size(), want.size()) << "line " << i;
    for (std::size_t k = 0; k < got.size(); ++k) EXPECT_NEAR(got[k], want[k], kParameterTolerance);
    total += got.size();
  }
  EXPECT_GT(total, 100u) << "the lines should meet triangles";
  // Axis-parallel lines (1 / 0 = inf in the slab test) agree too.
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d o(unit(rng), unit(rng), -1.0), d(0, 0, 1);
    std::vector<double> got;
    bvh.hits(o, d, INFINITY, got);
    EXPECT_EQ(got.size(), allHits(v, tris, o, d, INFINITY).size()) << "vertical line " << i;
  }
}

TEST(TriangleBvh, ASegmentThroughASquareMeetsOneTriangleAndAnEmptyTreeNone) {
  const std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const std::vector<Triangle> tris = {{0, 1, 2}, {0, 2, 3}};
  const TriangleBvh bvh(v, tris, 1);
  // (0.2, 0.7) lies in (0, 2, 3) and outside the other triangle even grown (u = -0.5 there).
  std::vector<double> hits;
  bvh.hits(Eigen::Vector3d(0.2, 0.7, -1), Eigen::Vector3d(0, 0, 2), 1.0, hits);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_DOUBLE_EQ(hits[0], 0.5);
  hits.clear();
  bvh.hits(Eigen::Vector3d(0.2, 0.7, -1), Eigen::Vector3d(0, 0, 2), 0.4, hits);  // stops short
  EXPECT_TRUE(hits.empty());
  bvh.hits(Eigen::Vector3d(0.2, 0.7, 1), Eigen::Vector3d(1, 0, 0), INFINITY, hits);  // parallel
  EXPECT_TRUE(hits.empty());
  const TriangleBvh none(v, {}, 1);
  EXPECT_TRUE(none.empty());
  none.hits(Eigen::Vector3d(0.2, 0.7, -1), Eigen::Vector3d(0, 0, 2), 1.0, hits);
  EXPECT_TRUE(hits.empty());
}

TEST(CellGrid, AnswersAgreeWithEveryPointTestedInTurn) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 2000; ++i) points.emplace_back(unit(rng), unit(rng), 0.1 * unit(rng));
  points.push_back(points[7]);  // a duplicate
  const double cell = 0.03;
  const CellGrid grid(points, cell, /*markNear=*/true);
  auto nearest = [&](const Eigen::Vector3d& q) {
    double best = INFINITY;
    for (const auto& p : points) best = std::min(best, (p - q).norm());
    return best;
  };
  int near = 0, far = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d q(1.4 * unit(rng) - 0.2, 1.4 * unit(rng) - 0.2, 0.5 * unit(rng) - 0.2);
    const double r = cell * unit(rng), d = nearest(q);
    // anyWithin is exact for radii up to the cell.
    EXPECT_EQ(grid.anyWithin(q, r), d <= r) << i;
    // nearCells: a point within one cell is in a neighbouring cell; one in a neighbouring cell
    // is within the diagonal of two cells a side.
    const bool n = grid.nearCells(q);
    if (d <= cell) {
      EXPECT_TRUE(n) << i;
    }
    if (d > 2 * std::sqrt(3.0) * cell) {
      EXPECT_FALSE(n) << i;
    }
    near += n, far += !n;
  }
  EXPECT_GT(near, 100);
  EXPECT_GT(far, 100);
  for (const auto& p : {points[0], points[7]}) EXPECT_TRUE(grid.anyWithin(p, 0.0));
  // No points, or no usable cell size: an empty grid that answers false.
  for (const CellGrid& empty :
       {CellGrid({}, cell, true), CellGrid(points, 0.0, true), CellGrid(points, NAN, true)}) {
    EXPECT_FALSE(empty.nearCells(points[0]));
    EXPECT_FALSE(empty.anyWithin(points[0], cell));
  }
}

}  // namespace
}  // namespace pf::pointcloud
