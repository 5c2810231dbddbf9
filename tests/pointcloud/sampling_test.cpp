// Tests of pointcloud/sampling.h: area-weighted random points on a mesh.

#include "pointcloud/sampling.h"

#include "pointcloud/progress.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pf::pointcloud {
namespace {

// Two triangles in z = 0: (0,0) (1,0) (0,2) of area 1 and (1,0) (4,0) (1,2) of area 3.
TriangleMesh twoTriangles() {
  TriangleMesh m;
  m.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {4, 0, 0}, {1, 2, 0}};
  m.faces = {{0, 1, 2}, {1, 3, 4}};
  return m;
}

TEST(Sampling, AreaWeightedAndOnTheFaces) {
  const std::size_t n = 40000;
  const PointCloud c = sampleSurface(twoTriangles(), n, 3);
  ASSERT_EQ(c.size(), n);
  ASSERT_TRUE(c.hasNormals());
  std::size_t inSmall = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = c.positions[i];
    EXPECT_EQ(p.z(), 0.0);
    EXPECT_EQ(c.normals[i], Eigen::Vector3f(0, 0, 1)) << "right-handed about the vertex order";
    const bool small = p.x() < 1.0;
    inSmall += small;
    // Inside its triangle: x/1 + y/2 <= 1 for the small one, (x-1)/3 + y/2 <= 1 for the big.
    const double bary = small ? p.x() + p.y() / 2 : (p.x() - 1) / 3 + p.y() / 2;
    EXPECT_LE(bary, 1.0 + 1e-12);
    EXPECT_GE(p.y(), 0.0);
  }
  // Share of the small face: 1/4; binomial standard deviation sqrt(p (1 - p) / n) = 0.0022,
  // allowed 5 of them.
  const double share = double(inSmall) / double(n);
  EXPECT_NEAR(share, 0.25, 5 * std::sqrt(0.25 * 0.75 / double(n)));
}

TEST(Sampling, UniformWithinAFace) {
  // Mean of uniform points in a triangle is its centroid; each coordinate's standard deviation
  // is below 1 here, so 5 sigma of the mean of n points is 5 / sqrt(n).
  TriangleMesh m;
  m.vertices.positions = {{0, 0, 0}, {3, 0, 0}, {0, 3, 0}};
  m.faces = {{0, 1, 2}};
  const std::size_t n = 50000;
  const PointCloud c = sampleSurface(m, n, 11);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : c.positions) mean += p;
  mean /= double(n);
  EXPECT_NEAR(mean.x(), 1.0, 5 / std::sqrt(double(n)));
  EXPECT_NEAR(mean.y(), 1.0, 5 / std::sqrt(double(n)));
}

TEST(Sampling, RepeatableBySeed) {
  const auto a = sampleSurface(twoTriangles(), 100, 5), b = sampleSurface(twoTriangles(), 100, 5),
             c = sampleSurface(twoTriangles(), 100, 6);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_NE(a.positions, c.positions);
}

TEST(Sampling, VertexNormalsAndColoursAreInterpolated) {
  TriangleMesh m = twoTriangles();
  m.vertices.normals.assign(5, Eigen::Vector3f(0, 1, 0));
  m.vertices.colors.assign(5, Eigen::Vector3f(0.5f, 0.25f, 1.0f));
  const PointCloud c = sampleSurface(m, 1000, 1);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_NEAR(c.normals[i].y(), 1.0f, 1e-6f);
    EXPECT_NEAR(c.colors[i].x(), 0.5f, 1e-6f);
  }
}

TEST(Sampling, BadMeshesAreRefused) {
  TriangleMesh none;
  EXPECT_THROW(sampleSurface(none, 10), InputError);
  TriangleMesh flat;
  flat.vertices.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  flat.faces = {{0, 1, 2}};
  EXPECT_THROW(sampleSurface(flat, 10), InputError) << "collinear corners: zero area";
  TriangleMesh bad = twoTriangles();
  bad.faces.push_back({0, 1, 9});
  EXPECT_THROW(sampleSurface(bad, 10), InputError);
  EXPECT_TRUE(sampleSurface(twoTriangles(), 0).empty());
}

}  // namespace
}  // namespace pf::pointcloud
