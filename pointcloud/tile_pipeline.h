#pragma once
// One tile of a cloud split over machines (python/pointfan/distributed.py): neighbourhoods,
// MST-oriented normals and deduplicated fans (Linsen 2001, Section 3) of the tile's own points,
// computed on the own points plus a halo, in one call and at the rate of computeFans.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// An axis-aligned box (model units), closed; +-infinity where it is unbounded.
struct TileBox {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-HUGE_VAL);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(HUGE_VAL);
};

/// Options of computeTileFans.
struct TileFanOptions {
  NeighbourhoodOptions neighbourhood;  ///< k, candidates, angle limit, threads (0 = all cores)
  TileBox own;                         ///< the tile's own cell
  TileBox extended;  ///< the own cell grown by the halo: the tile holds every point inside it
  bool fans = true;  ///< false: normals only (no triangles, own points checked alone)
};

/// What computeTileFans finds, per tile point in the caller's order (n entries) unless noted.
struct TileFanResult {
  /// Normals oriented by a minimal spanning tree inside the tile (each piece seeded +z at its
  /// highest point, as orientByMinimalSpanningTree); +z where no ring was made.
  std::vector<Eigen::Vector3f> normals;
  /// 1 where the ball through the point's k'-th nearest tile point lies strictly inside the
  /// extended box (or the box is unbounded all round): its candidates, plane, normal and ring
  /// are then those of the whole cloud.
  std::vector<std::uint8_t> exact;
  /// 1 where the ring was made: the own points, and the halo points whose candidate ball
  /// reaches the own cell (only their rings can hold an own point; without fans only the exact
  /// ones, which the driver compares with their owners' normals).
  std::vector<std::uint8_t> computed;
  std::vector<std::uint8_t> boundary;  ///< 1 where the ring does not close (or was not made)
  /// The connected piece of the ring graph among the computed points (the pieces were oriented
  /// separately), 0 .. components - 1 in the order of each piece's smallest index; -1 where no
  /// ring was made.
  std::vector<std::int32_t> labels;
  std::size_t components = 0;
  /// Points the halo was too narrow for: own points that are not exact and, with fans, halo
  /// points with a ring that are not exact. 0 means every result below is the whole cloud's.
  std::size_t haloFailures = 0;
  /// The fan triangles (local indices) whose smallest corner is an own point, each once,
  /// counter-clockwise about the tile's normals: over all tiles, every triangle of
  /// computeFans once (empty without fans).
  std::vector<Triangle> triangles;
  std::size_t trianglesBeforeDedup = 0;  ///< triangles of the own points' fans, copies counted
  double secondsSort = 0;                ///< Morton order of the tile
  double secondsNeighbourhoods = 0;      ///< kNN of every point, rings of the computed ones
  double secondsOrientation = 0;         ///< spanning tree, pieces, ring alignment
  double secondsFans = 0;                ///< fans, deduplication, the own triangles
};

/// The fans pipeline of computeFans (Morton order, neighbourhoods, plane normals, MST
/// orientation, deduplicated fans) on one tile: `positions` are the tile's points sorted by
/// their index in the whole cloud (so the smallest local corner of a triangle is its smallest
/// global one), `own[i]` is 1 for the points of the tile's cell. The k' candidates of every
/// point are searched, but rings are made only where they can matter to the own points, and
/// the spanning tree grows over those. Throws InputError for options validate() refuses, a
/// coordinate that is not finite, a point outside `options.extended` or an `own` of another
/// size.
TileFanResult computeTileFans(const std::vector<Eigen::Vector3d>& positions,
                              const std::vector<std::uint8_t>& own, const TileFanOptions& options);

}  // namespace pf::pointcloud
