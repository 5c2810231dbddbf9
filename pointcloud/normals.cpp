#include "pointcloud/normals.h"

#include "pointcloud/orientation.h"

#include <chrono>

namespace pf::pointcloud {

namespace {

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

NormalResult computeOrientedNormals(const PointCloud& cloud, const NormalOptions& options) {
  // Checked before the long neighbourhood step, so that a bad request fails at once.
  if (options.orientation == Orientation::TowardsScanner && cloud.scanners.empty())
    throw InputError("orientation towards the scanner: the cloud has no scanner positions");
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
      result.components =
          orientByMinimalSpanningTree(cloud.positions, result.neighbourhoods, result.normals);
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

}  // namespace pf::pointcloud
