// baselines/mesh_repair.h: the clean-up every baseline's mesh goes through, on meshes small
// enough to know the answer by hand.

#include "baselines/mesh_repair.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <map>
#include <utility>
#include <vector>

namespace pf::baselines {
namespace {

using pointcloud::PointCloud;
using pointcloud::Triangle;
using pointcloud::TriangleMesh;

TriangleMesh meshOf(std::vector<Eigen::Vector3d> positions, std::vector<Triangle> faces) {
  TriangleMesh mesh;
  mesh.vertices.positions = std::move(positions);
  mesh.faces = std::move(faces);
  return mesh;
}

// The unit tetrahedron, every face counter-clockwise seen from outside.
TriangleMesh tetrahedron() {
  return meshOf({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
                {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}});
}

Eigen::Vector3d faceNormal(const TriangleMesh& mesh, const Triangle& f) {
  const auto& p = mesh.vertices.positions;
  return (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
}

double signedVolume(const TriangleMesh& mesh) {
  double volume = 0;
  const auto& p = mesh.vertices.positions;
  for (const Triangle& f : mesh.faces) volume += p[f[0]].dot(p[f[1]].cross(p[f[2]])) / 6.0;
  return volume;
}

// Every edge of a closed consistently oriented mesh is run once in each direction.
bool everyEdgeOnceEachWay(const TriangleMesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> count;
  for (const Triangle& f : mesh.faces) {
    for (int j = 0; j < 3; ++j) ++count[{f[j], f[(j + 1) % 3]}];
  }
  for (const auto& [edge, n] : count) {
    if (n != 1 || count.count({edge.second, edge.first}) == 0) return false;
  }
  return true;
}

// The oriented triangles as position triples, each rotated to start at its smallest vertex.
std::vector<std::array<std::array<double, 3>, 3>> geometry(const TriangleMesh& mesh) {
  std::vector<std::array<std::array<double, 3>, 3>> triangles;
  for (const Triangle& f : mesh.faces) {
    std::array<std::array<double, 3>, 3> t;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d& p = mesh.vertices.positions[f[j]];
      t[j] = {p.x(), p.y(), p.z()};
    }
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    triangles.push_back(t);
  }
  std::sort(triangles.begin(), triangles.end());
  return triangles;
}

TEST(CleanMesh, DropsBadAndRepeatedFacesAndUnusedVertices) {
  TriangleMesh mesh = meshOf({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}, {2, 0, 0}, {1, 1, 0}},
                             {{0, 1, 2},    // kept
                              {0, 1, 9},    // index out of range
                              {0, 0, 1},    // collapses
                              {0, 1, 4},    // three collinear points: degenerate
                              {0, 2, 1},    // the first face reversed: a repeat
                              {1, 5, 2}});  // kept (vertex 3 is used by no face)
  cleanMesh(mesh, 0);
  ASSERT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.vertices.positions[3], Eigen::Vector3d(1, 1, 0));
  ASSERT_EQ(mesh.faces.size(), 2u);
  EXPECT_EQ(mesh.faces[0], (Triangle{0, 1, 2}));  // order and orientation kept
  EXPECT_EQ(mesh.faces[1], (Triangle{1, 3, 2}));
}

TEST(CleanMesh, WeldsVerticesWithinTheToleranceOnly) {
  constexpr double kTolerance = 1e-3;
  // Vertex 3 lies half a tolerance from vertex 1, vertex 4 two tolerances from vertex 2.
  TriangleMesh mesh = meshOf(
      {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1 + 0.5 * kTolerance, 0, 0}, {0, 1 + 2 * kTolerance, 0}},
      {{0, 1, 2}, {0, 3, 4}});
  cleanMesh(mesh, kTolerance);
  ASSERT_EQ(mesh.faces.size(), 2u);
  EXPECT_EQ(mesh.faces[1][1], mesh.faces[0][1]);  // welded to vertex 1
  EXPECT_NE(mesh.faces[1][2], mesh.faces[0][2]);  // vertex 4 stays apart
  EXPECT_EQ(mesh.vertices.size(), 4u);
  // With no tolerance nothing is welded: the two faces share vertex 0 only.
  TriangleMesh apart =
      meshOf({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 3, 4}});
  cleanMesh(apart, 0);
  EXPECT_EQ(apart.vertices.size(), 5u);
  EXPECT_EQ(apart.faces.size(), 2u);
}

