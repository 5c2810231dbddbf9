#include "tests/support/test_data.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <random>

namespace pf::test {

namespace fs = std::filesystem;

std::optional<fs::path> sharedData(const std::string& relative) {
  // The environment variable first, so that a built test suite can be pointed at the scans
  // without reconfiguring; then the folder the build was configured with.
  if (const char* env = std::getenv("PF_SHARED_DATA_DIR"); env && *env) {
    fs::path p = fs::path(env) / relative;
    if (fs::exists(p)) return p;
  }
  fs::path p = fs::path(PF_SHARED_DATA_DIR) / relative;
  if (fs::exists(p)) return p;
  return std::nullopt;
}

std::optional<fs::path> defaultData(const std::string& relative) {
  if (const char* env = std::getenv("PF_DATA_DIR")) {
    fs::path p = fs::path(env) / relative;
    if (fs::exists(p)) return p;
  }
  fs::path p = fs::path(PF_DEFAULT_DATA_DIR) / relative;
  if (fs::exists(p)) return p;
  return std::nullopt;
}

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  path_ = fs::temp_directory_path() /
          ("pointfan-test-" + std::to_string(rd()) + "-" + std::to_string(counter++));
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

pointcloud::PointCloud planeGrid(int nx, int ny, double spacing) {
  pointcloud::PointCloud c;
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) c.positions.emplace_back(x * spacing, y * spacing, 0.0);
  return c;
}

pointcloud::PointCloud sphere(std::size_t n, double radius, const Eigen::Vector3d& center,
                              std::uint64_t seed, bool withNormals) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  pointcloud::PointCloud c;
  c.positions.reserve(n);
  while (c.positions.size() < n) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    const double len = d.norm();
    if (len < 1e-12) continue;
    d /= len;
    c.positions.push_back(center + radius * d);
    if (withNormals) c.normals.push_back(d.cast<float>());
  }
  return c;
}

pointcloud::PointCloud fibonacciSphere(std::size_t n, double radius, const Eigen::Vector3d& center,
                                       bool withNormals) {
  pointcloud::PointCloud c;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * double(i);
    Eigen::Vector3d d(r * std::cos(phi), r * std::sin(phi), z);
    c.positions.push_back(center + radius * d);
    if (withNormals) c.normals.push_back(d.cast<float>());
  }
  return c;
}

pointcloud::PointCloud torus(std::size_t n, double R, double r, std::uint64_t seed,
                             bool withNormals) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 2.0 * M_PI), acc(0.0, 1.0);
  pointcloud::PointCloud c;
  while (c.positions.size() < n) {
    const double theta = u(rng), phi = u(rng);
    // Area element is proportional to R + r cos(phi): rejection sampling keeps it uniform.
    if (acc(rng) > (R + r * std::cos(phi)) / (R + r)) continue;
    Eigen::Vector3d ring(std::cos(theta), std::sin(theta), 0.0);
    Eigen::Vector3d normal = std::cos(phi) * ring + Eigen::Vector3d(0, 0, std::sin(phi));
    c.positions.push_back(R * ring + r * normal);
    if (withNormals) c.normals.push_back(normal.cast<float>());
  }
  return c;
}

pointcloud::PointCloud bumpySurface(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  pointcloud::PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    c.positions.emplace_back(x, y, 0.15 * std::sin(6 * x) * std::cos(5 * y));
  }
  return c;
}

double squaredLeftToRight(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  double r = 0;
  for (int i = 0; i < 3; ++i) {
    const double d = a[i] - b[i];
    r += d * d;
  }
  return r;
}

}  // namespace pf::test
