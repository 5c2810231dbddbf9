// open3d-bpa peer: Open3D's ball pivoting as its documentation calls it
// (TriangleMesh::CreateFromPointCloudBallPivoting on a PointCloud with normals, a list of
// radii), Open3D's logging quieted as baselines/open3d_adapter.h does.

#include "bench/baselines/peer.h"
#include "pointcloud/progress.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>

#include <chrono>
#include <string>
#include <vector>

namespace pf::bench::peer {

namespace {

// Open3D has no default radii; the smallest is this many median spacings, then twice and four
// times that (see peer.h).
constexpr double kBpaRadiusSpacings = 1.5;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

PeerResult runOpen3dBpa(const pointcloud::PointCloud& cloud, double spacing) {
  if (!cloud.hasNormals()) throw InputError("points: open3d-bpa needs normals (nx ny nz)");
  PeerResult result;
  auto start = std::chrono::steady_clock::now();
  open3d::geometry::PointCloud points;
  points.points_ = cloud.positions;
  points.normals_.reserve(cloud.size());
  for (const auto& n : cloud.normals) points.normals_.push_back(n.cast<double>());
  result.seconds["conversion"] = secondsSince(start);

  const double r = kBpaRadiusSpacings * spacing;
  const std::vector<double> radii = {r, 2 * r, 4 * r};
  // Open3D prints to stdout at its default level; errors still arrive as exceptions.
  open3d::utility::VerbosityContextManager quiet(open3d::utility::VerbosityLevel::Error);
  quiet.Enter();
  start = std::chrono::steady_clock::now();
  const auto mesh = open3d::geometry::TriangleMesh::CreateFromPointCloudBallPivoting(points, radii);
  result.seconds["library"] = secondsSince(start);
  quiet.Exit();

  result.faces = mesh ? mesh->triangles_.size() : 0;
  result.vertices = mesh ? mesh->vertices_.size() : 0;
  for (std::size_t i = 0; i < radii.size(); ++i)
    result.parameters["bpa_radius_" + std::to_string(i)] = radii[i];
  result.parameters["bpa_radius_spacings"] = kBpaRadiusSpacings;
  return result;
}

}  // namespace pf::bench::peer
