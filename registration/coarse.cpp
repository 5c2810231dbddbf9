#include "registration/coarse.h"

#include "pointcloud/point_cloud.h"
#include "registration/nearest.h"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <tuple>

namespace pf::registration {

namespace {

using PointT = pcl::PointNormal;
using FeatureT = pcl::FPFHSignature33;

struct Prepared {
  pcl::PointCloud<PointT>::Ptr points;
  pcl::PointCloud<FeatureT>::Ptr features;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

unsigned threadCount(int threads) {
  return threads > 0 ? unsigned(threads) : std::max(1u, std::thread::hardware_concurrency());
}

// Centroid per voxel, voxels visited in key order so that the result does not depend on how
// the points were stored or on any hash seed. Coordinates are taken relative to `origin`.
pcl::PointCloud<PointT>::Ptr voxelDownsample(const std::vector<Eigen::Vector3d>& pts,
                                             double voxel, const Eigen::Vector3d& origin) {
  std::map<std::tuple<std::int64_t, std::int64_t, std::int64_t>, std::pair<Eigen::Vector3d, int>>
      cells;
  for (const auto& p : pts) {
    const Eigen::Vector3d c = p - origin;
    const auto key = std::make_tuple(std::int64_t(std::floor(c.x() / voxel)),
                                     std::int64_t(std::floor(c.y() / voxel)),
                                     std::int64_t(std::floor(c.z() / voxel)));
    auto& cell = cells[key];
    if (cell.second == 0) cell.first.setZero();
    cell.first += c;
    ++cell.second;
  }
  auto out = std::make_shared<pcl::PointCloud<PointT>>();
  out->reserve(cells.size());
  for (const auto& [key, cell] : cells) {
    const Eigen::Vector3d m = cell.first / double(cell.second);
    PointT p;
    p.x = float(m.x());
    p.y = float(m.y());
    p.z = float(m.z());
    p.normal_x = p.normal_y = p.normal_z = 0.f;
    out->push_back(p);
  }
  return out;
}

Prepared prepare(const pointcloud::PointCloud& cloud, double voxel, const CoarseOptions& o) {
  Prepared prep;
  for (const auto& p : cloud.positions) prep.origin += p;
  prep.origin /= double(cloud.size());
  auto down = voxelDownsample(cloud.positions, voxel, prep.origin);
  auto tree = std::make_shared<pcl::search::KdTree<PointT>>();

  pcl::NormalEstimationOMP<PointT, PointT> normals(threadCount(o.threads));
  normals.setInputCloud(down);
  normals.setSearchMethod(tree);
  normals.setRadiusSearch(o.normalRadius * voxel);
  // The scanner sits at the origin of the scan frame: orienting towards it makes the normal
  // signs consistent within a scan, which FPFH needs.
  const Eigen::Vector3d view = -prep.origin;
  normals.setViewPoint(float(view.x()), float(view.y()), float(view.z()));
  pcl::PointCloud<PointT> withNormals;
  normals.compute(withNormals);
  for (std::size_t i = 0; i < down->size(); ++i) {
    (*down)[i].normal_x = withNormals[i].normal_x;
    (*down)[i].normal_y = withNormals[i].normal_y;
    (*down)[i].normal_z = withNormals[i].normal_z;
  }

  // Points whose normal could not be fitted (too few neighbours) get no feature.
  auto kept = std::make_shared<pcl::PointCloud<PointT>>();
  for (const auto& p : *down)
    if (std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z))
      kept->push_back(p);

  auto features = std::make_shared<pcl::PointCloud<FeatureT>>();
  pcl::FPFHEstimationOMP<PointT, PointT, FeatureT> fpfh(threadCount(o.threads));
  fpfh.setInputCloud(kept);
  fpfh.setInputNormals(kept);
  fpfh.setSearchMethod(std::make_shared<pcl::search::KdTree<PointT>>());
  fpfh.setRadiusSearch(o.featureRadius * voxel);
  fpfh.compute(*features);

