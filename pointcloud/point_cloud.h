#pragma once
// The one point-cloud type of pointfan, and the triangle mesh. Data only: no algorithms here.

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// One named per-point value (a PLY property we do not interpret, e.g. `confidence`,
/// `intensity`, `view_px`, or a value computed by an algorithm, e.g. `distance`).
/// `values` has one entry per point. `plyType` is the PLY type it was read as, or is to be
/// written as ("float", "double", "int", "uchar", ...), so round trips keep the type.
struct ScalarField {
  std::string name;
  std::string plyType = "float";
  std::vector<double> values;
};

/// The range image a scan was taken as: `rows` x `cols` pixels, row-major, row 0 at the
/// bottom (the Stanford convention). `pixelToPoint[row * cols + col]` is the index of the
/// point seen in that pixel, or -1 where the scanner saw nothing.
struct RangeGrid {
  std::int64_t rows = 0;
  std::int64_t cols = 0;
  std::vector<std::int64_t> pixelToPoint;
};

/// A set of points: positions plus optional attributes, each either empty (absent) or with
/// exactly one entry per position.
///
/// Positions are in double precision: survey coordinates of 10^6 m keep sub-micrometre
/// resolution, and algorithms centre their local computations on the point at hand so that
/// nothing is lost far from the origin. Normals and colours are in single precision.
/// `positions` is contiguous (n x 3 doubles, row-major), so it can be viewed without a copy
/// as a NumPy array or an Eigen map.
struct PointCloud {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3f> normals;  ///< unit length where present
  std::vector<Eigen::Vector3f> colors;   ///< RGB in [0, 1]
  std::vector<ScalarField> scalars;      ///< per-point scalars, each of size()
  std::optional<RangeGrid> rangeGrid;    ///< the scan's pixel grid, where it came as a range image
  /// Per point: which scan it came from (index into `scanners`); empty when not merged.
  std::vector<std::uint32_t> scanIds;
  /// Scanner (viewpoint) position of each scan in this cloud's frame; with `scanIds` empty
  /// and one entry here, every point was seen from it.
  std::vector<Eigen::Vector3d> scanners;

  std::size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool hasNormals() const { return !positions.empty() && normals.size() == positions.size(); }
  bool hasColors() const { return !positions.empty() && colors.size() == positions.size(); }
  bool hasScanIds() const { return !positions.empty() && scanIds.size() == positions.size(); }

  /// The scalar field called `name`, or nullptr.
  const ScalarField* scalar(const std::string& name) const;
  ScalarField* scalar(const std::string& name);
};

/// A triangle: three indices into the vertices, counter-clockwise seen from the outside
/// (the side the vertex normals point to).
using Triangle = std::array<std::uint32_t, 3>;

/// A triangle mesh: vertices (a PointCloud, so with the same optional per-vertex normals,
/// colours and scalars) and faces.
struct TriangleMesh {
  PointCloud vertices;
  std::vector<Triangle> faces;
};

/// Axis-aligned bounding box of the positions; min > max (empty box) for an empty cloud.
struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(1.0);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-1.0);
  bool empty() const { return (min.array() > max.array()).any(); }
  Eigen::Vector3d diagonal() const { return empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(max - min); }
};

/// The bounding box of `positions`.
BoundingBox boundingBox(const std::vector<Eigen::Vector3d>& positions);

/// Keeps the points whose `keep[i]` is true, with all their attributes (normals, colours,
/// scalars, scan ids); the range grid is remapped (pixels of dropped points become -1).
/// `keep.size()` must equal `cloud.size()`.
PointCloud selectPoints(const PointCloud& cloud, const std::vector<bool>& keep);

/// Checks the attribute sizes against the positions; throws std::invalid_argument naming
/// the attribute when one has neither 0 nor size() entries.
void checkConsistent(const PointCloud& cloud);

}  // namespace pf::pointcloud
