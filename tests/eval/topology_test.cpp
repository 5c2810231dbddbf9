// Tests of eval/topology.h: the figures equal the truth on surfaces whose topology is known.

#include "eval/topology.h"

#include "pointcloud/io.h"
#include "tests/eval/shapes.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pf::eval {
namespace {

using pointcloud::TriangleMesh;
constexpr double kPi = 3.14159265358979323846;

// A torus of radii R > r about the z axis, n x m quads split into triangles, outward normals.
TriangleMesh gridTorus(double R, double r, int n, int m) {
  TriangleMesh t;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double u = 2 * kPi * i / n, v = 2 * kPi * j / m;
      t.vertices.positions.emplace_back((R + r * std::cos(v)) * std::cos(u),
                                        (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  }
  auto id = [&](int i, int j) { return std::uint32_t((i % n) * m + (j % m)); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      t.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return t;
}

TriangleMesh joined(TriangleMesh a, const TriangleMesh& b) {
  const auto offset = std::uint32_t(a.vertices.positions.size());
  a.vertices.positions.insert(a.vertices.positions.end(), b.vertices.positions.begin(),
                              b.vertices.positions.end());
  a.vertices.normals.clear();
  for (auto f : b.faces) a.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  return a;
}

// Every face with vertices of its own: the same surface written as a triangle soup.
TriangleMesh soup(const TriangleMesh& m) {
  TriangleMesh s;
  for (const auto& f : m.faces) {
    const auto base = std::uint32_t(s.vertices.positions.size());
    for (auto v : f) s.vertices.positions.push_back(m.vertices.positions[v]);
    s.faces.push_back({base, base + 1, base + 2});
  }
  return s;
}

TEST(Topology, SphereIsOneClosedOrientedSurfaceOfGenusZero) {
  const auto t = meshTopology(test::uvSphere(1.0, 16, 32));
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.boundaryEdges, 0u);
  EXPECT_EQ(t.boundaryLoops, 0u);
  EXPECT_EQ(t.nonmanifoldEdges, 0u);
  EXPECT_EQ(t.nonmanifoldVertices, 0u);
  EXPECT_EQ(t.euler, 2);
  ASSERT_TRUE(t.genus.has_value());
  EXPECT_EQ(*t.genus, 0);
  EXPECT_TRUE(t.orientable);
  EXPECT_TRUE(t.consistentlyOriented);
  EXPECT_EQ(t.selfIntersectingFaces.value(), 0u);
}

TEST(Topology, TorusHasGenusOne) {
  const auto t = meshTopology(gridTorus(2.0, 0.5, 24, 12));
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.euler, 0);
  ASSERT_TRUE(t.genus.has_value());
  EXPECT_EQ(*t.genus, 1);
  EXPECT_EQ(t.selfIntersectingFaces.value(), 0u);
}

TEST(Topology, CgalMeshesWithHandlesHaveTheirGenus) {
  // CGAL's demo data (scripts/setup): surfaces with two and three handles.
  const std::pair<const char*, long long> cases[] = {
      {"meshes/double-torus-example.off", 2}, {"meshes/eight.off", 2}, {"meshes/3torus.off", 3}};
  for (const auto& [file, genus] : cases) {
    PF_REQUIRE_DATA(path, test::defaultData(file));
    const auto t = meshTopology(pointcloud::readFile(path).mesh);
    EXPECT_EQ(t.components, 1u) << file;
    EXPECT_TRUE(t.closed()) << file;
    EXPECT_TRUE(t.manifold()) << file;
    ASSERT_TRUE(t.genus.has_value()) << file;
    EXPECT_EQ(*t.genus, genus) << file;
  }
}

TEST(Topology, AHoleIsOneBoundaryLoopAndTakesTheGenusAway) {
  auto sphere = test::uvSphere(1.0, 16, 32);
  // The first 32 faces are the fan around the north pole: without them the pole vertex is
  // unused and the first ring is the rim.
  sphere.faces.erase(sphere.faces.begin(), sphere.faces.begin() + 32);
  const auto t = meshTopology(sphere);
  EXPECT_EQ(t.boundaryLoops, 1u);
  EXPECT_EQ(t.boundaryEdges, 32u);
  EXPECT_EQ(t.euler, 1);  // a disc
  EXPECT_FALSE(t.genus.has_value());
  EXPECT_TRUE(t.manifold());
}

TEST(Topology, TwoDisjointSpheresAreTwoComponents) {
  const auto t = meshTopology(
      joined(test::uvSphere(1.0, 12, 24), test::uvSphere(1.0, 12, 24, Eigen::Vector3d(3, 0, 0))));
  EXPECT_EQ(t.components, 2u);
  EXPECT_EQ(t.euler, 4);
  ASSERT_TRUE(t.genus.has_value());
  EXPECT_EQ(*t.genus, 0);
}

TEST(Topology, ATriangleSoupIsWeldedIntoItsSurface) {
  const auto indexed = meshTopology(gridTorus(2.0, 0.5, 16, 8));
  const auto welded = meshTopology(soup(gridTorus(2.0, 0.5, 16, 8)));
  EXPECT_EQ(welded.vertices, indexed.vertices);
  EXPECT_EQ(welded.edges, indexed.edges);
  EXPECT_EQ(welded.euler, indexed.euler);
  EXPECT_EQ(welded.genus, indexed.genus);
}

TEST(Topology, ThreeFacesOnOneEdgeMakeItNonManifold) {
  TriangleMesh m;
  m.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const auto t = meshTopology(m);
  EXPECT_EQ(t.nonmanifoldEdges, 1u);
  EXPECT_EQ(t.nonmanifoldVertices, 0u);
  EXPECT_FALSE(t.manifold());
  EXPECT_FALSE(t.genus.has_value());
}

TEST(Topology, TwoTetrahedraTouchingAtATipMakeANonManifoldVertex) {
  TriangleMesh m;
  // Shared apex 0; base of the first below it, of the second above it.
  m.vertices.positions = {{0, 0, 0}, {1, 0, -1}, {-1, 1, -1}, {-1, -1, -1},
                          {1, 0, 1}, {-1, 1, 1}, {-1, -1, 1}};
  m.faces = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {1, 3, 2},
             {0, 5, 4}, {0, 6, 5}, {0, 4, 6}, {4, 5, 6}};
  const auto t = meshTopology(m);
  EXPECT_EQ(t.nonmanifoldVertices, 1u);
  EXPECT_EQ(t.nonmanifoldEdges, 0u);
  EXPECT_EQ(t.components, 2u);  // joined by a vertex, not by an edge
  EXPECT_TRUE(t.closed());
  EXPECT_FALSE(t.genus.has_value());
  EXPECT_EQ(t.selfIntersectingFaces.value(), 0u);
}

