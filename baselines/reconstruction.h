#pragma once
// Mesh reconstruction baselines: the methods the paper's Table 1 compares point-cloud
// visualisation with (Linsen 2001, Section 1 and Table 1: "Delaunay tetrahedrization" and the
// surfaces extracted from it), plus the usual modern peers. Every method is a call into CGAL,
// PCL or Open3D behind this one interface; no third-party type appears here.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "pointcloud/range_image.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pf::baselines {

/// The reconstruction methods.
enum class Method {
  CgalDelaunay,  ///< "cgal-delaunay": CGAL Delaunay_triangulation_3 +
                 ///< Advancing_front_surface_reconstruction (Cohen-Steiner & Da 2004)
  CgalAlpha,    ///< "cgal-alpha": CGAL Alpha_shape_3, REGULARIZED, boundary facets at an alpha tied
                ///< to the spacing
  CgalPoisson,  ///< "cgal-poisson": CGAL Poisson_reconstruction_function + make_surface_mesh
                ///< (Kazhdan et al. 2006)
  PclGp3,       ///< "pcl-gp3": PCL GreedyProjectionTriangulation (Marton et al. 2009)
  PclHoppe,    ///< "pcl-hoppe": PCL MarchingCubesHoppe, signed distance to tangent planes (Hoppe et
               ///< al. 1992)
  Open3dBpa,   ///< "open3d-bpa": Open3D ball pivoting (Bernardini et al. 1999)
  Open3dTsdf,  ///< "open3d-tsdf": Open3D ScalableTSDFVolume over range images (Curless & Levoy
               ///< 1996)
};

/// All methods, in the order above.
const std::vector<Method>& allMethods();

/// The command-line name of `method` ("cgal-delaunay", ...).
std::string methodName(Method method);

/// The method called `name`; throws InputError listing the valid names.
Method parseMethod(const std::string& name);

/// Whether the method needs oriented normals (taken from the input, else computed).
bool methodNeedsNormals(Method method);

/// The two settings every method is measured at (optionsFor fills the fields they decide).
enum class Settings {
  /// The library's documented defaults: what a user gets by calling it plainly. Where a
  /// parameter has no default (a length the user must give: pcl-gp3's search radius,
  /// open3d-bpa's radii, open3d-tsdf's voxel), the matched value is used and the result says so.
  Defaults,
  /// Output resolution comparable to the input's spacing s: every length tied to s.
  Matched,
};

/// "defaults" or "matched".
std::string settingsName(Settings settings);

/// The settings called `name`; throws InputError naming the valid ones.
Settings parseSettings(const std::string& name);

/// How cgal-alpha chooses alpha when no radius is given.
enum class AlphaRule {
  /// CGAL's automatic choice, `find_optimal_alpha(1)`: the smallest alpha whose shape has
  /// every point on its boundary or inside and one solid component (a filled solid on scans).
  OptimalOneComponent,
  /// The smallest whole multiple of s whose shape covers the points (see cgal_alpha.cpp).
  CoveringMultiple,
};

/// Options of reconstruct and reconstructFromRangeImages. Every length is in model units; a
/// length left at 0 is derived from the point spacing s (median nearest-neighbour distance)
/// and the value used is recorded in ReconstructionResult::parameters. The defaults here are
/// the matched settings; optionsFor(Settings::Defaults) gives the libraries' own.
struct ReconstructionOptions {
  Settings settings = Settings::Matched;  ///< recorded in the result; optionsFor sets the rest
  double spacing =
      0;  ///< s, model units; 0 = median distance of each point to its nearest neighbour

  // Normals (cgal-poisson, pcl-gp3, pcl-hoppe, open3d-bpa).
  bool recomputeNormals = false;  ///< compute normals even when the input has them
  int normalK = 12;  ///< neighbours per point for computeOrientedNormals (Linsen Section 3)

  // cgal-delaunay: advancing front parameters (CGAL's defaults).
  double afsRadiusRatioBound =
      5.0;                ///< candidate triangles with a larger radius ratio are discarded
  double afsBeta = 0.52;  ///< half the wedge angle, radians

  // cgal-alpha.
  double alphaRadius = 0;          ///< alpha-ball radius, model units; 0 = alphaRadiusSpacings * s
  double alphaRadiusSpacings = 0;  ///< alpha-ball radius in spacings; 0 = chosen by alphaRule
  AlphaRule alphaRule = AlphaRule::CoveringMultiple;  ///< when neither length is given

