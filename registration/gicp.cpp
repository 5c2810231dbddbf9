#include "registration/gicp.h"

#include "registration/nearest.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pf::registration::detail {

namespace {

using Gicp = pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>;

// PCL reports convergence also when it merely ran out of iterations; the iteration count
// tells the two apart.
class CountingGicp : public Gicp {
 public:
  int iterationsDone() const { return nr_iterations_; }
  int iterationLimit() const { return max_iterations_; }
};

// The points moved by `transform`, then centred on `origin` and divided by `unit`.
pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const std::vector<Eigen::Vector3d>& pts,
                                          const std::vector<std::uint32_t>& indices,
                                          const Eigen::Matrix4d& transform,
                                          const Eigen::Vector3d& origin, double unit) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(indices.size());
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = transform.topRightCorner<3, 1>() - origin;
  for (std::uint32_t i : indices) {
    const Eigen::Vector3d p = (r * pts[i] + t) / unit;
    cloud->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  }
  return cloud;
}

}  // namespace

RegistrationResult registerGeneralizedIcp(const pointcloud::PointCloud& source,
                                          const IcpTarget& target, const Eigen::Matrix4d& initial,
                                          const IcpOptions& options, double spacing) {
  const auto& tp = target.cloud().positions;
  // Centre on the target so that single precision keeps the geometry, and measure in target
  // spacings: PCL's GICP is not scale-free. Its covariances are rebuilt with unit tangent
  // variance and gicp_epsilon (0.001) across, and its BFGS stops at absolute gradient
  // tolerances (1e-2); in metres a bunny's millimetre residuals make gradients far below
  // those tolerances long before the optimum (the inner solve stops early, the outer loop
  // creeps and does not converge). In spacings the tangent variance is one spacing squared
  // and the tolerances sit far below the residuals, as in Segal et al.'s setting.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : tp) origin += p;
  origin /= double(tp.size());
  const auto all = strideSample(tp.size(), 0);
  auto targetCloud = toPcl(tp, all, Eigen::Matrix4d::Identity(), origin, spacing);
  auto sourceCloud = toPcl(source.positions, strideSample(source.size(), options.fineSamples),
                           initial, origin, spacing);

  CountingGicp gicp;
  gicp.setInputSource(sourceCloud);
  gicp.setInputTarget(targetCloud);
  gicp.setMaximumIterations(options.maxIterations);
  // PCL's optimiser works on single-precision clouds: changes below about 1e-3 spacings and
  // 1e-4 radians are rounding noise there, so the stopping thresholds are floored at them.
  constexpr double kFloorTranslation = 1e-3;  // spacings
  constexpr double kFloorRotation = 1e-4;     // radians
  gicp.setRotationEpsilon(std::max(options.rotationEpsilon, kFloorRotation));
  gicp.setTransformationEpsilon(std::max(options.translationEpsilon, kFloorTranslation));
  // Correspondence distances in spacings (the unit of the PCL clouds).
  const double finalDistance = options.finalDistance;
  const double initialDistance = std::max(options.initialDistance, options.finalDistance);
  Eigen::Matrix4f g = Eigen::Matrix4f::Identity();
  pcl::PointCloud<pcl::PointXYZ> aligned;
  int iterations = 0;
  bool lastConverged = false;
  for (int stage = 0; stage < options.stages; ++stage) {
    reportProgress(options.progress, "icp", double(stage) / options.stages);
    const double maxDistance =
        options.stages == 1 ? finalDistance
                            : initialDistance * std::pow(finalDistance / initialDistance,
                                                         double(stage) / (options.stages - 1));
    gicp.setMaxCorrespondenceDistance(maxDistance);
    gicp.align(aligned, g);
    iterations += gicp.iterationsDone();
    g = gicp.getFinalTransformation();
    lastConverged = gicp.hasConverged() && gicp.iterationsDone() < gicp.iterationLimit();
  }
  reportProgress(options.progress, "icp", 1.0);

  // Back to model units: x_model = spacing * x_pcl + origin.
  Eigen::Matrix4d toModel = Eigen::Matrix4d::Identity();
  toModel.topLeftCorner<3, 3>() *= spacing;
  toModel.topRightCorner<3, 1>() = origin;
  Eigen::Matrix4d toPclFrame = Eigen::Matrix4d::Identity();
  toPclFrame.topLeftCorner<3, 3>() /= spacing;
  toPclFrame.topRightCorner<3, 1>() = -origin / spacing;
  const Eigen::Matrix4d transform = toModel * g.cast<double>() * toPclFrame * initial;
  RegistrationResult result =
      evaluateRegistration(source, target, transform, finalDistance * spacing, options.threads);
  result.iterations = iterations;
  std::ostringstream why;
  if (!transform.allFinite()) {
    why << "generalized ICP produced a non-finite transform";
  } else if (!lastConverged) {
    why << "generalized ICP: no convergence within " << options.maxIterations
        << " iterations at the final distance";
  } else if (result.fitness < options.minFitness) {
    why << "fitness " << result.fitness << " below " << options.minFitness
        << ": the scans hardly overlap";
  }
  result.reason = why.str();
  result.converged = result.reason.empty();
  if (!transform.allFinite()) result.transform = initial;
  return result;
}

}  // namespace pf::registration::detail
