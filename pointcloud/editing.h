#pragma once
// Section 6.1 of Linsen (2001): multiresolution editing. The cloud is reduced to a coarse level
// (Section 5.1), the edit moves the coarse points, and the deleted points are reinserted with
// their detail vectors in local frames (Section 5.2), so that the small details ride along on
// the edited global shape (the bunny of Figure 12 turned into a kangaroo).
//
// An edit is described by a small JSON object (../shared/CLI.md):
//
//   {"transform": [16 numbers, row-major, last row 0 0 0 1],   one of these three kinds
//    "rotation": {"axis": [x, y, z], "origin": [x, y, z], "angle": radians | "angle_deg": deg},
//    "handles": [{"point": [x, y, z], "displacement": [dx, dy, dz], "radius": r}, ...],
//    "region": {"center": [x, y, z], "radius": r} | {"min": [x, y, z], "max": [x, y, z]},
//    "falloff": f}
//
// Exactly one kind is given. Without `region` the whole cloud is edited; `falloff` (default 0,
// model units) is the width of the smooth transition outside the region.

#include "pointcloud/hierarchy.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/reduction.h"

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// The shape of the part of space an edit acts on.
enum class RegionShape {
  Everything,  ///< every point, weight 1
  Sphere,      ///< the ball of `radius` about `center`
  Box,         ///< the axis-aligned box [min, max]
};

/// Where an edit acts, and how it fades out: weight 1 inside the region, falling smoothly
/// (smoothstep, C^1) to 0 over `falloff` model units of distance outside it, 0 beyond.
struct EditRegion {
  RegionShape shape = RegionShape::Everything;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< Sphere: centre, model units
  double radius = 0;                                 ///< Sphere: radius, model units (> 0)
  Eigen::Vector3d min = Eigen::Vector3d::Zero();     ///< Box: lower corner, model units
  Eigen::Vector3d max = Eigen::Vector3d::Zero();     ///< Box: upper corner, model units
  double falloff = 0;                                ///< transition width, model units (>= 0)
};

/// The weight in [0, 1] of the point `p` in `region`.
double regionWeight(const EditRegion& region, const Eigen::Vector3d& p);

/// The kinds of edit.
enum class EditKind {
  Transform,  ///< an affine map x -> A x + t; a point of weight s moves by s (A x + t - x)
  Rotation,   ///< a rotation about an axis; a point of weight s turns by s * angle
  Handles,    ///< free-form: handle points dragged by displacements, neighbours following
};

/// One handle of a free-form edit: points at distance d < radius from `point` move by
/// (1 - (d / radius)^2)^3 * displacement (C^2, exactly `displacement` at the handle), the
/// contributions of several handles add up.
struct EditHandle {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();         ///< model units
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  ///< model units
  double radius = 0;                                       ///< reach, model units (> 0)
};

/// One edit of the coarse level.
struct Edit {
  EditKind kind = EditKind::Transform;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  ///< Transform: affine, last row 0001
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();          ///< Rotation: unit axis
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();         ///< Rotation: a point on the axis
  double angle = 0;                 ///< Rotation: radians, counter-clockwise about `axis`
  std::vector<EditHandle> handles;  ///< Handles
  EditRegion region;                ///< where the edit acts (all kinds)
};

/// Where the edit moves the point `p`.
Eigen::Vector3d applyEdit(const Edit& edit, const Eigen::Vector3d& p);

/// Moves every position by the edits, one after the other, in parallel (`threads` 0 = all).
void applyEdits(const std::vector<Edit>& edits, std::vector<Eigen::Vector3d>& positions,
                int threads = 0);

/// Parses an edit from JSON text (format above). `source` names the text in messages (the
/// file name). Throws InputError "SOURCE: ..." naming the key and what is wrong for invalid
/// JSON, an unknown key, a missing or wrong-typed value, a transform that is not affine, a
/// zero rotation axis, or a radius / falloff that is negative or not finite.
Edit parseEdit(const std::string& json, const std::string& source = "edit");

/// Reads and parses an edit file; InputError naming the file when it cannot be read or parsed.
Edit readEdit(const std::filesystem::path& path);

/// Options of multiresolution editing.
struct EditOptions {
  /// The reduction to the coarse level (Section 5.1; keepFraction is set from the level, and
  /// recordDetails is always on).
  ReductionOptions reduction;
  int threads = 0;            ///< for applying the edits and transforming normals; 0 = all cores
  ProgressCallback progress;  ///< stages "neighbourhoods", "reduction" (from the reduction)
};

/// An edited cloud.
struct EditResult {
  /// Every point of the original cloud, in the original order, at its edited place; normals
  /// (where the input had them) turned by the inverse transpose of the edit's Jacobian at the
  /// point, other attributes unchanged.
  PointCloud cloud;
  std::size_t levelPoints = 0;    ///< points of the level that was edited
  std::size_t movedPoints = 0;    ///< points of that level the edits moved
  double secondsReduction = 0;    ///< reducing to the level (0 when a hierarchy was given)
  double secondsEdit = 0;         ///< applying the edits to the level
  double secondsReinsertion = 0;  ///< reinserting the details
};

/// Multiresolution editing of a hierarchy (Section 6.1): rebuilds the level holding `level`
/// (a fraction of the original points, clamped to the coarse level; 0 = the coarse level),
/// moves its points by `edits` (in order), and reinserts every finer point with its detail
/// vector in the local frame of its (moved) ring. Edits that are the identity give back the
/// original cloud up to rounding; a rigid motion of the whole level moves the result rigidly.
EditResult editHierarchy(const MultiresolutionHierarchy& hierarchy, double level,
                         const std::vector<Edit>& edits, int threads = 0);

/// Multiresolution editing of a cloud: reduces it to `level` (a fraction of its points, in
/// (0, 1]) with details recorded, then editHierarchy. Throws InputError for a level outside
/// (0, 1] and whatever reducePointCloud throws.
EditResult editPointCloud(const PointCloud& cloud, double level, const std::vector<Edit>& edits,
                          const EditOptions& options = {});

}  // namespace pf::pointcloud
