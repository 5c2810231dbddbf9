#pragma once
// The CGAL side of the smoothing benchmark, behind plain Eigen types so that CGAL's headers
// stay in cgal_peer.cpp.

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace pf::bench {

/// CGAL::jet_smooth_point_set (Parallel_if_available_tag) on `points`, in place, one pass
/// with `k` neighbours; returns the seconds it took.
double cgalJetSmooth(std::vector<Eigen::Vector3d>& points, int k);

/// CGAL::jet_estimate_normals with `k` neighbours, each normal flipped to agree with the
/// matching entry of `orientation` (CGAL's normals are unoriented; a scanner knows the side);
/// returns the seconds it took (the orientation flip excluded).
double cgalJetNormals(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector3f>& orientation, int k,
                      std::vector<Eigen::Vector3d>& normals);

/// CGAL::bilateral_smooth_point_set (Parallel_if_available_tag) with `k` neighbours and the
/// default sharpness angle of 30 degrees, one pass, in place (points and normals); returns the
/// seconds it took.
double cgalBilateralSmooth(std::vector<Eigen::Vector3d>& points,
                           std::vector<Eigen::Vector3d>& normals, int k);

/// Unsigned distance from points to a triangle mesh, with CGAL's AABB tree.
class MeshDistance {
 public:
  MeshDistance(const std::vector<Eigen::Vector3d>& vertices,
               const std::vector<std::array<std::uint32_t, 3>>& faces);
  ~MeshDistance();
  /// Distance of every point (model units), computed in parallel.
  std::vector<double> distances(const std::vector<Eigen::Vector3d>& points) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pf::bench