  // cgal-poisson (criteria of make_surface_mesh, CGAL's names).
  double poissonAngleDeg = 20.0;  ///< smallest facet angle, degrees
  double poissonRadiusSpacings =
      1.0;  ///< largest Delaunay-ball radius in spacings (CGAL default 30: coarse)
  double poissonDistanceSpacings =
      0.25;  ///< largest surface distance in spacings (CGAL default 0.375)
  /// The spacing the criteria are measured in: CGAL's recipe, compute_average_spacing over 6
  /// neighbours (true), or s (false).
  bool poissonCgalSpacing = false;

  // pcl-gp3.
  double gp3SearchRadius = 0;           ///< longest edge, model units; 0 = gp3RadiusSpacings * s
  double gp3RadiusSpacings = 4.0;       ///< see gp3SearchRadius
  double gp3Mu = 2.5;                   ///< neighbours within mu times the local nearest distance
  int gp3MaxNeighbours = 100;           ///< neighbours searched per point
  double gp3MaxSurfaceAngleDeg = 45.0;  ///< normals deviating more are not connected, degrees
  double gp3MinAngleDeg = 10.0;         ///< smallest triangle angle, degrees
  double gp3MaxAngleDeg = 120.0;        ///< largest triangle angle, degrees
  /// PCL's setNormalConsistency and setConsistentVertexOrdering: trust the normals' orientation
  /// (they are consistent: input or computeOrientedNormals); PCL's default and tutorial: false.
  bool gp3NormalConsistency = true;

  // pcl-hoppe.
  int hoppeGrid = 0;      ///< grid nodes per axis (PCL's default 32); 0 = from the voxel edge
  double hoppeVoxel = 0;  ///< voxel edge, model units; 0 = hoppeVoxelSpacings * s
  double hoppeVoxelSpacings = 1.5;  ///< see hoppeVoxel
  double hoppeIgnoreVoxels =
      3.0;  ///< grid values farther than this many voxels from every point are left out (0 = none)
  double hoppeExtendGrid = 0.05;  ///< grid margin around the bounding box, fraction of its size
  /// Widen the margin so that no point lies in the outermost grid layer, which PCL's marching
  /// cubes never contours (PCL's default: no margin).
  bool hoppeKeepMargin = true;

  // open3d-bpa.
  std::vector<double>
      bpaRadii;  ///< ball radii, model units; empty = bpaRadiusSpacings * s * {1, 2, 4}
  double bpaRadiusSpacings = 1.5;  ///< see bpaRadii

  // open3d-tsdf.
  double tsdfVoxel =
      0;  ///< voxel edge, model units; 0 = tsdfVoxelSpacings * s (s: median over the scans)
  double tsdfVoxelSpacings = 1.0;     ///< see tsdfVoxel
  double tsdfTruncationVoxels = 4.0;  ///< signed-distance truncation, voxels
  /// Every how many pixels a depth image is read to allocate volume units (Open3D's default 4
  /// can miss units on small images).
  int tsdfDepthStride = 1;
  bool tsdfLargestComponentOnly =
      true;  ///< drop the small pieces TSDF leaves behind the observed surface

  std::uint64_t seed = 1;  ///< seeds the random choices (CGAL's surface mesher): runs repeat
  int threads = 0;         ///< 0 = all cores (used where the library takes a thread count)
  ProgressCallback progress;
};

/// The options of `settings`: Matched gives the struct's own defaults; Defaults the libraries'
/// (cgal-delaunay: radius ratio 5, beta 0.52, as at Matched; cgal-alpha: find_optimal_alpha(1);
/// cgal-poisson: sm_radius 30, sm_distance 0.375 in CGAL's average spacing over 6 neighbours;
/// pcl-gp3: the tutorial's parameters, normal consistency off; pcl-hoppe: PCL's 32^3 grid, no
/// margin, every node evaluated; open3d-tsdf: depth sampling stride 4). The lengths without a
/// library default (pcl-gp3's radius, open3d-bpa's radii, open3d-tsdf's voxel and truncation)
/// keep their matched values at both.
ReconstructionOptions optionsFor(Settings settings);

