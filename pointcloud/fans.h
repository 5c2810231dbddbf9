#pragma once
// Section 3 of Linsen (2001): the triangle fan of every point over its neighbourhood ring, with
// the triangles that several points produce kept once.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/normals.h"
#include "pointcloud/point_cloud.h"

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// The fan triangles of all points.
struct FanTriangles {
  /// Each distinct triangle once, (p, q_i, q_{i+1}) of the smallest-index point p that
  /// produces it, so counter-clockwise about that point's ring (and normal); ordered by p, then
  /// by position in p's ring.
  std::vector<Triangle> triangles;
  std::size_t beforeDedup = 0;  ///< triangles of all fans, counting each copy
};

/// Builds the fans (p, q_i, q_{i+1}) over every ring in its order, the wrap-around triangle
/// (p, q_last, q_first) included only for closed rings (not boundary points), and removes
/// duplicates exactly: a triangle {a, b, c} is produced by each of its corners whose ring holds
/// the other two as successive members, and is kept only from the smallest such corner. No
/// sorting, no hash table: each point checks its smaller corners' rings, in parallel.
/// `threads` 0 = all cores.
FanTriangles fanTriangles(const Neighbourhoods& neighbourhoods, int threads = 0);

/// fanTriangles, leaving out triangles whose corners are collinear (relative 1e-12: no area, no
/// normal; they arise only where a ring spans a straight angle, e.g. points on a line), from
/// the counts before and after deduplication alike. `positions` are those the neighbourhoods
/// were computed from; throws InputError when the sizes differ.
FanTriangles fanTriangles(const Neighbourhoods& neighbourhoods,
                          const std::vector<Eigen::Vector3d>& positions, int threads = 0);

/// Options of computeFans.
struct FanOptions {
  NormalOptions normals;  ///< neighbourhoods (k, angle limit, threads, progress) and orientation
  /// Leave out the fan triangles whose area better fan triangles cover (fanCover: the same
  /// rendered surface with a median 2.7 n triangles instead of 5.2 n on CGAL's demo meshes at
  /// k = 8, but `pointfan fans` on 10^6 bunny points takes about twice as long); false (the
  /// default) keeps every distinct fan triangle, the paper's fans as they are.
  bool cover = false;
};

/// The triangulated point cloud.
struct FanResult {
  /// The points (with every attribute they came with, e.g. colours) and their oriented normals
  /// as vertices; the deduplicated fan triangles (with `cover`, those fanCover keeps) as faces.
  TriangleMesh mesh;
  std::size_t trianglesBeforeDedup = 0;
  std::size_t trianglesBeforeCover = 0;  ///< distinct fan triangles (the faces without `cover`)
  std::size_t coverDroppedByTwo = 0;     ///< of those fanCover dropped: quads' other diagonal
  std::size_t coverDroppedSlivers = 0;   ///< of those fanCover dropped: slivers (see FanCover)
  std::size_t boundaryPoints = 0;        ///< points whose ring does not close
  std::size_t components = 0;            ///< connected components oriented separately
  double secondsNeighbourhoods = 0;      ///< kNN, plane fits and angle criterion
  double secondsNormals = 0;      ///< taking the plane normals over (fits are in neighbourhoods)
  double secondsOrientation = 0;  ///< spanning tree, propagation, ring alignment
  double secondsFans = 0;         ///< fans and deduplication (and the cover, if any)
  double secondsCover = 0;        ///< of secondsFans: fanCover
};

/// Neighbourhoods, oriented normals and deduplicated fans of a cloud (Linsen 2001, Section 3),
/// collinear triangles left out, and with `options.cover` those whose area better fan
/// triangles cover (fanCover; rings, normals and boundary flags are the same either way).
/// The cloud is taken by value so that a caller done with it can move it in: its positions then
/// become the mesh's vertices without a copy (10^6 points are 24 MB). Existing normals are
/// replaced by the computed ones. Throws InputError, before any work, for options that
/// validate(const NeighbourhoodOptions&) refuses, and as computeOrientedNormals does.
FanResult computeFans(PointCloud cloud, const FanOptions& options = {});

}  // namespace pf::pointcloud
