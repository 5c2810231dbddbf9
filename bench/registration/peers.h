#pragma once
// The peer implementations the registration benchmark measures against, behind plain Eigen
// types so that PCL and Open3D each stay in their own translation unit.

#include <Eigen/Core>

#include <string>
#include <utility>
#include <vector>

namespace pf::bench {

/// A scan for the peers: positions and unit normals, in its own frame.
struct PeerCloud {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;
};

/// The coarse-to-fine schedule every ICP in the benchmark gets: max correspondence distances
/// (model units) with an iteration limit per stage and one stopping rule for both peers.
struct Schedule {
  std::vector<double> distances;
  /// Iteration cap per stage (Open3D's ICPConvergenceCriteria default max_iteration).
  int iterations = 30;
  /// Stopping rule of both peers, Open3D's (Registration.cpp, RegistrationICP): a stage stops
  /// when, between two consecutive correspondence sets, the fitness (matched share of the
  /// source, dimensionless) changed by less than `fitnessChange` AND the inlier RMSE (model
  /// units) by less than `rmseChange`, or after `iterations`. Open3D names the two
  /// relative_fitness and relative_rmse, but compares absolute differences; its defaults are
  /// both 1e-6. PCL is given the same rule (pcl_peer.cpp).
  double fitnessChange = 1e-6;
  double rmseChange = 1e-6;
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

/// What a peer's ICP did: its transform and, per stage, the iterations it ran and why it
/// stopped.
struct PeerIcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  std::vector<int> iterations;       ///< per stage: transform updates computed
  std::vector<std::string> stopped;  ///< per stage: "converged", "iterations", "failed"
};

/// PCL's IterativeClosestPointWithNormals (point-to-plane LLS), stage after stage, stopped by
/// `schedule`'s rule. Single-threaded: PCL's ICP has no parallel correspondence search.
PeerIcpResult pclPointToPlane(const PeerCloud& source, const PeerCloud& target,
                              const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Open3D's RegistrationICP with TransformationEstimationPointToPlane, stage after stage, with
/// ICPConvergenceCriteria(schedule.fitnessChange, schedule.rmseChange, schedule.iterations).
/// Its iterations are counted from Open3D's own debug line per iteration.
PeerIcpResult open3dPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                 const Eigen::Matrix4d& initial, const Schedule& schedule);

/// Sends Open3D's log lines (warnings of its pose graph, ...) to stderr; its default is stdout,
/// where the benchmark writes its JSON.
void sendOpen3dLogToStderr();

/// Sets the OpenMP threads Open3D's registration runs on (its parallel loops are OpenMP);
/// `threads` <= 0 leaves OpenMP's default. Returns the count now in force.
int setOpen3dThreads(int threads);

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
