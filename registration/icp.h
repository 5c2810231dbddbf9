#pragma once
// Pairwise rigid registration of two scans: iterative closest points (Chen & Medioni 1992
// point-to-plane; Segal et al. 2009 generalized ICP), coarse to fine.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace pf::registration {

/// Which ICP error is minimised.
enum class IcpMethod {
  PointToPlane,  ///< sum of squared distances to the target's tangent planes (linearised, LLS)
  Generalized,   ///< plane-to-plane (PCL's GeneralizedIterativeClosestPoint)
};

/// Options of registerIcp. Distances are given in point spacings of the target, so the same
/// options fit a bunny in metres and a building in millimetres.
struct IcpOptions {
  IcpMethod method = IcpMethod::PointToPlane;
  double spacing = 0.0;  ///< target point spacing, model units; 0 = measured (median NN distance)
  double initialDistance = 40.0;     ///< max correspondence distance of the first stage, spacings
  double finalDistance = 3.0;        ///< max correspondence distance of the last stage, spacings;
                                     ///< RMSE, fitness and information are measured at it
  int stages = 4;                    ///< distances shrink geometrically from initial to final
  int maxIterations = 30;            ///< per stage
  double rotationEpsilon = 1e-5;     ///< convergence: rotation change of one iteration, radians
  double translationEpsilon = 1e-3;  ///< convergence: translation change of one iteration, spacings
  /// The stages before the last only have to bring the scans within reach of the next one:
  /// they stop at these looser thresholds (radians, spacings).
  double stageRotationEpsilon = 1e-3;
  double stageTranslationEpsilon = 0.02;
  std::size_t coarseSamples = 3000;  ///< source points used in all stages but the last (0 = all)
  std::size_t fineSamples = 12000;   ///< source points used in the last stage (0 = all)
  double maxNormalAngle = 1.05;      ///< reject pairs whose normals differ more, radians
  /// The normals of both scans face their own scanners (as scanNormals orients them), so a
  /// surface seen by both has the same normal in both and pairs whose normals point apart
  /// (front against back of a thin part, e.g. an ear seen from opposite sides) are wrong.
  /// false compares unsigned normals (for clouds whose normals are not so oriented).
  bool orientedNormals = true;
  /// Reject pairs whose target point lies on the border of the target's range grid
  /// (scanBoundary): a source point beyond the overlap finds its nearest target point there
  /// and would pull the scans apart (Turk & Levoy 1994). No effect on targets without a grid.
  bool rejectBoundary = true;
  double medianFactor = 3.0;  ///< reject pairs farther than this × the median pair distance
                              ///< (never below finalDistance)
  double minFitness = 0.05;   ///< a smaller fitness means the scans do not overlap: not converged
  int threads = 0;            ///< 0 = all cores
  ProgressCallback progress;
};

/// What a registration found (as Open3D's RegistrationResult).
///
/// - `transform` maps source-frame points into the target frame.
/// - `inlierRmse`: over the inlier correspondences — every source point whose nearest target
///   point lies within `maxCorrespondenceDistance` after the final transform — the square
///   root of the mean squared point-to-point distance to that nearest target point (model
///   units). 0 when there are no inliers.
/// - `fitness`: inliers / number of source points (all of them, not the subsample), in [0, 1].
/// - `converged` is true exactly when, in the last (finest) stage, one iteration changed the
///   transform by less than rotationEpsilon and translationEpsilon (the stopping criterion)
///   and the fitness is at least minFitness; otherwise `reason` says which condition failed.
///   For Generalized the criterion is PCL's (every rotation-matrix entry and every
///   translation entry changed by less than the epsilons, floored at 1e-4 and 1e-3 spacings
///   because its optimiser runs in single precision) met before maxIterations.
/// - `information`: sum of J^T J of the point-to-plane residuals of the inliers, with J the
///   derivative with respect to a small motion (rotation vector, translation) applied in the
///   target frame; the weight of a pose-graph edge.
struct RegistrationResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  double inlierRmse = 0.0;
  double fitness = 0.0;
  std::size_t inliers = 0;
  int iterations = 0;  ///< over all stages
  bool converged = false;
  std::string reason;                      ///< empty when converged
  double maxCorrespondenceDistance = 0.0;  ///< model units
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

/// A target prepared once and registered against many times: its points, normals (the
/// cloud's own, else scanNormals), spacing and kd-tree.
class IcpTarget {
 public:
  /// `spacing` in model units; 0 = measured. Throws InputError for an empty cloud.
  explicit IcpTarget(const pointcloud::PointCloud& cloud, double spacing = 0.0);
  ~IcpTarget();
  IcpTarget(IcpTarget&&) noexcept;
  IcpTarget& operator=(IcpTarget&&) noexcept;

  const pointcloud::PointCloud& cloud() const;
  double spacing() const;  ///< model units (0 when the cloud has fewer than two distinct points)
  /// Per point, 1 on the border of the range grid (scanBoundary); empty without a grid.
  const std::vector<std::uint8_t>& boundary() const;
  /// The nearest target point to `query` within `maxDistance`: false when there is none.
  bool nearest(const Eigen::Vector3d& query, double maxDistance, std::uint32_t& index,
               double& squaredDistance) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// RMSE, fitness, inliers and information (as defined for RegistrationResult) of `source`
/// moved by `transform` onto `target`, using every source point.
RegistrationResult evaluateRegistration(const pointcloud::PointCloud& source,
                                        const IcpTarget& target, const Eigen::Matrix4d& transform,
                                        double maxCorrespondenceDistance, int threads = 0);

/// Registers `source` onto `target` starting from `initial` (source frame → target frame).
/// Point-to-plane: each iteration pairs the (subsampled) source points with their nearest
/// target points within the stage's distance, rejects pairs whose normals disagree, whose
/// target point is on the target's grid border, or whose distance exceeds medianFactor × the
/// median, and solves the linearised point-to-plane
/// least squares (Low 2004) for a small motion. Deterministic whatever the thread count.
/// Throws InputError for an empty source or a target with no spacing; failing to register
/// is not an exception (converged = false, reason).
RegistrationResult registerIcp(const pointcloud::PointCloud& source, const IcpTarget& target,
                               const Eigen::Matrix4d& initial, const IcpOptions& options = {});

/// registerIcp with a target prepared for this call only.
RegistrationResult registerIcp(const pointcloud::PointCloud& source,
                               const pointcloud::PointCloud& target, const Eigen::Matrix4d& initial,
                               const IcpOptions& options = {});

/// Rotation angle (radians) and translation length (model units) of a rigid transform.
double rotationAngle(const Eigen::Matrix4d& transform);
double translationLength(const Eigen::Matrix4d& transform);

}  // namespace pf::registration
