#include "bench/registration/peers.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GlobalOptimization.h>
#include <open3d/pipelines/registration/PoseGraph.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

namespace pf::bench {

namespace {

namespace reg = open3d::pipelines::registration;

open3d::geometry::PointCloud toOpen3d(const PeerCloud& c, double voxel) {
  open3d::geometry::PointCloud out;
  out.points_ = c.positions;
  out.normals_ = c.normals;
  if (voxel <= 0) return out;
  auto down = out.VoxelDownSample(voxel);
  down->NormalizeNormals();
  return *down;
}

Eigen::Matrix4d icp(const open3d::geometry::PointCloud& source,
                    const open3d::geometry::PointCloud& target, const Eigen::Matrix4d& initial,
                    const Schedule& schedule, double* fitness = nullptr) {
  Eigen::Matrix4d t = initial;
  for (double d : schedule.distances) {
    const auto r =
        reg::RegistrationICP(source, target, d, t, reg::TransformationEstimationPointToPlane(),
                             reg::ICPConvergenceCriteria(1e-6, 1e-6, schedule.iterations));
    t = r.transformation_;
    if (fitness) *fitness = r.fitness_;
  }
  return t;
}

}  // namespace

Eigen::Matrix4d open3dPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                   const Eigen::Matrix4d& initial, const Schedule& schedule) {
  return icp(toOpen3d(source, schedule.voxel), toOpen3d(target, schedule.voxel), initial, schedule);
}

std::vector<Eigen::Matrix4d> open3dMultiway(const std::vector<PeerCloud>& scans,
                                            const std::vector<Eigen::Matrix4d>& initial,
                                            const std::vector<std::pair<int, int>>& pairs,
                                            const Schedule& schedule, double finalDistance,
                                            const MultiwayOptions& options) {
  std::vector<open3d::geometry::PointCloud> clouds;
  for (const auto& s : scans) clouds.push_back(toOpen3d(s, schedule.voxel));
  reg::PoseGraph graph;
  for (const auto& p : initial) graph.nodes_.emplace_back(p);
  for (const auto& [s, t] : pairs) {
    const Eigen::Matrix4d init = initial[t].inverse() * initial[s];
    double fitness = 0;
    const Eigen::Matrix4d rel = icp(clouds[s], clouds[t], init, schedule, &fitness);
    if (fitness < options.minFitness) continue;
    const Eigen::Matrix6d info =
        reg::GetInformationMatrixFromPointClouds(clouds[s], clouds[t], finalDistance, rel);
    // Open3D's recipe: neighbours in sequence are odometry edges, the rest loop closures.
    const bool uncertain = options.allUncertain || (t != s + 1 && s != t + 1);
    graph.edges_.emplace_back(s, t, rel, info, uncertain);
  }
  reg::GlobalOptimization(graph, reg::GlobalOptimizationLevenbergMarquardt(),
                          reg::GlobalOptimizationConvergenceCriteria(),
                          reg::GlobalOptimizationOption(finalDistance, 0.25, 1.0, 0));
  std::vector<Eigen::Matrix4d> poses;
  for (const auto& n : graph.nodes_) poses.push_back(n.pose_);
  return poses;
}

}  // namespace pf::bench
