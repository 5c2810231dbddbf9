#pragma once
// Internal to pf::baselines: conversions between pointfan's types and PCL's. Included only by
// the pcl_*.cpp translation units.

#include "pointcloud/point_cloud.h"

#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

namespace pf::baselines::detail {

/// Positions (as float: PCL's precision) and normals, which the cloud must have.
inline pcl::PointCloud<pcl::PointNormal>::Ptr toPclPointNormals(
    const pointcloud::PointCloud& cloud) {
  pcl::PointCloud<pcl::PointNormal>::Ptr out(new pcl::PointCloud<pcl::PointNormal>);
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    pcl::PointNormal& p = (*out)[i];
    p.x = static_cast<float>(cloud.positions[i].x());
    p.y = static_cast<float>(cloud.positions[i].y());
    p.z = static_cast<float>(cloud.positions[i].z());
    p.normal_x = cloud.normals[i].x();
    p.normal_y = cloud.normals[i].y();
    p.normal_z = cloud.normals[i].z();
  }
  return out;
}

/// PCL polygons (triangles only are kept) as pointfan faces.
inline std::vector<pointcloud::Triangle> fromPclPolygons(
    const std::vector<pcl::Vertices>& polygons) {
  std::vector<pointcloud::Triangle> faces;
  faces.reserve(polygons.size());
  for (const auto& polygon : polygons) {
    if (polygon.vertices.size() != 3) continue;
    faces.push_back({static_cast<std::uint32_t>(polygon.vertices[0]),
                     static_cast<std::uint32_t>(polygon.vertices[1]),
                     static_cast<std::uint32_t>(polygon.vertices[2])});
  }
  return faces;
}

}  // namespace pf::baselines::detail
