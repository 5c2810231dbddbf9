#include "bench/registration/peers.h"

#include <omp.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GlobalOptimization.h>
#include <open3d/pipelines/registration/PoseGraph.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>

#include <cstdio>
#include <functional>
#include <string>
#include <utility>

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

// RegistrationICP returns no iteration count; it logs one debug line per iteration ("ICP
// Iteration #i: ...", before each update), so the iterations are those lines, counted while
// the ICP runs with the logger at debug level and printing into the counter.
class IterationCounter {
 public:
  IterationCounter()
      : level_(open3d::utility::Logger::GetInstance().GetVerbosityLevel()),
        print_(open3d::utility::Logger::GetInstance().GetPrintFunction()) {
    auto& logger = open3d::utility::Logger::GetInstance();
    logger.SetPrintFunction([this](const std::string& line) {
      if (line.find("ICP Iteration #") != std::string::npos) ++count_;
    });
    logger.SetVerbosityLevel(open3d::utility::VerbosityLevel::Debug);
  }
  ~IterationCounter() {
    auto& logger = open3d::utility::Logger::GetInstance();
    logger.SetVerbosityLevel(level_);
    logger.SetPrintFunction(print_);
  }
  IterationCounter(const IterationCounter&) = delete;
  IterationCounter& operator=(const IterationCounter&) = delete;
  int take() { return std::exchange(count_, 0); }

 private:
  open3d::utility::VerbosityLevel level_;
  std::function<void(const std::string&)> print_;
  int count_ = 0;
};

PeerIcpResult icp(const open3d::geometry::PointCloud& source,
                  const open3d::geometry::PointCloud& target, const Eigen::Matrix4d& initial,
                  const Schedule& schedule, double* fitness = nullptr) {
  PeerIcpResult result;
  result.transform = initial;
  IterationCounter counter;
  for (double d : schedule.distances) {
    // Open3D's rule is the one Schedule describes (its defaults 1e-6, 1e-6, 30).
    const reg::ICPConvergenceCriteria criteria(schedule.fitnessChange, schedule.rmseChange,
                                               schedule.iterations);
    const auto r = reg::RegistrationICP(source, target, d, result.transform,
                                        reg::TransformationEstimationPointToPlane(), criteria);
    result.transform = r.transformation_;
    const int n = counter.take();
    result.iterations.push_back(n);
    result.stopped.push_back(n < schedule.iterations ? "converged" : "iterations");
    if (fitness) *fitness = r.fitness_;
  }
  return result;
}

}  // namespace

void sendOpen3dLogToStderr() {
  open3d::utility::Logger::GetInstance().SetPrintFunction(
      [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
}

int setOpen3dThreads(int threads) {
  if (threads > 0) omp_set_num_threads(threads);
  return omp_get_max_threads();
}

PeerIcpResult open3dPointToPlane(const PeerCloud& source, const PeerCloud& target,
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
    const Eigen::Matrix4d rel = icp(clouds[s], clouds[t], init, schedule, &fitness).transform;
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
