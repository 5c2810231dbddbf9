#pragma once
// Fans near a triangulation: the deduplicated fan triangles of Linsen (2001), Section 3,
// without those whose area better fan triangles already cover (the quad whose two diagonals
// both have their pair of triangles, above all), so that the rendered surface stays the same.

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// Options of fanCover.
struct FanCoverOptions {
  int threads = 0;  ///< 0 = all cores; the result does not depend on it
};

/// The triangles fanCover keeps, and what it dropped.
struct FanCover {
  std::vector<Triangle> triangles;  ///< the kept ones, in input order, with their orientation
  std::size_t dropped = 0;          ///< input triangles left out
  /// Of the dropped: covered at one corner by exactly two better triangles, one over each of
  /// its edges there (the quad with both diagonals, whose other pair was kept).
  std::size_t droppedByTwo = 0;
  /// Of the dropped: smallest angle under 10 degrees (slivers).
  std::size_t droppedSlivers = 0;
};

/// Drops the fan triangles that are geometrically redundant: whose area, seen from one of their
/// corners, lies inside better triangles that share that corner. The order ("better") is a
/// local Delaunay criterion first: the fewer points of the corners' stars (the vertices of the
/// triangles at that corner) strictly inside the triangle's circumcircle, in each corner's
/// tangent plane (within 1 % of the radius counts as on the circle), the better; then the
/// shorter longest edge; then that edge's vertex indices; then the input index, so that of a
/// quad with both diagonals the pair over the Delaunay (or shorter) diagonal is kept and the
/// other pair dropped. A triangle t = (a, b, c) is covered at a when, projected along a's
/// normal, the angular sector b-a-c is the union of the sectors of better triangles (a, u, v)
/// whose far edge u-v lies beyond (or on) the line b-c inside it, and both t and those
/// triangles face within 60 degrees of a's normal. Since a dropped triangle's cover consists
/// of better triangles, which are kept or again covered by better ones, the kept triangles
/// cover what all covered. The best triangle at every point is kept, so no point loses all of
/// its triangles. Each decision reads only the triangles at the corners of the triangle and at
/// their stars' points, in parallel. `positions` and the oriented `normals` (unit) are those of
/// the triangles' points; `triangles` are distinct (fanTriangles'). O(sum of squared star
/// sizes). Throws InputError when the sizes differ or a corner index is out of range.
FanCover fanCover(const std::vector<Eigen::Vector3d>& positions,
                  const std::vector<Eigen::Vector3f>& normals,
                  const std::vector<Triangle>& triangles, const FanCoverOptions& options = {});

}  // namespace pf::pointcloud
