#pragma once
// Analytic meshes for the eval tests.

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

namespace pf::test {

/// A UV sphere of `radius` about `center`: `rings` latitude bands, `segments` longitude
/// segments, counter-clockwise seen from outside, with exact outward vertex normals.
pointcloud::TriangleMesh uvSphere(double radius, int rings, int segments,
                                  const Eigen::Vector3d& center = Eigen::Vector3d::Zero());

/// The largest distance between the UV sphere's faces and the true sphere (the sagitta of
/// its longest chord): a bound on the mesh's approximation error.
double uvSphereChordError(double radius, int rings, int segments);

/// The square [-side/2, side/2]^2 in the plane z = `z`, two triangles, normal +z.
pointcloud::TriangleMesh square(double side, double z = 0.0);

/// `mesh` with every vertex moved by `offset`.
pointcloud::TriangleMesh translated(pointcloud::TriangleMesh mesh, const Eigen::Vector3d& offset);

}  // namespace pf::test
