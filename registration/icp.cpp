#include "registration/icp.h"

#include "registration/gicp.h"
#include "registration/nearest.h"
#include "registration/range_scan.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pf::registration {

using pointcloud::PointCloud;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

namespace {

// Work is cut into fixed blocks whose partial sums are added in block order, so results do
// not depend on how many threads ran them.
constexpr std::size_t kBlock = 512;

void requireFinite(const PointCloud& cloud, const char* role) {
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!cloud.positions[i].allFinite())
      throw InputError(std::string("registration ") + role + ": point " + std::to_string(i) +
                       " has a non-finite coordinate");
}

int arenaThreads(int threads) {
  return threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
}

template <typename F>
void forBlocks(tbb::task_arena& arena, std::size_t n, F&& f) {
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), blocks,
                      [&](std::size_t b) { f(b, b * kBlock, std::min(n, (b + 1) * kBlock)); });
  });
}

Eigen::Matrix4d smallMotion(const Vector6d& x) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d w = x.head<3>();
  const double angle = w.norm();
  if (angle > 0) m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  m.topRightCorner<3, 1>() = x.tail<3>();
  return m;
}

struct Pair {
  std::uint32_t target = 0;
  double distance = -1.0;  // < 0: no partner
};

}  // namespace

double rotationAngle(const Eigen::Matrix4d& t) {
  const double c = (t.topLeftCorner<3, 3>().trace() - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0));
}

double translationLength(const Eigen::Matrix4d& t) {
  return t.topRightCorner<3, 1>().norm();
}

struct IcpTarget::Impl {
  PointCloud cloud;
  double spacing = 0.0;
  std::vector<std::uint8_t> boundary;
  NearestNeighbours tree{std::vector<Eigen::Vector3d>{}};
};

IcpTarget::IcpTarget(const PointCloud& cloud, double spacing) : impl_(std::make_unique<Impl>()) {
  if (cloud.empty()) throw InputError("registration target: the scan has no points");
  requireFinite(cloud, "target");
  impl_->cloud.positions = cloud.positions;
  impl_->cloud.normals = cloud.hasNormals() ? cloud.normals : scanNormals(cloud);
  impl_->spacing = spacing > 0 ? spacing : medianSpacing(cloud.positions);
  impl_->boundary = scanBoundary(cloud);
  impl_->tree = NearestNeighbours(cloud.positions);
}

IcpTarget::~IcpTarget() = default;
IcpTarget::IcpTarget(IcpTarget&&) noexcept = default;
IcpTarget& IcpTarget::operator=(IcpTarget&&) noexcept = default;
const PointCloud& IcpTarget::cloud() const {
  return impl_->cloud;
}
double IcpTarget::spacing() const {
  return impl_->spacing;
}
const std::vector<std::uint8_t>& IcpTarget::boundary() const {
  return impl_->boundary;
}
bool IcpTarget::nearest(const Eigen::Vector3d& q, double maxDistance, std::uint32_t& index,
                        double& squaredDistance) const {
  return impl_->tree.nearest(q, maxDistance, index, squaredDistance);
}

RegistrationResult evaluateRegistration(const PointCloud& source, const IcpTarget& target,
                                        const Eigen::Matrix4d& transform, double maxDistance,
                                        int threads) {
  RegistrationResult result;
  result.transform = transform;
  result.maxCorrespondenceDistance = maxDistance;
  const std::size_t n = source.size();
  if (n == 0) return result;
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = transform.topRightCorner<3, 1>();
  const auto& tn = target.cloud().normals;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> sums(blocks, 0.0);
  std::vector<std::size_t> counts(blocks, 0);
  std::vector<Matrix6d> infos(blocks, Matrix6d::Zero());
  tbb::task_arena arena(arenaThreads(threads));
  forBlocks(arena, n, [&](std::size_t b, std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) {
      const Eigen::Vector3d p = r * source.positions[i] + t;
      std::uint32_t j;
      double d2;
      if (!target.nearest(p, maxDistance, j, d2)) continue;
      sums[b] += d2;
      ++counts[b];
      const Eigen::Vector3d nrm = tn[j].cast<double>();
      Vector6d jac;
      jac << p.cross(nrm), nrm;
      infos[b].noalias() += jac * jac.transpose();
    }
  });
  double sum = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) {
    sum += sums[b];
    result.inliers += counts[b];
    result.information += infos[b];
  }
  result.fitness = double(result.inliers) / double(n);
  result.inlierRmse = result.inliers ? std::sqrt(sum / double(result.inliers)) : 0.0;
  return result;
}