TEST(KeepLargestComponent, KeepsThePieceWithMostFaces) {
  TriangleMesh mesh = tetrahedron();
  const std::uint32_t base = std::uint32_t(mesh.vertices.size());
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(6, 0, 0), Eigen::Vector3d(5, 1, 0)})
    mesh.vertices.positions.push_back(p);
  mesh.faces.push_back({base, base + 1, base + 2});
  EXPECT_EQ(keepLargestComponent(mesh), 2u);
  EXPECT_EQ(mesh.faces.size(), 4u);
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(geometry(mesh), geometry(tetrahedron()));
}

TEST(OrientOutward, ClosedPieceWithoutNormalsGetsPositiveVolume) {
  TriangleMesh mesh = tetrahedron();
  // Two faces flipped and then every face: propagation and the volume vote both matter.
  std::swap(mesh.faces[1][1], mesh.faces[1][2]);
  std::swap(mesh.faces[3][1], mesh.faces[3][2]);
  orientOutward(mesh, nullptr);
  EXPECT_TRUE(everyEdgeOnceEachWay(mesh));
  EXPECT_GT(signedVolume(mesh), 0);
  for (Triangle& f : mesh.faces) std::swap(f[1], f[2]);
  orientOutward(mesh, nullptr);
  EXPECT_GT(signedVolume(mesh), 0);
  EXPECT_EQ(geometry(mesh), geometry(tetrahedron()));
}

TEST(OrientOutward, OpenPieceTurnsTowardsTheReferenceNormals) {
  // A unit square in z = 0 as two faces that disagree; the reference normals point to -z.
  const std::vector<Eigen::Vector3d> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  TriangleMesh mesh = meshOf(square, {{0, 1, 2}, {0, 3, 2}});
  PointCloud reference;
  reference.positions = square;
  reference.normals.assign(square.size(), Eigen::Vector3f(0, 0, -1));
  orientOutward(mesh, &reference);
  for (const Triangle& f : mesh.faces) EXPECT_LT(faceNormal(mesh, f).z(), 0);
}

TEST(OrientByNormals, EachFaceFollowsItsOwnVertices) {
  // Two separate faces whose reference normals point opposite ways: each face follows its own.
  const std::vector<Eigen::Vector3d> points{{0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                                            {5, 0, 0}, {6, 0, 0}, {5, 1, 0}};
  TriangleMesh mesh = meshOf(points, {{0, 2, 1}, {3, 4, 5}});
  PointCloud reference;
  reference.positions = points;
  reference.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, -1}, {0, 0, -1}, {0, 0, -1}};
  orientByNormals(mesh, reference);
  EXPECT_GT(faceNormal(mesh, mesh.faces[0]).z(), 0);
  EXPECT_LT(faceNormal(mesh, mesh.faces[1]).z(), 0);
}

TEST(CanonicalOrder, SortsVerticesAndFacesKeepingTheSurface) {
  TriangleMesh mesh = tetrahedron();
  // The same surface listed in another order, vertices permuted and faces rotated.
  TriangleMesh shuffled = meshOf({{0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {0, 0, 0}},
                                 {{1, 0, 2}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}});
  ASSERT_EQ(geometry(shuffled), geometry(mesh));
  canonicalOrder(mesh);
  canonicalOrder(shuffled);
  EXPECT_EQ(mesh.vertices.positions, shuffled.vertices.positions);
  EXPECT_EQ(mesh.faces, shuffled.faces);
  EXPECT_TRUE(std::is_sorted(mesh.faces.begin(), mesh.faces.end()));
  for (const Triangle& f : mesh.faces) EXPECT_EQ(f[0], *std::min_element(f.begin(), f.end()));
  EXPECT_EQ(geometry(mesh), geometry(tetrahedron()));
}

}  // namespace
}  // namespace pf::baselines
