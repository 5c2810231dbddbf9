#pragma once
// The clean-up every baseline's mesh goes through (baselines/reconstruction.h states the
// contract): welding, degenerate and repeated faces, orientation, a canonical order. Generic
// triangle-mesh repair with Eigen and pointcloud/ types only, kept apart from the dispatcher
// (reconstruction.cpp); no CGAL, PCL or Open3D header is included here or in its source.

#include "pointcloud/point_cloud.h"

#include <cstddef>

namespace pf::baselines {

/// Merges vertices closer than `tolerance` (model units; 0 merges none), then drops faces
/// with an index out of range, faces that collapse (two equal vertices) or are degenerate
/// (doubled area at most 1e-12 times their longest edge squared: their orientation means
/// nothing), faces on the same three vertices as an earlier face (either orientation: the
/// first is kept), and the vertices no face uses. Face order and orientation are kept.
void cleanMesh(pointcloud::TriangleMesh& mesh, double tolerance);

/// Keeps the faces of the largest vertex-connected piece (by face count; ties go to the piece
/// whose root vertex has the smaller index), then cleanMesh(mesh, 0). Returns the number of
/// pieces there were.
std::size_t keepLargestComponent(pointcloud::TriangleMesh& mesh);

/// Turns each face to the side its vertices' reference normals point to (the sum of the
/// normals of the reference points nearest to its three vertices): for methods whose vertices
/// are the input points and whose faces may overlap or fold, where propagating one choice
/// across the mesh would spread a wrong one. `reference` must have normals.
void orientByNormals(pointcloud::TriangleMesh& mesh, const pointcloud::PointCloud& reference);

/// Makes the faces of every piece (faces joined through edges that exactly two faces share)
/// agree in orientation, then turns each piece to face outward: towards the side the nearest
/// reference normals point to (summed over its faces' centroids, weighted by area) when
/// `reference` has normals, else so that the piece's signed volume about its area-weighted
/// centroid is positive (exact for closed pieces). A non-orientable piece keeps the first
/// choice made for each face.
void orientOutward(pointcloud::TriangleMesh& mesh, const pointcloud::PointCloud* reference);

/// Sorts the vertices by position (x, then y, then z) and the faces (each rotated to start at
/// its smallest index, orientation kept) so that a library's iteration order (CGAL's
/// surface-mesher complex is walked through hash maps of pointers) does not change the output
/// between runs. The vertices keep their positions only: attributes are dropped.
void canonicalOrder(pointcloud::TriangleMesh& mesh);

}  // namespace pf::baselines
