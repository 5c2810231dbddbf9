#pragma once
// Section 6.3 of Linsen (2001): which points of one cloud lie inside the closed surface of
// another, by walking a spanning tree of the points and flipping inside/outside wherever a tree
// edge crosses the other cloud's triangle fans; each piece of the tree is seeded by the parity
// of ray crossings (several rays, majority vote). The classifier behind csg (pointcloud/csg.h).

#include "pointcloud/neighbourhood.h"
#include "pointcloud/triangle_bvh.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace pf::pointcloud {

/// A closed cloud's surface for the inside/outside tests: its fans in a BVH, and the distance
/// below which hits along a line are taken for one crossing. The fans of neighbouring points
/// overlap (each point has its own fan over its ring), so one passage through the surface meets
/// up to a few triangles at about the same place; Section 6.3 assumes a tree edge crosses the
/// surface at most once, and hits closer together than the surface's sample spacing cannot be
/// told apart from such copies.
struct FanSurface {
  std::unique_ptr<TriangleBvh> bvh;  ///< the fan triangles
  double mergeDistance = 0;          ///< mean fan spoke, model units: hits closer are one crossing
  double longestEdge = 0;            ///< longest fan-triangle edge, model units
  /// The surface's points (those it was built from; they must outlive it).
  const std::vector<Eigen::Vector3d>* vertices = nullptr;
  std::size_t triangles = 0;  ///< fan triangles
};

/// The surface of the cloud `positions` with rings `nb`: the fans of Section 3 (collinear
/// triangles left out), their mean spoke and longest edge (deterministic whatever the thread
/// count) and their BVH. `threads` 0 = all cores.
FanSurface buildFanSurface(const std::vector<Eigen::Vector3d>& positions, const Neighbourhoods& nb,
                           int threads);

/// Options of classifyInsideOutside.
struct InsideOutsideOptions {
  int rays = 7;            ///< rays per vote (odd, >= 1; the caller checks)
  std::uint64_t seed = 1;  ///< directions of the rays
  /// classifyAlongSection3Tree: trust every tree edge's test, as the paper does, instead of
  /// counting a passage through the shell near the surface once (for measurement).
  bool everyEdge = false;
};

/// What classifyInsideOutside computed.
struct InsideOutside {
  std::vector<std::uint8_t> inside;  ///< per point: 1 = inside the surface
  std::size_t components = 0;        ///< pieces classified by a ray vote
  std::size_t crossingEdges = 0;     ///< tree edges that cross the surface
  std::size_t splitVotes = 0;        ///< votes whose rays disagreed
  std::size_t bandVotes = 0;         ///< groups of band points clear of the surface, one vote each
  /// Tree walk only: tree edges meeting the surface at separate places (hits farther apart than
  /// its merge distance), each flipped once, as Section 6.3 assumes a single crossing.
  std::size_t multipleCrossingEdges = 0;
  std::size_t seedVotes = 0;  ///< tree walk only: seeds inside the surface's box, ray-voted
  std::size_t passages = 0;   ///< tree walk only: shell passages tested as one segment
};

/// The points' inside/outside of `surface` (Section 6.3), `nb` being the points' own rings.
/// The tree is the Euclidean minimal spanning tree of the ring graph (i joined to every member
/// of its ring): the paper's tree of Section 3 is weighted by normal agreement for orientation,
/// but here short edges matter, since the method assumes an edge crosses the other surface at
/// most once. Away from the surface, pieces of the tree are labelled by ray votes; the edge
/// tests propagate the labels only through the band near it. No surface (or no triangle):
/// nothing is inside. Deterministic whatever the thread count.
InsideOutside classifyInsideOutside(const std::vector<Eigen::Vector3d>& points,
                                    const Neighbourhoods& nb, const FanSurface& surface,
                                    const InsideOutsideOptions& options = {});

/// The points' inside/outside of `surface` as Section 6.3 describes it: the minimal spanning
/// tree of Section 3 (the points' rings made symmetric, Hoppe's weight 1 - |n_i . n_j| of the
/// rings' plane normals, the tree of orientByMinimalSpanningTree) walked from a seed in each
/// connected component, the side flipped at every tree edge parent -> child that meets the
/// surface's fans. A seed is the component's point farthest from the centre of the surface's
/// box: outside that box (grown by the reach of a fan triangle) it is outside, else a ray vote
/// (options) decides. The edge tests are trusted except in one place: a tree path's passage
/// through the shell near the surface (points with a surface point within two mean spokes) is
/// tested as one segment from its last point before the shell to its first after it, since a
/// point between two overlapping fans counts a single crossing twice (options.everyEdge: every
/// edge trusted, the paper as written). An edge that slips through a hole of the fans still
/// flips the subtree below it. No surface (or no triangle): nothing is inside. Deterministic
/// whatever the thread count.
InsideOutside classifyAlongSection3Tree(const std::vector<Eigen::Vector3d>& points,
                                        const Neighbourhoods& nb, const FanSurface& surface,
                                        const InsideOutsideOptions& options = {});

}  // namespace pf::pointcloud
