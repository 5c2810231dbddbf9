#pragma once
// Random points on a triangle mesh: the sampled clouds of the benchmarks and the timing table.

#include "pointcloud/point_cloud.h"

#include <cstddef>
#include <cstdint>

namespace pf::pointcloud {

/// `n` points drawn independently and uniformly by area from the faces of `mesh` (a face is
/// chosen with probability proportional to its area, then a uniform point in it), in random
/// order, each with the unit normal of its face (right-handed about the face's vertex order)
/// or, where the mesh has vertex normals, the normalised barycentric interpolation of them
/// (the face normal where that interpolation vanishes). Colours, where the vertices have them,
/// are interpolated too. Repeatable: the same mesh, n and seed give the same points on every
/// machine and thread count. Throws InputError when the mesh has no face of positive area or
/// a face index is out of range.
PointCloud sampleSurface(const TriangleMesh& mesh, std::size_t n, std::uint64_t seed = 1);

}  // namespace pf::pointcloud
