#include "pointcloud/normals.h"

#include "pointcloud/knn.h"
#include "pointcloud/morton.h"
#include "pointcloud/orientation.h"

#include <chrono>

namespace pf::pointcloud {

namespace {

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

NormalResult computeInGivenOrder(const PointCloud& cloud, const NormalOptions& options) {
  NormalResult result;
  auto start = std::chrono::steady_clock::now();
  result.neighbourhoods = computeNeighbourhoods(cloud.positions, options.neighbourhood);
  result.secondsNeighbourhoods = secondsSince(start);

  // The plane fits are part of the neighbourhood step (the angle criterion needs the plane);
  // what is left here is taking them over as the unoriented normals.
  start = std::chrono::steady_clock::now();
  result.normals = result.neighbourhoods.planeNormals;
  result.secondsNormals = secondsSince(start);

  start = std::chrono::steady_clock::now();
  reportProgress(options.neighbourhood.progress, "orientation", 0.0);
  switch (options.orientation) {
    case Orientation::MinimalSpanningTree:
      result.components = orientByMinimalSpanningTree(
          cloud.positions, result.neighbourhoods, result.normals, options.neighbourhood.threads);
      break;
    case Orientation::TowardsScanner:
      orientTowardsScanners(cloud, result.normals);
      break;
    case Orientation::None:
      break;
  }
  alignRingsWithNormals(result.neighbourhoods, result.normals, options.neighbourhood.threads);
  reportProgress(options.neighbourhood.progress, "orientation", 1.0);
  result.secondsOrientation = secondsSince(start);
  return result;
}

void requireScanners(const PointCloud& cloud, const NormalOptions& options) {
  // Checked before the long neighbourhood step, so that a bad request fails at once.
  if (options.orientation == Orientation::TowardsScanner && cloud.scanners.empty())
    throw InputError("orientation towards the scanner: the cloud has no scanner positions");
}

}  // namespace

NormalResult computeOrientedNormalsInGivenOrder(const PointCloud& cloud,
                                                const NormalOptions& options) {
  validate(options.neighbourhood);  // before any work, like every entry point
  requireScanners(cloud, options);
  return computeInGivenOrder(cloud, options);
}

NormalResult computeOrientedNormalsInMortonOrder(const PointCloud& cloud,
                                                 const NormalOptions& options,
                                                 std::vector<std::uint32_t>& order,
                                                 std::vector<Eigen::Vector3d>* sortedPositions) {
  validate(options.neighbourhood);  // before any work, like every entry point
  // Named by the caller's index, before the points are reordered.
  requireFinitePositions(cloud.positions);
  requireScanners(cloud, options);
  const auto start = std::chrono::steady_clock::now();
  order = mortonOrder(cloud.positions, options.neighbourhood.threads);
  const std::size_t n = cloud.size();
  // Only what the computation reads: positions, and scan ids with scanners for TowardsScanner.
  PointCloud sorted;
  sorted.positions.resize(n);
  for (std::size_t s = 0; s < n; ++s) sorted.positions[s] = cloud.positions[order[s]];
  if (options.orientation == Orientation::TowardsScanner) {
    sorted.scanners = cloud.scanners;
    if (cloud.hasScanIds()) {
      sorted.scanIds.resize(n);
      for (std::size_t s = 0; s < n; ++s) sorted.scanIds[s] = cloud.scanIds[order[s]];
    }
  }
  const double sorting = secondsSince(start);
  NormalResult result = computeInGivenOrder(sorted, options);
  result.secondsNeighbourhoods += sorting;
  if (sortedPositions) *sortedPositions = std::move(sorted.positions);
  return result;
}

NormalResult computeOrientedNormals(const PointCloud& cloud, const NormalOptions& options) {
  std::vector<std::uint32_t> order;
  NormalResult sorted = computeOrientedNormalsInMortonOrder(cloud, options, order);
  // Back to the caller's order: entry order[s] takes slot s, ring members become indices.
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = cloud.size();
  const Neighbourhoods& nb = sorted.neighbourhoods;
  NormalResult result;
  result.components = sorted.components;
  result.secondsNeighbourhoods = sorted.secondsNeighbourhoods;
  result.secondsNormals = sorted.secondsNormals;
  result.normals.resize(n);
  Neighbourhoods& out = result.neighbourhoods;
  out.offsets.assign(n + 1, 0);
  out.boundary.resize(n);
  out.planeNormals.resize(n);
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t i = order[s];
    result.normals[i] = sorted.normals[s];
    out.boundary[i] = nb.boundary[s];
    out.planeNormals[i] = nb.planeNormals[s];
    out.offsets[i + 1] = nb.offsets[s + 1] - nb.offsets[s];
  }
  for (std::size_t i = 0; i < n; ++i) out.offsets[i + 1] += out.offsets[i];
  out.indices.resize(nb.indices.size());
  for (std::size_t s = 0; s < n; ++s) {
    std::uint64_t at = out.offsets[order[s]];
    for (std::uint32_t q : nb.ring(s)) out.indices[at++] = order[q];
  }
  result.secondsOrientation = sorted.secondsOrientation + secondsSince(start);
  return result;
}

}  // namespace pf::pointcloud
