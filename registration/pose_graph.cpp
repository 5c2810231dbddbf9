#include "registration/pose_graph.h"

#include "registration/nearest.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

namespace pf::registration {

using pointcloud::PointCloud;
using Vector6d = Eigen::Matrix<double, 6, 1>;

namespace {

int arenaThreads(int threads) {
  return threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
}

Eigen::Matrix4d expSe3(const Vector6d& x) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d w = x.head<3>();
  const double a = w.norm();
  if (a > 0) m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(a, w / a).toRotationMatrix();
  m.topRightCorner<3, 1>() = x.tail<3>();
  return m;
}

// The inverse of expSe3: rotation vector and translation. (Not the true SE(3) logarithm; the
// pair expSe3/logSe3 is a valid chart, and to first order it agrees with the small motion
// the edge information was accumulated for.)
Vector6d logSe3(const Eigen::Matrix4d& m) {
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(m.topLeftCorner<3, 3>()));
  Vector6d x;
  x.head<3>() = aa.angle() * aa.axis();
  x.tail<3>() = m.topRightCorner<3, 1>();
  return x;
}

Eigen::Matrix4d inverseRigid(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d rt = m.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = rt;
  inv.topRightCorner<3, 1>() = -rt * m.topRightCorner<3, 1>();
  return inv;
}

Vector6d edgeError(const std::vector<Eigen::Matrix4d>& poses, const PoseGraphEdge& e) {
  return logSe3(inverseRigid(poses[e.target]) * poses[e.source] * inverseRigid(e.transform));
}

double totalCost(const std::vector<Eigen::Matrix4d>& poses, const std::vector<PoseGraphEdge>& edges,
                 const std::vector<Matrix6d>& info, const std::vector<bool>& used) {
  double cost = 0.0;
  for (std::size_t k = 0; k < edges.size(); ++k)
    if (used[k]) {
      const Vector6d e = edgeError(poses, edges[k]);
      cost += e.dot(info[k] * e);
    }
  return cost;
}

// Scans reachable from scan 0 over the used edges.
std::vector<bool> connected(std::size_t n, const std::vector<PoseGraphEdge>& edges,
                            const std::vector<bool>& used) {
  std::vector<bool> seen(n, false);
  seen[0] = true;
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t k = 0; k < edges.size(); ++k)
      if (used[k] && seen[edges[k].source] != seen[edges[k].target]) {
        seen[edges[k].source] = seen[edges[k].target] = true;
        changed = true;
      }
  }
  return seen;
}

struct SolveOutcome {
  int iterations = 0;
  bool converged = false;
};

SolveOutcome solve(std::vector<Eigen::Matrix4d>& poses, const std::vector<PoseGraphEdge>& edges,
                   const std::vector<Matrix6d>& info, const std::vector<bool>& used,
                   const PoseGraphOptions& options) {
  const std::size_t n = poses.size();
  const std::size_t dim = 6 * (n - 1);
  SolveOutcome out;
  if (dim == 0) {
    out.converged = true;
    return out;
  }
  double lambda = 1e-6;
  double cost = totalCost(poses, edges, info, used);
  constexpr double kStep = 1e-7;  // central differences of an error that is smooth in the pose
  for (int it = 0; it < options.maxIterations; ++it) {
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(dim);
    for (std::size_t k = 0; k < edges.size(); ++k) {
      if (!used[k]) continue;
      const PoseGraphEdge& e = edges[k];
      const Vector6d r = edgeError(poses, e);
      const std::size_t nodes[2] = {e.source, e.target};
      Eigen::Matrix<double, 6, 6> jac[2];
      for (int side = 0; side < 2; ++side) {
        for (int c = 0; c < 6; ++c) {
          Vector6d d = Vector6d::Zero();
          d[c] = kStep;
          std::vector<Eigen::Matrix4d> plus = poses, minus = poses;
          plus[nodes[side]] = expSe3(d) * poses[nodes[side]];
          minus[nodes[side]] = expSe3(-d) * poses[nodes[side]];
          jac[side].col(c) = (edgeError(plus, e) - edgeError(minus, e)) / (2 * kStep);
        }
      }
      for (int a = 0; a < 2; ++a) {
        if (nodes[a] == 0) continue;
        const std::size_t ia = 6 * (nodes[a] - 1);
        g.segment<6>(ia) += jac[a].transpose() * info[k] * r;
        for (int b = 0; b < 2; ++b) {
          if (nodes[b] == 0) continue;
          const std::size_t ib = 6 * (nodes[b] - 1);
          h.block<6, 6>(ia, ib) += jac[a].transpose() * info[k] * jac[b];
        }
      }
    }
    bool accepted = false;
    for (int attempt = 0; attempt < 20 && !accepted; ++attempt) {
      Eigen::MatrixXd damped = h;
      for (std::size_t i = 0; i < dim; ++i) damped(i, i) += lambda * std::max(h(i, i), 1e-12);
      const Eigen::VectorXd step = damped.ldlt().solve(-g);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      std::vector<Eigen::Matrix4d> trial = poses;
      for (std::size_t i = 1; i < n; ++i)
        trial[i] = expSe3(step.segment<6>(6 * (i - 1))) * poses[i];
      const double trialCost = totalCost(trial, edges, info, used);
      ++out.iterations;
      if (trialCost <= cost) {
        poses = trial;
        const bool small = step.cwiseAbs().maxCoeff() < options.epsilon;
        cost = trialCost;
        lambda = std::max(lambda / 10, 1e-12);
        accepted = true;
        if (small) {
          out.converged = true;
          return out;
        }
      } else {
        lambda *= 10;
      }
    }
    // No step lowers the cost any more: the minimum is reached to rounding.
    if (!accepted) {
      out.converged = true;
      return out;
    }
  }
  return out;
}

}  // namespace

