#pragma once
// Section 3 of Linsen (2001): the triangle fan of every point over its neighbourhood ring, with
// the triangles that several points produce kept once.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/normals.h"
#include "pointcloud/point_cloud.h"

#include <cstddef>
#include <string>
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

/// Which of the distinct fan triangles computeFans keeps.
enum class FanTriangleSet {
  /// selectFanTriangles (fan_selection.h): no two overlapping at a shared corner, gaps closed;
  /// near a triangulation (about 2.2 n triangles instead of 5 n on the Stanford scans and evenly
  /// sampled meshes at k = 8), the default.
  kSelected,
  /// fanCover (fan_cover.h): those whose area better fan triangles cover left out, so that the
  /// union is exactly the same (a median 2.7 n on CGAL's demo meshes at k = 8, more on unevenly
  /// sampled ones, and slower).
  kCovered,
  /// Every distinct fan triangle: the paper's fans as they are (about 5 n).
  kAll,
};

/// The name of a FanTriangleSet in commands and JSON: "select", "cover", "all".
const char* fanTriangleSetName(FanTriangleSet set);

/// The FanTriangleSet of a name fanTriangleSetName gives; throws InputError for any other.
FanTriangleSet fanTriangleSetOf(const std::string& name);

/// Options of computeFans.
struct FanOptions {
  NormalOptions normals;  ///< neighbourhoods (k, angle limit, threads, progress) and orientation
  FanTriangleSet triangles = FanTriangleSet::kSelected;  ///< which fan triangles are the faces
};

/// The triangulated point cloud.
struct FanResult {
  /// The points (with every attribute they came with, e.g. colours) and their oriented normals
  /// as vertices; of the deduplicated fan triangles the FanOptions::triangles set as faces.
  TriangleMesh mesh;
  std::size_t trianglesBeforeDedup = 0;
  std::size_t trianglesBeforeCover = 0;  ///< distinct fan triangles (the faces of kAll)
  std::size_t coverDroppedByTwo = 0;     ///< kCovered: of those fanCover dropped, quads' diagonal
  std::size_t coverDroppedSlivers = 0;   ///< kCovered: of those fanCover dropped, slivers
  std::size_t selectionGreedy = 0;       ///< kSelected: kept by the first greedy pass
  std::size_t selectionFilled = 0;       ///< kSelected: kept to close gaps
  std::size_t selectionFolded = 0;       ///< kSelected: dropped as facing none of their corners
  std::size_t selectionPasses = 0;       ///< kSelected: greedy passes
  std::size_t boundaryPoints = 0;        ///< points whose ring does not close
  std::size_t components = 0;            ///< connected components oriented separately
  double secondsNeighbourhoods = 0;      ///< kNN, plane fits and angle criterion
  double secondsNormals = 0;      ///< taking the plane normals over (fits are in neighbourhoods)
  double secondsOrientation = 0;  ///< spanning tree, propagation, ring alignment
  double secondsFans = 0;         ///< fans, deduplication and the selection or cover
  double secondsCover = 0;        ///< of secondsFans: fanCover or selectFanTriangles
};

/// Neighbourhoods, oriented normals and deduplicated fans of a cloud (Linsen 2001, Section 3),
/// collinear triangles left out, and of those the `options.triangles` set (rings, normals and
/// boundary flags are the same for every set).
/// The cloud is taken by value so that a caller done with it can move it in: its positions then
/// become the mesh's vertices without a copy (10^6 points are 24 MB). Existing normals are
/// replaced by the computed ones. Throws InputError, before any work, for options that
/// validate(const NeighbourhoodOptions&) refuses, and as computeOrientedNormals does.
FanResult computeFans(PointCloud cloud, const FanOptions& options = {});

}  // namespace pf::pointcloud
