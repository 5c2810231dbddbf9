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
  /// Voxel size (model units) of the peer's own downsampling of both clouds before ICP
  /// (Open3D's VoxelDownSample, PCL's VoxelGrid: normals averaged and renormalised); 0 = none.
  /// Open3D's multiway tutorial downsamples and runs two stages at 15 and 1.5 voxels.
  double voxel = 0.0;
};

/// The schedule of Open3D's multiway-registration tutorial for a voxel size: two stages at
/// 15 and 1.5 voxels, 30 iterations each, on clouds downsampled to that voxel.
inline Schedule tutorialSchedule(double voxel) {
  Schedule s;
  s.voxel = voxel;
  s.distances = {15 * voxel, 1.5 * voxel};
  return s;
}

/// PCL's IterativeClosestPointWithNormals (point-to-plane LLS), stage after stage.
Eigen::Matrix4d pclPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Open3D's RegistrationICP with TransformationEstimationPointToPlane, stage after stage.
Eigen::Matrix4d open3dPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                   const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Variations of the multiway recipe, for a fair try of the peer.
struct MultiwayOptions {
  /// The tutorial treats neighbours in sequence as odometry edges that are never pruned; the
  /// bunny's scans are not a sequence (chin -> ear_back face away from each other).
  bool allUncertain = false;
  /// Pairs whose last ICP stage has a lower fitness (Open3D's: inlier share of the source)
  /// are left out of the graph; 0 = all kept.
  double minFitness = 0.0;
};

/// Open3D's multiway registration (its tutorial's recipe): pairwise point-to-plane ICP on
/// `pairs` (source, target) from the initial poses, a PoseGraph with the ICP information
/// matrices, GlobalOptimization (Levenberg-Marquardt, reference node 0). Returns the poses.
std::vector<Eigen::Matrix4d> open3dMultiway(const std::vector<PeerCloud>& scans,
                                            const std::vector<Eigen::Matrix4d>& initial,
                                            const std::vector<std::pair<int, int>>& pairs,
                                            const Schedule& schedule, double finalDistance,
                                            const MultiwayOptions& options = {});

}  // namespace pf::bench