PoseGraphResult optimizePoseGraph(const std::vector<Eigen::Matrix4d>& poses,
                                  const std::vector<PoseGraphEdge>& edges,
                                  const PoseGraphOptions& options) {
  if (poses.empty()) throw InputError("pose graph: no poses");
  for (const PoseGraphEdge& e : edges)
    if (e.source >= poses.size() || e.target >= poses.size() || e.source == e.target)
      throw InputError("pose graph: edge " + std::to_string(e.source) + " -> " +
                       std::to_string(e.target) + " names no pair of the " +
                       std::to_string(poses.size()) + " scans");
  PoseGraphResult result;
  result.poses = poses;
  result.edgeUsed.assign(edges.size(), true);
  // A small isotropic share keeps directions a planar overlap cannot see from being singular.
  std::vector<Matrix6d> info(edges.size());
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const double scale = std::max(edges[k].information.trace() / 6.0, 1e-12);
    info[k] = edges[k].information + 1e-6 * scale * Matrix6d::Identity();
  }
  result.initialCost = totalCost(poses, edges, info, result.edgeUsed);
  // One wrong edge bends its neighbours too: their residuals may also pass the thresholds
  // at the first solution. Dropping all of them at once can cut a correct scan loose, so only
  // the worst edge (largest residual relative to its threshold) goes per re-solve.
  SolveOutcome outcome;
  const int maxPrunes = std::max<int>(1, int(edges.size()));
  for (int round = 0; round <= maxPrunes; ++round) {
    outcome = solve(result.poses, edges, info, result.edgeUsed, options);
    result.iterations += outcome.iterations;
    if (round == maxPrunes) break;
    double worst = 1.0;
    std::size_t worstEdge = edges.size();
    for (std::size_t k = 0; k < edges.size(); ++k) {
      if (!result.edgeUsed[k]) continue;
      const Vector6d e = edgeError(result.poses, edges[k]);
      double excess = e.head<3>().norm() / options.pruneRotation;
      if (options.pruneTranslation > 0)
        excess = std::max(excess, e.tail<3>().norm() / options.pruneTranslation);
      if (excess > worst) {
        worst = excess;
        worstEdge = k;
      }
    }
    if (worstEdge == edges.size()) break;
    result.edgeUsed[worstEdge] = false;
    result.poses = poses;  // re-solve from the start without the inconsistent edge
  }
  result.finalCost = totalCost(result.poses, edges, info, result.edgeUsed);
  const std::vector<bool> reach = connected(poses.size(), edges, result.edgeUsed);
  std::ostringstream why;
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!reach[i]) {
      why << "scan " << i << " has no consistent overlap with the others";
      break;
    }
  if (why.str().empty() && !outcome.converged)
    why << "pose graph: no convergence within " << options.maxIterations << " iterations";
  result.reason = why.str();
  result.converged = result.reason.empty();
  return result;
}

namespace {

void figuresWith(const std::vector<PointCloud>& scans, const std::vector<IcpTarget*>& targets,
                 const std::vector<Eigen::Matrix4d>& poses, double maxDistance, std::size_t samples,
                 tbb::task_arena& arena, std::vector<double>& rmse, std::vector<double>& fitness) {
  const std::size_t n = scans.size();
  rmse.assign(n, 0.0);
  fitness.assign(n, 0.0);
  std::vector<Eigen::Matrix4d> inv(n);
  for (std::size_t i = 0; i < n; ++i) inv[i] = inverseRigid(poses[i]);
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      const auto idx = strideSample(scans[i].size(), samples);
      std::size_t inliers = 0;
      double sum = 0.0;
      std::vector<Eigen::Matrix4d> toJ(n);
      for (std::size_t j = 0; j < n; ++j) toJ[j] = inv[j] * poses[i];
      for (std::uint32_t k : idx) {
        double best = -1.0;
        for (std::size_t j = 0; j < n; ++j) {
          if (j == i) continue;
          const Eigen::Vector3d p =
              toJ[j].topLeftCorner<3, 3>() * scans[i].positions[k] + toJ[j].topRightCorner<3, 1>();
          std::uint32_t q;
          double d2;
          if (targets[j]->nearest(p, maxDistance * targets[j]->spacing(), q, d2) &&
              (best < 0 || d2 < best))
            best = d2;
        }
        if (best >= 0) {
          ++inliers;
          sum += best;
        }
      }
      fitness[i] = idx.empty() ? 0.0 : double(inliers) / double(idx.size());
      rmse[i] = inliers ? std::sqrt(sum / double(inliers)) : 0.0;
    });
  });
}

}  // namespace