TEST(Topology, AMoebiusStripIsNotOrientable) {
  TriangleMesh m;
  const int n = 24;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * kPi * i / n;
    for (int s : {-1, 1}) {
      const double w = 0.3 * s;
      m.vertices.positions.emplace_back((1 + w * std::cos(u / 2)) * std::cos(u),
                                        (1 + w * std::cos(u / 2)) * std::sin(u),
                                        w * std::sin(u / 2));
    }
  }
  for (int i = 0; i < n; ++i) {
    const std::uint32_t a = 2 * i, b = 2 * i + 1;
    // Going once around swaps the two rims.
    const std::uint32_t c = i + 1 < n ? 2 * (i + 1) : 1, d = i + 1 < n ? 2 * (i + 1) + 1 : 0;
    m.faces.push_back({a, c, d});
    m.faces.push_back({a, d, b});
  }
  const auto t = meshTopology(m);
  EXPECT_FALSE(t.orientable);
  EXPECT_FALSE(t.consistentlyOriented);
  EXPECT_EQ(t.boundaryLoops, 1u);  // a Moebius strip has one rim
  EXPECT_EQ(t.euler, 0);
  EXPECT_FALSE(t.genus.has_value());
}

TEST(Topology, FlippedFacesAreOrientableButNotConsistentlyOriented) {
  auto sphere = test::uvSphere(1.0, 8, 16);
  std::swap(sphere.faces[5][1], sphere.faces[5][2]);
  const auto t = meshTopology(sphere);
  EXPECT_TRUE(t.orientable);
  EXPECT_FALSE(t.consistentlyOriented);
  EXPECT_EQ(*t.genus, 0);
}

