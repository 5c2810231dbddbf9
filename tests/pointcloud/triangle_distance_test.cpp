// pointcloud/triangle_distance.h: the closest point of a triangle, in every Voronoi region and
// for degenerate triangles, and against dense sampling of random triangles.

#include "pointcloud/triangle_distance.h"

#include <gtest/gtest.h>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace pf::pointcloud {
namespace {

// Coordinates of size ~1: the formulas round at a few ulps.
constexpr double kExact = 1e-12;

const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);

double gap(const Eigen::Vector3d& p, const Eigen::Vector3d& want) {
  return (closestPointOnTriangle(p, a, b, c) - want).norm();
}

TEST(ClosestPointOnTriangle, EveryRegionOfARightTriangle) {
  EXPECT_LT(gap({0.2, 0.3, 5}, {0.2, 0.3, 0}), kExact);  // inside: the projection
  EXPECT_LT(gap({-1, -1, 0}, a), kExact);                // vertex regions
  EXPECT_LT(gap({2, -1, 1}, b), kExact);
  EXPECT_LT(gap({-1, 3, -1}, c), kExact);
  EXPECT_LT(gap({0.5, -2, 0}, {0.5, 0, 0}), kExact);  // edge ab
  EXPECT_LT(gap({-2, 0.4, 1}, {0, 0.4, 0}), kExact);  // edge ca
  EXPECT_LT(gap({1, 1, 0}, {0.5, 0.5, 0}), kExact);   // edge bc
}

TEST(ClosestPointOnTriangle, DegenerateTrianglesAreTheirEdges) {
  // Collinear: the segment from (0,0,0) to (2,0,0).
  const Eigen::Vector3d m(1, 0, 0), e(2, 0, 0);
  EXPECT_LT((closestPointOnTriangle({1.5, 1, 0}, a, e, m) - Eigen::Vector3d(1.5, 0, 0)).norm(),
            kExact);
  EXPECT_LT((closestPointOnTriangle({3, 0, 1}, a, m, e) - e).norm(), kExact);
  // One point.
  EXPECT_LT((closestPointOnTriangle({1, 1, 1}, a, a, a) - a).norm(), kExact);
  EXPECT_NEAR(pointTriangleDistance({1, 1, 1}, b, b, b), std::sqrt(2.0), kExact);
}

// Random triangles and points: the answer lies on the triangle (barycentric coordinates in
// [0, 1]) and no sample of the triangle is nearer than it.
TEST(ClosestPointOnTriangle, NoSampleOfTheTriangleIsNearer) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random = [&] { return Eigen::Vector3d(u(rng), u(rng), u(rng)); };
  constexpr int kSteps = 60;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector3d p0 = random(), p1 = random(), p2 = random(), x = 2 * random();
    const Eigen::Vector3d q = closestPointOnTriangle(x, p0, p1, p2);
    const double d = pointTriangleDistance(x, p0, p1, p2);
    EXPECT_EQ(d, (x - q).norm());
    // q = p0 + s (p1 - p0) + r (p2 - p0) with s, r >= 0, s + r <= 1.
    Eigen::Matrix<double, 3, 2> basis;
    basis << p1 - p0, p2 - p0;
    const Eigen::Vector2d sr = basis.colPivHouseholderQr().solve(q - p0);
    // The solve of a triangle of random shape loses a few digits.
    constexpr double kOnTriangle = 1e-8;
    EXPECT_GT(sr.minCoeff(), -kOnTriangle);
    EXPECT_LT(sr.sum(), 1 + kOnTriangle);
    double sampled = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; i + j <= kSteps; ++j) {
        const Eigen::Vector3d s =
            p0 + (p1 - p0) * (double(i) / kSteps) + (p2 - p0) * (double(j) / kSteps);
        sampled = std::min(sampled, (x - s).norm());
      }
    EXPECT_LE(d, sampled + kExact) << "triangle " << t;
  }
}

}  // namespace
}  // namespace pf::pointcloud
