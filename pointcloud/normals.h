#pragma once
// Section 3 of Linsen (2001): normals of the least-squares planes, oriented consistently by a
// minimal spanning tree over the Riemannian graph (Hoppe et al. 1992) or towards the scanner.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// How normals are oriented.
enum class Orientation {
  MinimalSpanningTree,  ///< Hoppe et al. 1992: propagate along the MST of weights 1 - |ni . nj|
  TowardsScanner,       ///< each normal faces its scan's scanner (PointCloud::scanners, scanIds)
  None,                 ///< leave the plane normals as fitted (sign arbitrary)
};

/// Options of computeOrientedNormals.
struct NormalOptions {
  NeighbourhoodOptions neighbourhood;  ///< k, candidates, angle limit, threads, progress
  Orientation orientation = Orientation::MinimalSpanningTree;
};

/// Neighbourhoods and oriented normals of a cloud.
struct NormalResult {
  /// The neighbourhoods; every ring is counter-clockwise seen from the side `normals` point to.
  Neighbourhoods neighbourhoods;
  std::vector<Eigen::Vector3f> normals;  ///< unit, oriented, one per point
  std::size_t components = 0;            ///< connected components oriented separately (MST)
  double secondsNeighbourhoods = 0;      ///< kNN + angle criterion
  double secondsNormals = 0;             ///< plane fits (when not done with the neighbourhoods)
  double secondsOrientation = 0;         ///< spanning tree and propagation
};

/// Computes neighbourhoods (computeNeighbourhoods), the plane normals and their orientation.
/// With MinimalSpanningTree each connected component is seeded at its point of largest z with
/// the normal pointing +z (outward on closed surfaces), so normals of closed objects point out.
/// The work runs on the points in Morton order (computeOrientedNormalsInMortonOrder); the
/// result refers to the caller's order. Throws InputError, before any work, for neighbourhood
/// options that validate(const NeighbourhoodOptions&) refuses and for TowardsScanner when the
/// cloud has no scanner positions.
NormalResult computeOrientedNormals(const PointCloud& cloud, const NormalOptions& options = {});

/// computeOrientedNormals on the points taken in Morton order (pointcloud/morton.h): entry s of
/// the result (its neighbourhoods, with ring members as slots, and its normals) belongs to
/// point `order[s]` of `cloud`. The spanning tree and the fans walk the rings of neighbours,
/// which in the caller's order may lie anywhere in memory (a sampled or merged cloud comes in
/// random order): at 10^6 points that made orientation and fans 5-10x slower. Where distances or
/// weights tie exactly, choices follow the slots, not the caller's indices.
/// computeOrientedNormals with the points in the cloud's own order (callers that ordered the
/// cloud themselves, e.g. computeFans, which sorts its own copy in place).
NormalResult computeOrientedNormalsInGivenOrder(const PointCloud& cloud,
                                                const NormalOptions& options = {});

/// With `sortedPositions`, the positions in that order are handed back (no second copy).
NormalResult computeOrientedNormalsInMortonOrder(
    const PointCloud& cloud, const NormalOptions& options, std::vector<std::uint32_t>& order,
    std::vector<Eigen::Vector3d>* sortedPositions = nullptr);

}  // namespace pf::pointcloud
