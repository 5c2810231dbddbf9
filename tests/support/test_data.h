#pragma once
// Shared helpers of the test suite: where the data is, temporary folders, analytic shapes.

#include "pointcloud/point_cloud.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace pf::test {

/// The Stanford scans: `<dir>/<relative>` if it exists, where `<dir>` is the environment variable
/// PF_SHARED_DATA_DIR, else the CMake option of the same name (default `../shared/data` beside
/// the source tree); nullopt when absent (the caller skips with a message).
std::optional<std::filesystem::path> sharedData(const std::string& relative);

/// The set-up's default data (the unpacked CGAL demo data, `<data>/meshes/bunny00.off`), found
/// through PF_DATA_DIR or the build's default; nullopt when absent.
std::optional<std::filesystem::path> defaultData(const std::string& relative);

/// Skips the current test, saying which file it looked for, when `path` is empty.
#define PF_REQUIRE_DATA(var, expr)                                             \
  const auto var##_opt = (expr);                                               \
  if (!var##_opt)                                                              \
    GTEST_SKIP() << "test data not found: " #expr                              \
                    " (default data: run scripts/setup; "                      \
                    "Stanford scans: set PF_SHARED_DATA_DIR, see the README)"; \
  const std::filesystem::path var = *var##_opt

/// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// An nx x ny grid in the z = 0 plane with the given spacing, row-major, starting at origin.
pointcloud::PointCloud planeGrid(int nx, int ny, double spacing = 1.0);

/// n points uniformly at random on the sphere of `radius` about `center` (fixed seed); with
/// `withNormals`, exact outward normals.
pointcloud::PointCloud sphere(std::size_t n, double radius = 1.0,
                              const Eigen::Vector3d& center = Eigen::Vector3d::Zero(),
                              std::uint64_t seed = 1, bool withNormals = false);

/// n points on a Fibonacci spiral on the sphere (near-uniform spacing), exact normals optional.
pointcloud::PointCloud fibonacciSphere(std::size_t n, double radius = 1.0,
                                       const Eigen::Vector3d& center = Eigen::Vector3d::Zero(),
                                       bool withNormals = false);

/// n points uniformly at random (by area) on the torus with radii R > r about the z axis.
pointcloud::PointCloud torus(std::size_t n, double R, double r, std::uint64_t seed = 1,
                             bool withNormals = false);

/// n points at random on the height field z = 0.15 sin(6x) cos(5y) over the unit square (fixed
/// by `seed`): no symmetric ties, real curvature.
pointcloud::PointCloud bumpySurface(std::size_t n, std::uint64_t seed);

/// Squared distance evaluated as dx*dx + dy*dy + dz*dz, left to right: the arithmetic of the
/// core's kd-tree (pointcloud/kd_tree.h), so that brute force agrees with it bit for bit.
double squaredLeftToRight(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// A triangle's corners in ascending order: the same key for every rotation and orientation of
/// it (the sets of triangles the fan tests compare).
using TriangleKey = std::array<std::uint32_t, 3>;
inline TriangleKey sortedKey(const pointcloud::Triangle& t) {
  TriangleKey k{t[0], t[1], t[2]};
  std::sort(k.begin(), k.end());
  return k;
}

}  // namespace pf::test
