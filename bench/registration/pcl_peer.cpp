#include "bench/registration/peers.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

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

}  // namespace

Eigen::Matrix4d pclPointToPlane(const PeerCloud& source, const PeerCloud& target,
                                const Eigen::Matrix4d& initial, const Schedule& schedule) {
  // Both clouds centred on the target's first point, for single precision.
  const Eigen::Vector3d origin = target.positions.front();
  PeerCloud moved = source;
  for (std::size_t i = 0; i < moved.positions.size(); ++i) {
    moved.positions[i] =
        initial.topLeftCorner<3, 3>() * source.positions[i] + initial.topRightCorner<3, 1>();
    moved.normals[i] = initial.topLeftCorner<3, 3>() * source.normals[i];
  }
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  icp.setInputSource(downsampled(toPcl(moved, origin), schedule.voxel));
  icp.setInputTarget(downsampled(toPcl(target, origin), schedule.voxel));
  icp.setTransformationEpsilon(1e-10);
  icp.setEuclideanFitnessEpsilon(1e-12);
  Eigen::Matrix4f g = Eigen::Matrix4f::Identity();
  pcl::PointCloud<pcl::PointNormal> aligned;
  for (double d : schedule.distances) {
    icp.setMaxCorrespondenceDistance(d);
    icp.setMaximumIterations(schedule.iterations);
    icp.align(aligned, g);
    g = icp.getFinalTransformation();
  }
  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift.topRightCorner<3, 1>() = -origin;
  return shift.inverse() * g.cast<double>() * shift * initial;
}

}  // namespace pf::bench