/// What a reconstruction produced and how.
struct ReconstructionResult {
  Method method = Method::CgalDelaunay;
  /// The surface: faces counter-clockwise seen from outside (outward on closed surfaces; on
  /// open ones the side the input normals point to, else away from the piece's centroid).
  /// Unreferenced and duplicate vertices are removed. Never empty: an empty result throws.
  pointcloud::TriangleMesh mesh;
  std::size_t points = 0;  ///< input points used (after exact duplicates were removed)
  std::size_t duplicatesRemoved = 0;
  /// Every number the run depended on (spacing, radii, alpha, criteria, grid sizes, seed...).
  std::map<std::string, double> parameters;
  /// Every non-numeric choice ("normals": "input" | "computed", ...).
  std::map<std::string, std::string> choices;
  /// Seconds per step ("normals", "delaunay", "advancing_front", "poisson", ...), and the
  /// accounts a comparison needs: "library" (the library's own calls, the sum of the method's
  /// steps), "conversion" (to and from the library's types), "spacing", "normals" (ours, when
  /// computed), "cleanup" (mesh_repair and orientation).
  std::map<std::string, double> seconds;
  std::vector<std::string> warnings;
};

/// A method ran but did not produce a surface (solver failure, empty output).
class ReconstructionFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reconstructs a triangle mesh from `cloud` with `method` (not Open3dTsdf, which takes range
/// images: reconstructFromRangeImages). Exact duplicate positions are merged first. Throws
/// InputError for fewer than 10 distinct points, non-finite coordinates, collinear points,
/// coplanar points for the volumetric methods (all but pcl-gp3 and open3d-bpa) and bad
/// options; ReconstructionFailed when the method yields no surface; Cancelled when
/// `options.progress` asks to stop (between steps: library calls cannot be interrupted).
ReconstructionResult reconstruct(const pointcloud::PointCloud& cloud, Method method,
                                 const ReconstructionOptions& options = {});

/// One range scan: points in the scanner's frame with their pixel grid, the pose taking them
/// to the common frame, and the camera's intrinsics when known. The scanner looks along -z
/// (pointcloud/range_image.h) or +z (Open3D's camera frame); which one is told by the side
/// the points lie on.
struct RangeScan {
  pointcloud::PointCloud cloud;  ///< scanner frame; rangeGrid gives width (cols) and height (rows)
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  ///< scan -> common frame
  /// Pinhole intrinsics (pointcloud/range_image.h); absent for the real Stanford scans.
  std::optional<pointcloud::PinholeIntrinsics> intrinsics;
  std::string name;  ///< file name, for messages
};

/// Reads the scans of a Stanford `.conf` file with pointcloud::readConf (the one reader:
/// `bmesh FILE tx ty tz qx qy qz qw`, FILE relative to the .conf's folder, p -> R(q)^T p + t,
/// scalar-last quaternion; `camera` and `mesh` lines ignored), each scan with readFile.
/// Intrinsics are read from a PLY comment `pointfan_pinhole fx fy cx cy` (width and height
/// from the range grid; pointcloud::findPinhole). Throws InputError as readConf does ("CONF:LINE:
/// ..." for a malformed line) and as readFile does for a missing or unreadable scan.
std::vector<RangeScan> readRangeScans(const std::filesystem::path& conf,
                                      const ProgressCallback& progress = {});

/// The scans' points in the common frame, one cloud (scanIds and scanners set).
pointcloud::PointCloud mergeRangeScans(const std::vector<RangeScan>& scans);

/// open3d-tsdf: integrates the scans' depth images (each point's depth splatted to the pixel
/// it projects to with the scan's intrinsics) into an Open3D ScalableTSDFVolume and extracts
/// its zero level set by marching cubes. Throws InputError when a scan has no intrinsics (the
/// real Stanford scans: their cylindrical Cyberware geometry is not a pinhole), no points,
/// or intrinsics that are not positive.
ReconstructionResult reconstructFromRangeImages(const std::vector<RangeScan>& scans,
                                                const ReconstructionOptions& options = {});

/// Median distance from each point to its nearest other point (pointcloud::KnnIndex); 0 for
/// fewer than two points. Exact duplicates count as distance 0.
double medianSpacing(const std::vector<Eigen::Vector3d>& positions);

}  // namespace pf::baselines
