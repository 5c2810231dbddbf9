#pragma once
// Fans near a triangulation: of the deduplicated fan triangles of Linsen (2001), Section 3, a
// subset in which no two triangles overlap at a corner they share, with the triangles put back
// that close the angular gaps this leaves around a point. About 2.2 n triangles instead of 5 n
// on evenly sampled surfaces and the Stanford scans (k = 8).

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// Options of selectFanTriangles.
struct FanSelectionOptions {
  int threads = 0;  ///< 0 = all cores; the result does not depend on it
};

/// The triangles selectFanTriangles keeps, and how.
struct FanSelection {
  std::vector<Triangle> triangles;  ///< the kept ones, in input order, with their orientation
  std::size_t greedy = 0;   ///< kept by the first greedy pass (no two overlap at a shared corner)
  std::size_t filled = 0;   ///< kept by the later passes, to close the gaps the first one left
  std::size_t folded = 0;   ///< dropped because they face none of their corners (folds)
  std::size_t dropped = 0;  ///< input triangles left out (folded ones included)
  std::size_t passes = 0;   ///< greedy passes: the first and the filling ones
  std::size_t rounds = 0;   ///< parallel rounds of all passes
};

/// A near-triangulation out of fan triangles. Every triangle (a, b, c) is seen at each corner
/// where it faces the corner's normal (within 60 degrees, counter-clockwise when projected along
/// it) as the angular sector b-a-c of that corner's tangent plane; at a corner where it does not
/// face, it has no sector. The triangles are ranked by the star points, summed over their
/// corners, that lie strictly inside the circumcircle in the corner's tangent plane (as fanCover
/// counts them, fan_cover.h: the local Delaunay criterion) or clearly above the triangle's plane
/// (elevation over 2.9 degrees seen from the corner: the surface passes outside the triangle, so
/// that of two overlapping triangles the outer one, the one the paper's overlapping fans show, is
/// kept), fewest first; then by the shortest longest
/// edge, then that edge's vertices, then the input index. The first pass keeps, best first,
/// every triangle whose sectors overlap no sector of a kept triangle at the same corner (by more
/// than 1/16384 of a quarter turn): the kept ones then tile each point's tangent plane without
/// overlaps, so that their angles at a point sum to at most a full turn and there are at most
/// about 2 n of them, as in a triangulation. Where they leave part of a point's star uncovered (an
/// arc of the union of all its triangles' sectors wider than 1/1000 of a quarter turn, about 0.1
/// degree), the triangles over that arc become candidates of the next pass, which keeps them by
/// the same rule among themselves (they may overlap the kept ones); passes repeat until no
/// point has a gap (after 64, every candidate is kept at once). Triangles that face none of
/// their corners are dropped. Each pass runs in parallel rounds (a triangle is decided once
/// every better triangle overlapping it is) and gives exactly the sequential greedy result, for
/// any thread count. `positions` and the oriented unit `normals` are those of the triangles'
/// points; `triangles` distinct (fanTriangles'). Throws InputError when the sizes differ or a
/// corner index is out of range.
FanSelection selectFanTriangles(const std::vector<Eigen::Vector3d>& positions,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<Triangle>& triangles,
                                const FanSelectionOptions& options = {});

}  // namespace pf::pointcloud
