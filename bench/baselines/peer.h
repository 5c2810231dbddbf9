#pragma once
// baseline_peer: each baseline of `pointfan reconstruct --settings defaults` called directly,
// the way the library's own documentation or example calls it, so that bench/baselines/run.py
// can check that pointfan charges each baseline no more than the library itself takes.
//
// One translation unit per library call family (cgal_delaunay_peer.cpp, cgal_alpha_peer.cpp,
// cgal_poisson_peer.cpp, pcl_peer.cpp, open3d_peer.cpp): a CGAL one takes minutes and ~2.7 GB
// to compile. None of them uses pointfan's wrappers (baselines/): the peer converts the points
// itself, so that what it measures does not share code with what it checks.

#include "pointcloud/point_cloud.h"

#include <cstddef>
#include <map>
#include <string>

namespace pf::bench::peer {

/// What one direct library call gave.
struct PeerResult {
  std::size_t faces = 0;     ///< triangles the library returned
  std::size_t vertices = 0;  ///< vertices of the library's output (the input points where its
                             ///< faces index them)
  /// Seconds: "library" (the library calls being compared, nothing else, up to freeing the
  /// library's own structures: a user's program pays that at the end of the scope, and
  /// pointfan counts it so), "conversion" (pointfan's cloud to the library's types, not in
  /// the comparison), "spacing" where the library's own example computes one (CGAL's
  /// compute_average_spacing for Poisson), "release" where the freeing is a step of its own.
  std::map<std::string, double> seconds;
  std::map<std::string, double> parameters;    ///< every parameter the call used, by name
  std::map<std::string, std::string> choices;  ///< modes and sources of parameters, by name
};

/// CGAL::advancing_front_surface_reconstruction(points, back_inserter(facets)) over Epick, at
/// its defaults (radius_ratio_bound 5, beta 0.52). Library time: that call.
PeerResult runCgalDelaunay(const pointcloud::PointCloud& cloud, unsigned seed);

/// CGAL's alpha-shapes example with find_optimal_alpha(1): Alpha_shape_3 in REGULARIZED mode
/// at alpha 0, set to the smallest alpha with one solid component, its REGULAR facets.
/// Library time: the shape's construction, the search, the facets and freeing the shape.
PeerResult runCgalAlpha(const pointcloud::PointCloud& cloud, unsigned seed);

/// CGAL's Poisson example: compute_average_spacing<Sequential_tag>(points, 6) (seconds
/// "spacing"), then poisson_surface_reconstruction_delaunay(..., spacing) at its defaults
/// (sm_angle 20, sm_radius 30, sm_distance 0.375) into a CGAL::Surface_mesh, with the cloud's
/// normals. Library time: the Poisson call. Throws InputError without normals,
/// std::runtime_error when CGAL reports failure.
PeerResult runCgalPoisson(const pointcloud::PointCloud& cloud, unsigned seed);

/// PCL's greedy projection tutorial (mu 2.5, 100 neighbours, surface angle pi/4, angles pi/18
/// to 2 pi/3, no normal consistency) with a search radius of 4 `spacing` (model units; PCL has
/// no default), pcl::PointNormal input with the cloud's normals, pcl::search::KdTree. Library
/// time: the tree's setInputCloud and reconstruct, and freeing both objects. Throws
/// InputError without normals.
PeerResult runPclGp3(const pointcloud::PointCloud& cloud, double spacing);

/// pcl::MarchingCubesHoppe<pcl::PointNormal> as default-constructed (32^3 grid, iso level 0,
/// no grid extension, no distance cut-off), given only its input and a pcl::search::KdTree.
/// Library time: the tree's setInputCloud and reconstruct, and freeing both objects. Throws
/// InputError without normals.
PeerResult runPclHoppe(const pointcloud::PointCloud& cloud);

/// open3d::geometry::TriangleMesh::CreateFromPointCloudBallPivoting(cloud, {r, 2 r, 4 r}),
/// r = 1.5 `spacing` (model units; Open3D has no default), on an Open3D PointCloud with the
/// cloud's normals. Library time: that call. Throws InputError without normals.
PeerResult runOpen3dBpa(const pointcloud::PointCloud& cloud, double spacing);

}  // namespace pf::bench::peer
