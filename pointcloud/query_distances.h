#pragma once
// Distances from a few query positions to their k nearest points of a large set: the scan of
// the tiled driver (python/pointfan/distributed.py) sizes its halo from them.

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// The distances (model units) from each of `queries` to its k nearest of `points`, nearest
/// first: queries.size() rows of k, row-major, +inf where `points` has fewer than k points. A
/// query equal to a point finds it at distance 0; distances are sqrt of (p - q).squaredNorm(),
/// as KnnIndex computes them, and exact (the k smallest of all n).
///
/// Built for few queries against many points (the driver's 512 against a chunk of 2 * 10^6):
/// a kd-tree over the points costs some 0.26 us per point to build and a query microseconds,
/// so the build is nearly all of it. Here a tree over every 16th point gives each query an
/// upper bound on its k-th distance (a subset's k-th nearest is no nearer), and the points are
/// binned once in a uniform grid (a counting sort); a query then ranks the points of the cells
/// within its bound. Where the queries are not few (more than n / 64), a KnnIndex answers them.
/// `points` is n positions (a pointer, so that the Python module passes a NumPy chunk without a
/// copy). Throws InputError when k < 1 or a point or query has a coordinate that is not finite.
std::vector<double> queryNeighbourDistances(const Eigen::Vector3d* points, std::size_t n,
                                            const std::vector<Eigen::Vector3d>& queries, int k,
                                            int threads = 0);
/// The same for the points of a vector.
inline std::vector<double> queryNeighbourDistances(const std::vector<Eigen::Vector3d>& points,
                                                   const std::vector<Eigen::Vector3d>& queries,
                                                   int k, int threads = 0) {
  return queryNeighbourDistances(points.data(), points.size(), queries, k, threads);
}

}  // namespace pf::pointcloud