RegistrationResult registerIcp(const PointCloud& source, const IcpTarget& target,
                               const Eigen::Matrix4d& initial, const IcpOptions& options) {
  if (source.empty()) throw InputError("registration source: the scan has no points");
  requireFinite(source, "source");
  const double spacing = options.spacing > 0 ? options.spacing : target.spacing();
  if (!(spacing > 0))
    throw InputError("registration target: fewer than two distinct points, no spacing");
  if (options.stages < 1 || options.maxIterations < 1)
    throw InputError("ICP: stages and maxIterations must be at least 1");
  if (options.method == IcpMethod::Generalized)
    return detail::registerGeneralizedIcp(source, target, initial, options, spacing);

  const double finalDistance = options.finalDistance * spacing;
  const double initialDistance = std::max(options.initialDistance, options.finalDistance) * spacing;
  const auto coarse = strideSample(source.size(), options.coarseSamples);
  const auto fine = strideSample(source.size(), options.fineSamples);
  const bool sourceNormals = source.hasNormals();
  const double cosMaxAngle = std::cos(options.maxNormalAngle);
  const auto& tp = target.cloud().positions;
  const auto& tn = target.cloud().normals;
  const auto& border = target.boundary();
  const bool rejectBorder = options.rejectBoundary && !border.empty();
  tbb::task_arena arena(arenaThreads(options.threads));

  Eigen::Matrix4d transform = initial;
  int iterations = 0;
  bool stageConverged = false;
  double lastRotation = 0.0, lastTranslation = 0.0;
  std::vector<Pair> pairs;
  std::vector<double> distances;
  for (int stage = 0; stage < options.stages; ++stage) {
    const bool last = stage + 1 == options.stages;
    const double maxDistance =
        options.stages == 1 ? finalDistance
                            : initialDistance * std::pow(finalDistance / initialDistance,
                                                         double(stage) / (options.stages - 1));
    const auto& sample = last ? fine : coarse;
    const std::size_t m = sample.size();
    const std::size_t blocks = (m + kBlock - 1) / kBlock;
    stageConverged = false;
    for (int it = 0; it < options.maxIterations; ++it) {
      reportProgress(options.progress, "icp",
                     (stage + double(it) / options.maxIterations) / options.stages);
      const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
      const Eigen::Vector3d t = transform.topRightCorner<3, 1>();
      pairs.assign(m, Pair{});
      forBlocks(arena, m, [&](std::size_t, std::size_t lo, std::size_t hi) {
        for (std::size_t k = lo; k < hi; ++k) {
          const std::uint32_t i = sample[k];
          const Eigen::Vector3d p = r * source.positions[i] + t;
          std::uint32_t j;
          double d2;
          if (!target.nearest(p, maxDistance, j, d2)) continue;
          if (rejectBorder && border[j]) continue;
          if (sourceNormals) {
            const double c = (r * source.normals[i].cast<double>()).dot(tn[j].cast<double>());
            if ((options.orientedNormals ? c : std::abs(c)) < cosMaxAngle) continue;
          }
          pairs[k] = Pair{j, std::sqrt(d2)};
        }
      });
      distances.clear();
      for (const Pair& pr : pairs)
        if (pr.distance >= 0) distances.push_back(pr.distance);
      if (distances.size() < 6) {
        RegistrationResult failed =
            evaluateRegistration(source, target, transform, finalDistance, options.threads);
        failed.iterations = iterations;
        std::ostringstream why;
        why << "only " << distances.size() << " of " << m << " sampled source points have a target"
            << " point within " << maxDistance << " (stage " << stage + 1
            << "): the scans do not overlap at this pose";
        failed.reason = why.str();
        return failed;
      }
      auto mid = distances.begin() + std::ptrdiff_t(distances.size() / 2);
      std::nth_element(distances.begin(), mid, distances.end());
      const double cut =
          std::min(maxDistance, std::max(options.medianFactor * *mid, finalDistance));

      std::vector<Matrix6d> as(blocks, Matrix6d::Zero());
      std::vector<Vector6d> bs(blocks, Vector6d::Zero());
      forBlocks(arena, m, [&](std::size_t b, std::size_t lo, std::size_t hi) {
        for (std::size_t k = lo; k < hi; ++k) {
          if (pairs[k].distance < 0 || pairs[k].distance > cut) continue;
          const Eigen::Vector3d p = r * source.positions[sample[k]] + t;
          const Eigen::Vector3d& q = tp[pairs[k].target];
          const Eigen::Vector3d nrm = tn[pairs[k].target].cast<double>();
          Vector6d jac;
          jac << p.cross(nrm), nrm;
          const double res = (p - q).dot(nrm);
          as[b].noalias() += jac * jac.transpose();
          bs[b].noalias() += jac * res;
        }
      });
      Matrix6d a = Matrix6d::Zero();
      Vector6d bv = Vector6d::Zero();
      for (std::size_t b = 0; b < blocks; ++b) {
        a += as[b];
        bv += bs[b];
      }
      // A tiny ridge keeps the solve defined when the overlap is a plane or a cylinder (the
      // sliding directions are then left where they are instead of blowing up).
      const double ridge = 1e-9 * std::max(1e-30, a.trace());
      const Vector6d x = (a + ridge * Matrix6d::Identity()).ldlt().solve(-bv);
      if (!x.allFinite()) break;
      const Eigen::Matrix4d step = smallMotion(x);
      transform = step * transform;
      ++iterations;
      lastRotation = rotationAngle(step);
      lastTranslation = translationLength(step);
      const double rotationEpsilon = last ? options.rotationEpsilon : options.stageRotationEpsilon;
      const double translationEpsilon =
          last ? options.translationEpsilon : options.stageTranslationEpsilon;
      if (lastRotation < rotationEpsilon && lastTranslation < translationEpsilon * spacing) {
        stageConverged = true;
        break;
      }
    }
  }
  reportProgress(options.progress, "icp", 1.0);

  RegistrationResult result =
      evaluateRegistration(source, target, transform, finalDistance, options.threads);
  result.iterations = iterations;
  std::ostringstream why;
  if (!stageConverged) {
    why << "no convergence within " << options.maxIterations
        << " iterations at the final distance (last change " << lastRotation << " rad, "
        << lastTranslation << " model units)";
  } else if (result.fitness < options.minFitness) {
    why << "fitness " << result.fitness << " below " << options.minFitness
        << ": the scans hardly overlap";
  }
  result.reason = why.str();
  result.converged = result.reason.empty();
  return result;
}

RegistrationResult registerIcp(const PointCloud& source, const PointCloud& target,
                               const Eigen::Matrix4d& initial, const IcpOptions& options) {
  const IcpTarget prepared(target, options.spacing);
  return registerIcp(source, prepared, initial, options);
}

}  // namespace pf::registration
