#include "bench/registration/peers.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/default_convergence_criteria.h>
#include <pcl/registration/icp.h>

#include <cmath>
#include <memory>

namespace pf::bench {

namespace {

pcl::PointCloud<pcl::PointNormal>::Ptr toPcl(const PeerCloud& c, const Eigen::Vector3d& origin) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  out->resize(c.positions.size());
  for (std::size_t i = 0; i < c.positions.size(); ++i) {
    auto& p = (*out)[i];
    const Eigen::Vector3d q = c.positions[i] - origin;
    p.x = float(q.x());
    p.y = float(q.y());
    p.z = float(q.z());
    p.normal_x = float(c.normals[i].x());
    p.normal_y = float(c.normals[i].y());
    p.normal_z = float(c.normals[i].z());
  }
  return out;
}

pcl::PointCloud<pcl::PointNormal>::Ptr downsampled(pcl::PointCloud<pcl::PointNormal>::Ptr cloud,
                                                   double voxel) {
  if (voxel <= 0) return cloud;
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(float(voxel), float(voxel), float(voxel));
  auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  grid.filter(*out);
  for (auto& p : *out) {  // averaged normals, back to unit length
    const Eigen::Vector3f n = p.getNormalVector3fMap();
    if (n.norm() > 0) p.getNormalVector3fMap() = n.normalized();
  }
  return out;
}

// Open3D's stopping rule (peers.h Schedule) in PCL's convergence hook. PCL's own criteria
// (DefaultConvergenceCriteria) are in other terms: setTransformationEpsilon bounds the squared
// translation of one iteration's increment (and 1 - epsilon its rotation's cosine),
// setEuclideanFitnessEpsilon the relative change of the correspondences' mean squared error,
// and an absolute MSE change of 1e-12 (model units squared) always applies. Open3D has neither
// an increment criterion nor a relative one, so none of PCL's is used: this replaces them all.
// hasConverged runs after PCL's iteration k (k = nr_iterations_) has estimated and applied its
// update; the correspondences it sees are those that update was estimated from, i.e. of the
// transform after k - 1 updates. Comparing them with the previous iteration's is Open3D's
// test of the fitness and RMSE before and after one update, one iteration later: PCL computes
// at most one update more than Open3D on the same sequence. PCL's correspondence distances
// are squared (nearestKSearch), so the RMSE is the square root of their mean, as Open3D's
// inlier_rmse; the fitness is matched points over source points, as Open3D's.
class Open3dRule : public pcl::registration::DefaultConvergenceCriteria<float> {
 public:
  Open3dRule(const int& iterations, const Matrix4& transform,
             const pcl::Correspondences& correspondences, const Schedule& schedule)
      : DefaultConvergenceCriteria(iterations, transform, correspondences), schedule_(schedule) {}

  /// Source points of the stage (the fitness's denominator), before align.
  void startStage(std::size_t sourcePoints) {
    sourcePoints_ = sourcePoints;
    previous_ = false;
  }

  bool hasConverged() override {
    double sum = 0;
    for (const auto& c : correspondences_) sum += double(c.distance);
    const std::size_t n = correspondences_.size();
    const double rmse = n > 0 ? std::sqrt(sum / double(n)) : 0.0;
    const double fitness = sourcePoints_ > 0 ? double(n) / double(sourcePoints_) : 0.0;
    const bool same = previous_ && std::abs(fitness - fitness_) < schedule_.fitnessChange &&
                      std::abs(rmse - rmse_) < schedule_.rmseChange;
    previous_ = true;
    fitness_ = fitness;
    rmse_ = rmse;
    if (same) {
      convergence_state_ = CONVERGENCE_CRITERIA_REL_MSE;
      return true;
    }
    if (iterations_ >= max_iterations_) {
      convergence_state_ = CONVERGENCE_CRITERIA_ITERATIONS;
      return true;
    }
    convergence_state_ = CONVERGENCE_CRITERIA_NOT_CONVERGED;
    return false;
  }

 private:
  const Schedule& schedule_;
  std::size_t sourcePoints_ = 0;
  bool previous_ = false;
  double fitness_ = 0, rmse_ = 0;
};

// PCL's point-to-plane ICP with Open3dRule in place of its default criteria (the member is
// protected, so only a subclass can replace it), and its iteration count exposed.
class Icp : public pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> {
 public:
  explicit Icp(const Schedule& schedule) {
    rule_ =
        std::make_shared<Open3dRule>(nr_iterations_, transformation_, *correspondences_, schedule);
    convergence_criteria_ = rule_;
  }
  Open3dRule& rule() { return *rule_; }
  int iterations() const { return nr_iterations_; }

 private:
  std::shared_ptr<Open3dRule> rule_;
};

}  // namespace

PeerIcpResult pclPointToPlane(const PeerCloud& source, const PeerCloud& target,
                              const Eigen::Matrix4d& initial, const Schedule& schedule) {
  // Both clouds centred on the target's first point, for single precision.
  const Eigen::Vector3d origin = target.positions.front();
  PeerCloud moved = source;
  for (std::size_t i = 0; i < moved.positions.size(); ++i) {
    moved.positions[i] =
        initial.topLeftCorner<3, 3>() * source.positions[i] + initial.topRightCorner<3, 1>();
    moved.normals[i] = initial.topLeftCorner<3, 3>() * source.normals[i];
  }
  Icp icp(schedule);
  const auto sourceCloud = downsampled(toPcl(moved, origin), schedule.voxel);
  icp.setInputSource(sourceCloud);
  icp.setInputTarget(downsampled(toPcl(target, origin), schedule.voxel));
  Eigen::Matrix4f g = Eigen::Matrix4f::Identity();
  pcl::PointCloud<pcl::PointNormal> aligned;
  PeerIcpResult result;
  for (double d : schedule.distances) {
    icp.setMaxCorrespondenceDistance(d);
    icp.setMaximumIterations(schedule.iterations);  // the cap Open3dRule reads
    icp.rule().startStage(sourceCloud->size());
    icp.align(aligned, g);
    g = icp.getFinalTransformation();
    result.iterations.push_back(icp.iterations());
    const auto state = icp.rule().getConvergenceState();
    result.stopped.push_back(state == Open3dRule::CONVERGENCE_CRITERIA_REL_MSE      ? "converged"
                             : state == Open3dRule::CONVERGENCE_CRITERIA_ITERATIONS ? "iterations"
                                                                                    : "failed");
  }
  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift.topRightCorner<3, 1>() = -origin;
  result.transform = shift.inverse() * g.cast<double>() * shift * initial;
  return result;
}

}  // namespace pf::bench
