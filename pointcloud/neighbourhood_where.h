#pragma once
// Neighbourhoods (Linsen 2001, Section 3) of some of the points of a cloud, with every point's
// k'-th candidate distance: the tiles of a cloud split over machines (tile_pipeline.h). Defined
// in neighbourhood.cpp, beside computeNeighbourhoods, whose ring selection it shares.

#include "pointcloud/neighbourhood.h"

#include <cstdint>
#include <functional>
#include <vector>

namespace pf::pointcloud {

class KnnIndex;

/// Which points computeNeighbourhoodsWhere makes rings for: called once per point with its
/// index (the caller's order) and the distance to its k'-th nearest other point (model units;
/// infinite when the cloud has fewer than k' + 1 points). Called from several threads at once.
using RingSelector = std::function<bool(std::uint32_t index, double kthDistance)>;

/// computeNeighbourhoods(index, positions, options) where only the points that `select` accepts
/// get their ring, plane normal and boundary flag (the same as computeNeighbourhoods gives
/// them); the others get an empty boundary ring and the plane normal +z. The candidates of
/// every point are searched, and `kthDistance` receives every point's distance to its k'-th
/// candidate (n entries): it says whether a point's neighbourhood lies inside a tile, while
/// only the points whose rings can reach the tile's own points need rings.
Neighbourhoods computeNeighbourhoodsWhere(const KnnIndex& index,
                                          const std::vector<Eigen::Vector3d>& positions,
                                          const NeighbourhoodOptions& options,
                                          const RingSelector& select,
                                          std::vector<double>& kthDistance);

/// depth[] of computeNeighbourhoodsWithinHops for the points farther than one hop beyond `hops`.
inline constexpr std::uint16_t kBeyondHops = 0xFFFF;

/// The rings (as computeNeighbourhoods gives them) of the points within `hops` ring hops of the
/// seeds (seeds[i] != 0; n entries), the others an empty boundary ring and the plane normal +z:
/// what S Jacobi steps of smoothing read around a tile's own points (hops = S - 1). depth[i]
/// receives the hops from the nearest seed along the rings made (0 for a seed), up to hops + 1
/// (a member of a ring of the last wave), kBeyondHops beyond. Only the blocks of 1,024 points
/// (along the index's order) that hold a point within `hops` are searched: kthDistance[i] is as
/// in computeNeighbourhoodsWhere for every point of those blocks (so for every point with a
/// ring), +infinity for the others. A searched point that is not a seed keeps its k' candidates
/// (24 bytes each) until the waves are done. Throws InputError for options that validate()
/// refuses, sizes that disagree, or hops outside 0 .. 65533.
Neighbourhoods computeNeighbourhoodsWithinHops(const KnnIndex& index,
                                               const std::vector<Eigen::Vector3d>& positions,
                                               const NeighbourhoodOptions& options,
                                               const std::vector<std::uint8_t>& seeds, int hops,
                                               std::vector<double>& kthDistance,
                                               std::vector<std::uint16_t>& depth);

}  // namespace pf::pointcloud
