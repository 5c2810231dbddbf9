#pragma once
// All views together: a pose graph over the overlapping pairs of scans (pairwise ICP edges
// weighted by their correspondences), solved globally so that no scan drifts.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"
#include "registration/icp.h"

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace pf::registration {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A measured relative pose: `transform` maps points of scan `source` into the frame of scan
/// `target` (so ideally poses[target]^-1 * poses[source]); `information` weighs its error,
/// in the target frame, parameterised as (rotation vector, translation) of a small motion
/// applied on the left (RegistrationResult::information).
struct PoseGraphEdge {
  std::size_t source = 0;
  std::size_t target = 0;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  Matrix6d information = Matrix6d::Identity();
};

/// Options of optimizePoseGraph.
struct PoseGraphOptions {
  int maxIterations = 100;  ///< Levenberg-Marquardt iterations per solve
  double epsilon = 1e-10;   ///< converged when the largest update is below (radians / model units)
  double pruneRotation = 0.05;    ///< after a solve, edges whose residual rotation exceeds this
                                  ///< (radians, about 3°) are dropped and the graph solved again
  double pruneTranslation = 0.0;  ///< likewise for the residual translation, model units; 0 = off
};

/// What optimizePoseGraph found.
struct PoseGraphResult {
  std::vector<Eigen::Matrix4d> poses;  ///< scan → common frame; poses[0] is the input's, unchanged
  std::vector<bool> edgeUsed;          ///< false for pruned edges
  int iterations = 0;
  bool converged =
      false;  ///< the last solve met epsilon and every scan is still connected to scan 0
  std::string reason;
  double initialCost = 0.0;  ///< sum over used edges of e^T Omega e at the input poses
  double finalCost = 0.0;
};

/// Minimises sum over edges of e^T Omega e, e = Log(poses[t]^-1 poses[s] Z^-1) (rotation
/// vector, translation), over the poses of scans 1..n-1 with scan 0 fixed: our own
/// Levenberg-Marquardt on SE(3) with left perturbations and Eigen's dense Cholesky (a graph of
/// tens of scans is a few hundred unknowns; no PCL LUM, whose SLAM-style interface wants
/// correspondences per edge and gives no convergence figure). Edges inconsistent with the
/// solution (pruneRotation / pruneTranslation) are dropped one at a time, the worst first, and
/// the graph re-solved after each. Throws InputError when an edge names a missing scan or poses is
/// empty.
PoseGraphResult optimizePoseGraph(const std::vector<Eigen::Matrix4d>& poses,
                                  const std::vector<PoseGraphEdge>& edges,
                                  const PoseGraphOptions& options = {});

/// Options of registerAllViews.
struct MultiviewOptions {
  /// Pairwise registration (its threads and progress are replaced). Its last stage uses every
  /// source point (fineSamples 0): on the ten bunny scans that took the worst pose error
  /// against bun.conf from 0.38 deg / 0.70 mm to 0.29 deg / 0.57 mm for 1.2 s more
  /// (bench/registration).
  IcpOptions icp = [] {
    IcpOptions o;
    o.fineSamples = 0;
    return o;
  }();
  double candidateOverlap = 0.05;  ///< a pair is tried when this share of the source's sampled
                                   ///< points lies within icp.initialDistance of the target
  double minFitness = 0.15;        ///< a pair whose ICP fitness is lower is no edge
  int rounds = 2;                  ///< graph solves; later rounds redo the pairs from the solution
  double refineInitialDistance = 8.0;  ///< first-stage distance of later rounds, spacings
  PoseGraphOptions graph;
  std::size_t figureSamples = 20000;  ///< points per scan for its rmse / fitness (0 = all)
  int threads = 0;                    ///< 0 = all cores; results do not depend on it
  ProgressCallback progress;
};

/// What registerAllViews found.
struct MultiviewResult {
  std::vector<Eigen::Matrix4d> poses;  ///< scan → common frame; poses[0] = the input's
  /// Per scan, against the scans it overlaps in the solution: rmse and fitness as
  /// RegistrationResult defines them, at icp.finalDistance, over up to figureSamples points.
  std::vector<double> rmse;
  std::vector<double> fitness;
  std::vector<PoseGraphEdge> edges;  ///< the edges of the last round that the graph kept
  std::size_t pairsTried = 0;        ///< pairwise ICP runs over all rounds
  bool converged = false;
  std::string reason;
};

/// Registers all scans together (clouds in their own frames, with normals), from `initial`
/// poses: pairwise point-to-plane ICP on every pair that overlaps at the current poses, a
/// pose graph over the pairs that registered (fitness >= minFitness), solved with scan 0
/// fixed; repeated `rounds` times from the solution. converged is false (with the reason, e.g.
/// a scan that overlaps no other) when a scan is left unconnected or the graph did not
/// converge. Throws InputError for sizes that differ or an empty scan.
MultiviewResult registerAllViews(const std::vector<pointcloud::PointCloud>& scans,
                                 const std::vector<Eigen::Matrix4d>& initial,
                                 const MultiviewOptions& options = {});

/// Per-scan rmse and fitness of `scans` at `poses` (as MultiviewResult defines them), against
/// the other scans within `maxDistance` spacings of each target scan.
void scanFigures(const std::vector<pointcloud::PointCloud>& scans,
                 const std::vector<Eigen::Matrix4d>& poses, double maxDistance, std::size_t samples,
                 int threads, std::vector<double>& rmse, std::vector<double>& fitness);

}  // namespace pf::registration
