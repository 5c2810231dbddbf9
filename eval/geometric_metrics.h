#pragma once
// Geometric metrics of a candidate surface (a mesh, or a point cloud) against a reference
// mesh: Chamfer and Hausdorff distances, F-score, normal consistency, and the per-point
// distance of every candidate vertex.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace pf::eval {

/// How to compare.
struct GeometricOptions {
  /// Area-uniform samples drawn from each surface that is a mesh; a candidate without faces
  /// contributes its points instead.
  std::size_t samples = 200000;
  std::uint64_t seed = 1;  ///< of the surface samples
  double fscoreFraction =
      0.005;        ///< F-score threshold as a fraction of the reference's bbox diagonal
  int threads = 0;  ///< 0 = all cores
  ProgressCallback progress;
};

/// The figures. With A the reference samples, B the candidate samples (or points) and
/// d(x, S) the distance from x to surface S (to the nearest point when S is a point cloud):
///   chamfer   = ( mean_{a in A} d(a, B) + mean_{b in B} d(b, A) ) / 2   (mean of both directions,
///               distances not squared, model units);
///   hausdorff = max( max_a d(a, B), max_b d(b, A) );
///   precision = share of b with d(b, A) <= threshold, recall = share of a with d(a, B) <=
///               threshold, fscore = 2 P R / (P + R) (0 when both are 0);
///   normal consistency = mean over both directions of |n_x . n_closest|, where both normals
///               exist (face normals of meshes, the normals of a point cloud).
struct GeometricMetrics {
  double chamfer = 0.0;
  double hausdorff = 0.0;
  double fscore = 0.0;
  double precision = 0.0;
  double recall = 0.0;
  double threshold = 0.0;                 ///< model units
  double candidateToReferenceMean = 0.0;  ///< mean_b d(b, A)
  double referenceToCandidateMean = 0.0;  ///< mean_a d(a, B)
  double candidateToReferenceMax = 0.0;
  double referenceToCandidateMax = 0.0;
  std::optional<double>
      normalConsistency;  ///< nullopt when the candidate has neither faces nor normals
  /// The angle between each candidate sample's normal and the reference's face normal at its
  /// closest point, taken without orientation (acos |n . m|, 0-90 degrees, so that a surface
  /// whose normals point inwards is not counted as wrong): mean and nearest-rank 95th
  /// percentile in degrees; nullopt when the candidate has neither faces nor normals.
  std::optional<double> normalAngleMeanDeg;
  std::optional<double> normalAngleP95Deg;
  /// Unsigned distance of every candidate vertex (a mesh's vertices, a cloud's points) to
  /// the reference surface, model units.
  std::vector<double> vertexDistances;
  std::size_t referenceSamples = 0;
  std::size_t candidateSamples = 0;
};

/// `count` points drawn area-uniformly from the faces of `mesh` (face chosen by area, then
/// uniform barycentric coordinates), with the unit face normals; fixed by `seed`. Throws
/// InputError when the mesh has no faces of positive area.
pointcloud::PointCloud sampleSurface(const pointcloud::TriangleMesh& mesh, std::size_t count,
                                     std::uint64_t seed = 1);

/// Unsigned distances of `points` to the faces of `mesh` (exact point-to-triangle distances
/// over an Embree BVH), model units.
std::vector<double> distancesToMesh(const std::vector<Eigen::Vector3d>& points,
                                    const pointcloud::TriangleMesh& mesh, int threads = 0,
                                    const ProgressCallback& progress = {});

/// Compares `candidate` (its faces may be empty: then its points are the samples) against
/// `reference`. Throws InputError when the reference has no faces or the candidate no points.
GeometricMetrics compareGeometry(const pointcloud::TriangleMesh& reference,
                                 const pointcloud::TriangleMesh& candidate,
                                 const GeometricOptions& options = {});

/// `points` with the float scalar property `distance` (and a copy named `scalar_distance`,
/// the name CloudCompare's command line loads as a scalar field) and colours on a blue (0) to red
/// (>= colourMax) ramp, for MeshLab and CloudCompare; colourMax <= 0 uses the largest
/// distance. `distances` has one entry per point.
pointcloud::PointCloud distanceCloud(const pointcloud::PointCloud& points,
                                     const std::vector<double>& distances, double colourMax = 0.0);

/// A histogram picture (CV_8UC3, `width` x `height`) of `distances` over [0, maxValue]
/// (maxValue <= 0: the largest value) in `bins` bins, values above the range in the last bin,
/// with the range printed under the axis.
cv::Mat distanceHistogram(const std::vector<double>& distances, double maxValue = 0.0,
                          int bins = 64, int width = 640, int height = 360);

}  // namespace pf::eval
