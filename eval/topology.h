#pragma once
// The topology of a triangle mesh as a reconstruction benchmark reports it (Berger et al., A
// Benchmark for Surface Reconstruction, ACM TOG 2013): connected components, boundary loops,
// non-manifold edges and vertices, Euler characteristic and genus, and the share of faces that
// cut through other faces.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <cstddef>
#include <optional>

namespace pf::eval {

/// How to analyse.
struct TopologyOptions {
  /// Test every pair of nearby faces for an intersection (a uniform-grid broad phase, then
  /// exact tests); off skips the one step whose cost grows with the mesh's crowding.
  bool selfIntersections = true;
  int threads = 0;  ///< 0 = all cores
  ProgressCallback progress;
};

/// The figures. Vertices at exactly the same position are one vertex (meshes written as
/// triangle soups, or with seams, are analysed as the surface they show); vertices no face uses
/// are left out, and so are faces that use one vertex twice (counted in `degenerateFaces`).
/// With V, E, F the vertices, edges and faces that remain:
///   components          edge-connected components of the faces;
///   boundaryEdges       edges of exactly one face; boundaryLoops = connected components of
///                       the boundary edges (one per hole of a manifold mesh);
///   nonmanifoldEdges    edges of three or more faces;
///   nonmanifoldVertices vertices whose faces form more than one fan through shared edges
///                       (two cones touching at their tips, a bow tie);
///   euler               V - E + F;
///   genus               sum over components of the handles, (2 C - euler) / 2, given only
///                       where the surface is closed, manifold and orientable;
///   orientable          the faces can be oriented consistently across every manifold edge;
///   consistentlyOriented they already are (every interior edge is used in both directions);
///   selfIntersectingFaces faces that meet another face anywhere except at the vertices and
///                       edges the two share.
struct MeshTopology {
  std::size_t vertices = 0;
  std::size_t edges = 0;
  std::size_t faces = 0;
  std::size_t degenerateFaces = 0;
  std::size_t components = 0;
  std::size_t boundaryEdges = 0;
  std::size_t boundaryLoops = 0;
  std::size_t nonmanifoldEdges = 0;
  std::size_t nonmanifoldVertices = 0;
  long long euler = 0;
  std::optional<long long> genus;
  bool orientable = true;
  bool consistentlyOriented = true;
  std::optional<std::size_t> selfIntersectingFaces;  ///< nullopt when not tested
  /// selfIntersectingFaces / faces (0 for a mesh without faces); nullopt when not tested.
  std::optional<double> selfIntersectingShare;

  bool closed() const { return boundaryEdges == 0; }
  bool manifold() const { return nonmanifoldEdges == 0 && nonmanifoldVertices == 0; }
};

/// Analyses `mesh`. Throws InputError when a face uses a vertex index out of range or a used
/// vertex has a coordinate that is not finite.
MeshTopology meshTopology(const pointcloud::TriangleMesh& mesh,
                          const TopologyOptions& options = {});

}  // namespace pf::eval