TEST(SelfIntersections, TwoCrossingSquaresCutEachOther) {
  auto m = joined(test::square(1.0), [] {
    // The same square stood up in the plane y = 0.
    auto s = test::square(1.0);
    for (auto& p : s.vertices.positions) p = Eigen::Vector3d(p.x(), 0.0, p.y());
    return s;
  }());
  const auto t = meshTopology(m);
  EXPECT_EQ(t.selfIntersectingFaces.value(), 4u);
  EXPECT_DOUBLE_EQ(t.selfIntersectingShare.value(), 1.0);
}

TEST(SelfIntersections, AFaceFoldedOntoItsNeighbourOverlapsIt) {
  TriangleMesh m;
  // Two faces on edge 0-1 with their third vertices on the same side, in one plane.
  m.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {0.3, 1, 0}, {0.6, 0.5, 0}, {0.5, -1, 0}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {1, 0, 4}};
  const auto t = meshTopology(m);
  // Faces 0 and 1 overlap; face 2 lies on the other side of the edge and meets them only there.
  EXPECT_EQ(t.selfIntersectingFaces.value(), 2u);
}

TEST(SelfIntersections, FacesSharingAVertexMeetOnlyWhenTheyCrossBeyondIt) {
  TriangleMesh m;
  // Face 0 in z = 0; face 1 through vertex 0, piercing face 0; face 2 through vertex 0 away.
  m.vertices.positions = {{0, 0, 0},     {2, 0, 0},   {0, 2, 0},  {0.5, 0.5, -1},
                          {0.5, 0.5, 1}, {-1, -1, 1}, {-1, -2, 1}};
  m.faces = {{0, 1, 2}, {0, 3, 4}, {0, 5, 6}};
  const auto t = meshTopology(m);
  EXPECT_EQ(t.selfIntersectingFaces.value(), 2u);
}

// Oracle: the grid's broad phase finds what testing every pair finds, on random triangles.
TEST(SelfIntersections, BroadPhaseAgreesWithEveryPair) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> centre(0.0, 10.0), offset(-0.6, 0.6);
  TriangleMesh m;
  for (int f = 0; f < 400; ++f) {
    const Eigen::Vector3d c(centre(rng), centre(rng), centre(rng) * 0.2);
    const auto base = std::uint32_t(m.vertices.positions.size());
    for (int k = 0; k < 3; ++k)
      m.vertices.positions.push_back(c + Eigen::Vector3d(offset(rng), offset(rng), offset(rng)));
    m.faces.push_back({base, base + 1, base + 2});
  }
  const std::size_t all = meshTopology(m).selfIntersectingFaces.value();
  // Brute force with the same exact tests: every pair as a two-face mesh.
  std::vector<char> hit(m.faces.size(), 0);
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    for (std::size_t g = f + 1; g < m.faces.size(); ++g) {
      TriangleMesh pair;
      for (std::size_t h : {f, g})
        for (auto v : m.faces[h]) pair.vertices.positions.push_back(m.vertices.positions[v]);
      pair.faces = {{0, 1, 2}, {3, 4, 5}};
      TopologyOptions one;
      one.threads = 1;
      if (meshTopology(pair, one).selfIntersectingFaces.value() == 2) hit[f] = hit[g] = 1;
    }
  }
  const auto expected = std::size_t(std::count(hit.begin(), hit.end(), 1));
  EXPECT_GT(expected, 20u) << "the random set should have crossings to find";
  EXPECT_EQ(all, expected);
}

TEST(Topology, EmptyAndDegenerateMeshes) {
  const auto empty = meshTopology(TriangleMesh{});
  EXPECT_EQ(empty.faces, 0u);
  EXPECT_EQ(empty.components, 0u);
  EXPECT_EQ(empty.euler, 0);
  TriangleMesh collapsed;
  collapsed.vertices.positions = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}};
  collapsed.faces = {{0, 1, 2}};
  const auto t = meshTopology(collapsed);
  EXPECT_EQ(t.degenerateFaces, 1u);
  EXPECT_EQ(t.faces, 0u);
  TriangleMesh bad;
  bad.vertices.positions = {{0, 0, 0}};
  bad.faces = {{0, 1, 2}};
  EXPECT_THROW(meshTopology(bad), InputError);
  bad.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {0, NAN, 0}};
  EXPECT_THROW(meshTopology(bad), InputError);
}

}  // namespace
}  // namespace pf::eval
