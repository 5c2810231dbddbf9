// pcl-gp3 and pcl-hoppe peers: PCL's greedy projection as its tutorial calls it
// (https://pcl.readthedocs.io/projects/tutorials/en/latest/greedy_projection.html) and
// MarchingCubesHoppe as default-constructed, each on pcl::PointNormal with the file's normals
// and a pcl::search::KdTree.

#include "bench/baselines/peer.h"
#include "pointcloud/progress.h"

#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <pcl/surface/marching_cubes_hoppe.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

namespace pf::bench::peer {

namespace {

// PCL has no default search radius; this many median spacings (see peer.h; the tutorial's
// 0.025 is for its own cloud).
constexpr double kGp3RadiusSpacings = 4.0;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

pcl::PointCloud<pcl::PointNormal>::Ptr toPcl(const pointcloud::PointCloud& cloud,
                                             const std::string& method) {
  if (!cloud.hasNormals()) throw InputError("points: " + method + " needs normals (nx ny nz)");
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

}  // namespace

PeerResult runPclGp3(const pointcloud::PointCloud& cloud, double spacing) {
  PeerResult result;
  auto start = std::chrono::steady_clock::now();
  const auto points = toPcl(cloud, "pcl-gp3");
  result.seconds["conversion"] = secondsSince(start);

  // The tree and the triangulation object are freed inside the timed block: freeing the
  // library's structures is its work too (a user's program pays it at the end of the scope).
  start = std::chrono::steady_clock::now();
  std::vector<pcl::Vertices> polygons;
  {
    pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
    tree->setInputCloud(points);
    pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
    gp3.setSearchRadius(kGp3RadiusSpacings * spacing);
    gp3.setMu(2.5);
    gp3.setMaximumNearestNeighbors(100);
    gp3.setMaximumSurfaceAngle(M_PI / 4);  // 45 degrees
    gp3.setMinimumAngle(M_PI / 18);        // 10 degrees
    gp3.setMaximumAngle(2 * M_PI / 3);     // 120 degrees
    gp3.setNormalConsistency(false);
    gp3.setInputCloud(points);
    gp3.setSearchMethod(tree);
    // The tutorial reconstructs into a pcl::PolygonMesh, which adds a copy of the points into
    // its PCLPointCloud2; the polygons alone are the same triangulation without that copy.
    gp3.reconstruct(polygons);
    const double degree = M_PI / 180.0;  // the values read back from the object
    result.parameters["gp3_search_radius"] = gp3.getSearchRadius();
    result.parameters["gp3_mu"] = gp3.getMu();
    result.parameters["gp3_max_neighbours"] = gp3.getMaximumNearestNeighbors();
    result.parameters["gp3_max_surface_angle_deg"] = gp3.getMaximumSurfaceAngle() / degree;
    result.parameters["gp3_min_angle_deg"] = gp3.getMinimumAngle() / degree;
    result.parameters["gp3_max_angle_deg"] = gp3.getMaximumAngle() / degree;
    result.choices["gp3_normal_consistency"] = gp3.getNormalConsistency() ? "on" : "off";
  }
  result.seconds["library"] = secondsSince(start);

  result.faces = polygons.size();
  result.vertices = cloud.size();
  result.parameters["gp3_search_radius_spacings"] = kGp3RadiusSpacings;
  return result;
}

PeerResult runPclHoppe(const pointcloud::PointCloud& cloud) {
  PeerResult result;
  auto start = std::chrono::steady_clock::now();
  const auto points = toPcl(cloud, "pcl-hoppe");
  result.seconds["conversion"] = secondsSince(start);

  // As for gp3, the tree and the grid are freed inside the timed block.
  start = std::chrono::steady_clock::now();
  pcl::PointCloud<pcl::PointNormal> vertices;
  std::vector<pcl::Vertices> polygons;
  {
    pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
    tree->setInputCloud(points);
    pcl::MarchingCubesHoppe<pcl::PointNormal> hoppe;
    hoppe.setInputCloud(points);
    hoppe.setSearchMethod(tree);
    hoppe.reconstruct(vertices, polygons);
    // Read back from the object: the defaults of PCL 1.13 (pcl/surface/marching_cubes*.h).
    int x = 0, y = 0, z = 0;
    hoppe.getGridResolution(x, y, z);
    result.parameters["hoppe_grid_x"] = x;
    result.parameters["hoppe_grid_y"] = y;
    result.parameters["hoppe_grid_z"] = z;
    result.parameters["hoppe_iso_level"] = hoppe.getIsoLevel();
    result.parameters["hoppe_extend_grid"] = hoppe.getPercentageExtendGrid();
    // PCL's value, a squared distance; negative = no cut-off (every grid node is evaluated).
    result.parameters["hoppe_distance_ignore"] = hoppe.getDistanceIgnore();
  }
  result.seconds["library"] = secondsSince(start);

  result.faces = polygons.size();
  result.vertices = vertices.size();
  return result;
}

}  // namespace pf::bench::peer