  prep.points = std::make_shared<pcl::PointCloud<PointT>>();
  prep.features = std::make_shared<pcl::PointCloud<FeatureT>>();
  for (std::size_t i = 0; i < kept->size(); ++i) {
    const auto& h = (*features)[i].histogram;
    if (!std::all_of(h, h + 33, [](float v) { return std::isfinite(v); })) continue;
    prep.points->push_back((*kept)[i]);
    prep.features->push_back((*features)[i]);
  }
  return prep;
}

// rand() is process-wide state that PCL's SampleConsensusPrerejective draws from; holding
// this lock across seeding and the search keeps two concurrent searches from interleaving.
std::mutex& randMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

CoarseResult alignCoarse(const pointcloud::PointCloud& source, const pointcloud::PointCloud& target,
                         const CoarseOptions& options) {
  if (source.empty()) throw InputError("coarse alignment: the source scan has no points");
  if (target.empty()) throw InputError("coarse alignment: the target scan has no points");
  double voxel = options.voxelSize;
  if (!(voxel > 0)) voxel = pointcloud::boundingBox(target.positions).diagonal().norm() / 60.0;
  if (!(voxel > 0)) throw InputError("coarse alignment: the target has no extent");

  CoarseResult result;
  const Prepared src = prepare(source, voxel, options);
  const Prepared tgt = prepare(target, voxel, options);
  result.sourceFeatures = src.points->size();
  result.targetFeatures = tgt.points->size();

  Eigen::Matrix4d shiftSource = Eigen::Matrix4d::Identity();
  shiftSource.topRightCorner<3, 1>() = -src.origin;
  Eigen::Matrix4d unshiftTarget = Eigen::Matrix4d::Identity();
  unshiftTarget.topRightCorner<3, 1>() = tgt.origin;

  const std::size_t minFeatures = std::size_t(std::max(3, options.samples)) + 1;
  if (src.points->size() < minFeatures || tgt.points->size() < minFeatures) {
    result.refined = evaluateRegistration(source, IcpTarget(target), Eigen::Matrix4d::Identity(),
                                          options.icp.finalDistance * medianSpacing(target.positions),
                                          options.threads);
    result.refined.reason = "coarse alignment: too few points with features (" +
                            std::to_string(src.points->size()) + " source, " +
                            std::to_string(tgt.points->size()) + " target)";
    return result;
  }

  pcl::SampleConsensusPrerejective<PointT, PointT, FeatureT> sac;
  sac.setInputSource(src.points);
  sac.setSourceFeatures(src.features);
  sac.setInputTarget(tgt.points);
  sac.setTargetFeatures(tgt.features);
  sac.setMaximumIterations(options.iterations);
  sac.setNumberOfSamples(options.samples);
  sac.setCorrespondenceRandomness(options.correspondenceRandomness);
  sac.setSimilarityThreshold(float(options.similarityThreshold));
  sac.setMaxCorrespondenceDistance(options.inlierDistance * voxel);
  sac.setInlierFraction(float(options.inlierFraction));
  pcl::PointCloud<PointT> aligned;
  {
    std::lock_guard<std::mutex> lock(randMutex());
    std::srand(static_cast<unsigned>(options.seed ^ (options.seed >> 32)));
    sac.align(aligned);
  }
  result.found = sac.hasConverged();
  result.coarseInlierFraction = double(sac.getInliers().size()) / double(src.points->size());
  if (result.found)
    result.coarseTransform =
        unshiftTarget * sac.getFinalTransformation().cast<double>() * shiftSource;

  const IcpTarget prepared(target, options.icp.spacing);
  if (!result.found) {
    result.refined = evaluateRegistration(source, prepared, Eigen::Matrix4d::Identity(),
                                          options.icp.finalDistance * prepared.spacing(),
                                          options.threads);
    std::ostringstream why;
    why << "coarse alignment found no pose: no hypothesis out of " << options.iterations
        << " had " << options.inlierFraction << " of its points within "
        << options.inlierDistance * voxel << " (best inlier share "
        << result.coarseInlierFraction << ")";
    result.refined.reason = why.str();
    return result;
  }
  result.refined = registerIcp(source, prepared, result.coarseTransform, options.icp);
  return result;
}

}  // namespace pf::registration