void scanFigures(const std::vector<PointCloud>& scans, const std::vector<Eigen::Matrix4d>& poses,
                 double maxDistance, std::size_t samples, int threads, std::vector<double>& rmse,
                 std::vector<double>& fitness) {
  if (scans.size() != poses.size())
    throw InputError("scan figures: " + std::to_string(scans.size()) + " scans but " +
                     std::to_string(poses.size()) + " poses");
  std::vector<std::unique_ptr<IcpTarget>> owned;
  std::vector<IcpTarget*> targets;
  for (const auto& s : scans) {
    owned.push_back(std::make_unique<IcpTarget>(s));
    targets.push_back(owned.back().get());
  }
  tbb::task_arena arena(arenaThreads(threads));
  figuresWith(scans, targets, poses, maxDistance, samples, arena, rmse, fitness);
}

MultiviewResult registerAllViews(const std::vector<PointCloud>& scans,
                                 const std::vector<Eigen::Matrix4d>& initial,
                                 const MultiviewOptions& options) {
  const std::size_t n = scans.size();
  if (initial.size() != n)
    throw InputError("registration: " + std::to_string(n) + " scans but " +
                     std::to_string(initial.size()) + " poses");
  for (std::size_t i = 0; i < n; ++i)
    if (scans[i].empty()) throw InputError("registration: scan " + std::to_string(i) + " is empty");
  MultiviewResult result;
  result.poses = initial;
  if (n == 0) {
    result.converged = true;
    return result;
  }
  tbb::task_arena arena(arenaThreads(options.threads));
  std::vector<std::unique_ptr<IcpTarget>> owned(n);
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), n,
                      [&](std::size_t i) { owned[i] = std::make_unique<IcpTarget>(scans[i]); });
  });
  std::vector<IcpTarget*> targets;
  for (auto& t : owned) targets.push_back(t.get());

  IcpOptions icp = options.icp;
  icp.threads = 1;  // pairs run in parallel instead
  icp.progress = {};
  bool graphConverged = n == 1;
  std::string graphReason;
  for (int round = 0; round < std::max(1, options.rounds); ++round) {
    reportProgress(options.progress, "registration", double(round) / std::max(1, options.rounds));
    IcpOptions roundIcp = icp;
    if (round > 0) {
      roundIcp.initialDistance = std::max(options.refineInitialDistance, icp.finalDistance);
      roundIcp.stages = std::max(2, icp.stages / 2);
    }
    // Candidate pairs: enough of a sample of i lies near j at the current poses.
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
    std::vector<double> overlap(pairs.size(), 0.0);
    std::vector<RegistrationResult> found(pairs.size());
    std::vector<bool> tried(pairs.size(), false);
    arena.execute([&] {
      tbb::parallel_for(std::size_t(0), pairs.size(), [&](std::size_t k) {
        const auto [i, j] = pairs[k];
        const Eigen::Matrix4d rel = inverseRigid(result.poses[j]) * result.poses[i];
        const auto idx = strideSample(scans[i].size(), 500);
        const double reach = roundIcp.initialDistance * targets[j]->spacing();
        std::size_t near = 0;
        for (std::uint32_t s : idx) {
          const Eigen::Vector3d p =
              rel.topLeftCorner<3, 3>() * scans[i].positions[s] + rel.topRightCorner<3, 1>();
          std::uint32_t q;
          double d2;
          if (targets[j]->nearest(p, reach, q, d2)) ++near;
        }
        overlap[k] = double(near) / double(idx.size());
        if (overlap[k] < options.candidateOverlap) return;
        tried[k] = true;
        found[k] = registerIcp(scans[i], *targets[j], rel, roundIcp);
      });
    });
    std::vector<PoseGraphEdge> edges;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      if (!tried[k]) continue;
      ++result.pairsTried;
      const RegistrationResult& r = found[k];
      if (!r.converged || r.fitness < options.minFitness) continue;
      PoseGraphEdge e;
      e.source = pairs[k].first;
      e.target = pairs[k].second;
      e.transform = r.transform;
      e.information = r.information;
      edges.push_back(e);
    }
    const PoseGraphResult graph = optimizePoseGraph(result.poses, edges, options.graph);
    result.poses = graph.poses;
    result.edges.clear();
    for (std::size_t k = 0; k < edges.size(); ++k)
      if (graph.edgeUsed[k]) result.edges.push_back(edges[k]);
    graphConverged = graph.converged;
    graphReason = graph.reason;
    if (!graph.converged) break;
  }
  reportProgress(options.progress, "registration", 1.0);
  figuresWith(scans, targets, result.poses, options.icp.finalDistance, options.figureSamples, arena,
              result.rmse, result.fitness);
  result.converged = graphConverged;
  result.reason = graphReason;
  return result;
}

}  // namespace pf::registration
