#pragma once
// Consistent orientation of normals (Linsen 2001, Section 3, after Hoppe et al. 1992): signs
// propagated along a minimal spanning tree, or each normal turned towards its scanner.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// Flips the signs of `normals` (unit, one per point) so that they agree along a minimal
/// spanning tree of the Riemannian graph of Hoppe et al. 1992: the neighbourhood rings made
/// symmetric (i and j are joined when either holds the other in its ring), edge weight
/// 1 - |n_i . n_j|. Each connected component is seeded at its point of largest z (ties: the
/// smaller index) with the normal made to point +z, then Prim's algorithm grows the tree and
/// flips each new point's normal where n_child . n_parent < 0. Returns the number of connected
/// components. `neighbourhoods.size()` must equal the number of points. `threads` (0 = all
/// cores) serve the making of the graph; the tree itself grows on one thread, and the result
/// does not depend on the thread count.
std::size_t orientByMinimalSpanningTree(const std::vector<Eigen::Vector3d>& positions,
                                        const Neighbourhoods& neighbourhoods,
                                        std::vector<Eigen::Vector3f>& normals, int threads = 0);

/// Flips each normal to face the scanner that saw its point: `cloud.scanners[cloud.scanIds[i]]`,
/// or `cloud.scanners[0]` when the cloud has no scan ids. Throws InputError when the cloud has no
/// scanner positions or a scan id has no scanner.
void orientTowardsScanners(const PointCloud& cloud, std::vector<Eigen::Vector3f>& normals);

/// Makes every ring of `neighbourhoods` counter-clockwise about the (oriented) `normals`: where
/// a normal points against its plane normal the ring is reversed (a boundary ring keeps its
/// large gap from the last entry to the first) and the plane normal takes the normal's side.
void alignRingsWithNormals(Neighbourhoods& neighbourhoods,
                           const std::vector<Eigen::Vector3f>& normals, int threads = 0);

}  // namespace pf::pointcloud
