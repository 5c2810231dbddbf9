#pragma once
// The peer implementations the registration benchmark measures against, behind plain Eigen
// types so that PCL and Open3D each stay in their own translation unit.

#include <Eigen/Core>

#include <utility>
#include <vector>

namespace pf::bench {

/// A scan for the peers: positions and unit normals, in its own frame.
struct PeerCloud {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;
};

/// The coarse-to-fine schedule every ICP in the benchmark gets: max correspondence distances
/// (model units) with an iteration limit per stage.
struct Schedule {
  std::vector<double> distances;
  int iterations = 30;
};

/// PCL's IterativeClosestPointWithNormals (point-to-plane LLS), stage after stage.
Eigen::Matrix4d pclPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Open3D's RegistrationICP with TransformationEstimationPointToPlane, stage after stage.
Eigen::Matrix4d open3dPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                   const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Open3D's multiway registration (its tutorial's recipe): pairwise point-to-plane ICP on
/// `pairs` (source, target) from the initial poses, a PoseGraph with the ICP information
/// matrices, GlobalOptimization (Levenberg-Marquardt, reference node 0). Returns the poses.
std::vector<Eigen::Matrix4d> open3dMultiway(const std::vector<PeerCloud>& scans,
                                            const std::vector<Eigen::Matrix4d>& initial,
                                            const std::vector<std::pair<int, int>>& pairs,
                                            const Schedule& schedule, double finalDistance);

}  // namespace pf::bench
