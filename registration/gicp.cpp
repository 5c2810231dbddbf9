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

pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const std::vector<Eigen::Vector3d>& pts,
                                          const std::vector<std::uint32_t>& indices,
                                          const Eigen::Matrix4d& transform,
                                          const Eigen::Vector3d& origin) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(indices.size());
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = transform.topRightCorner<3, 1>() - origin;
  for (std::uint32_t i : indices) {
    const Eigen::Vector3d p = r * pts[i] + t;
    cloud->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  }
  return cloud;
}

}  // namespace

RegistrationResult registerGeneralizedIcp(const pointcloud::PointCloud& source,
                                          const IcpTarget& target, const Eigen::Matrix4d& initial,
                                          const IcpOptions& options, double spacing) {
  const auto& tp = target.cloud().positions;
  // Centre on the target so that single precision keeps the geometry.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : tp) origin += p;
  origin /= double(tp.size());
  const auto all = strideSample(tp.size(), 0);
  auto targetCloud = toPcl(tp, all, Eigen::Matrix4d::Identity(), origin);
  auto sourceCloud = toPcl(source.positions, strideSample(source.size(), options.fineSamples),
                           initial, origin);

  CountingGicp gicp;
  gicp.setInputSource(sourceCloud);
  gicp.setInputTarget(targetCloud);
  gicp.setMaximumIterations(options.maxIterations);
  // PCL's optimiser works on single-precision clouds: changes below about 1e-3 spacings and
  // 1e-4 radians are rounding noise there, so the stopping thresholds are floored at them.
  constexpr double kFloorTranslation = 1e-3;  // spacings
  constexpr double kFloorRotation = 1e-4;     // radians
  gicp.setRotationEpsilon(std::max(options.rotationEpsilon, kFloorRotation));
  gicp.setTransformationEpsilon(std::max(options.translationEpsilon, kFloorTranslation) * spacing);
  const double finalDistance = options.finalDistance * spacing;
  const double initialDistance = std::max(options.initialDistance, options.finalDistance) * spacing;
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

  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift.topRightCorner<3, 1>() = -origin;
  const Eigen::Matrix4d transform = shift.inverse() * g.cast<double>() * shift * initial;
  RegistrationResult result =
      evaluateRegistration(source, target, transform, finalDistance, options.threads);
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
