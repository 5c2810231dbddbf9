#include "tests/eval/shapes.h"

#include <algorithm>
#include <cmath>

namespace pf::test {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

pointcloud::TriangleMesh uvSphere(double radius, int rings, int segments,
                                  const Eigen::Vector3d& center) {
  pointcloud::TriangleMesh mesh;
  auto& v = mesh.vertices;
  v.positions.push_back(center + Eigen::Vector3d(0, 0, radius));
  v.normals.push_back(Eigen::Vector3f(0, 0, 1));
  for (int r = 1; r < rings; ++r) {
    const double theta = kPi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2.0 * kPi * s / segments;
      const Eigen::Vector3d n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                              std::cos(theta));
      v.positions.push_back(center + radius * n);
      v.normals.push_back(n.cast<float>());
    }
  }
  v.positions.push_back(center + Eigen::Vector3d(0, 0, -radius));
  v.normals.push_back(Eigen::Vector3f(0, 0, -1));
  const std::uint32_t south = std::uint32_t(v.positions.size() - 1);
  auto ring = [&](int r, int s) { return std::uint32_t(1 + (r - 1) * segments + (s % segments)); };
  for (int s = 0; s < segments; ++s) mesh.faces.push_back({0, ring(1, s), ring(1, s + 1)});
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      mesh.faces.push_back({ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)});
      mesh.faces.push_back({ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)});
    }
  }
  for (int s = 0; s < segments; ++s) {
    mesh.faces.push_back({ring(rings - 1, s), south, ring(rings - 1, s + 1)});
  }
  return mesh;
}

double uvSphereChordError(double radius, int rings, int segments) {
  // A face's circumscribed circle lies on the sphere; the face is at most the sagitta of the
  // largest angular step (the quad diagonal spans both steps) away from it.
  const double dTheta = kPi / rings, dPhi = 2.0 * kPi / segments;
  const double half = 0.5 * std::sqrt(dTheta * dTheta + dPhi * dPhi);
  return radius * (1.0 - std::cos(half));
}

pointcloud::TriangleMesh square(double side, double z) {
  pointcloud::TriangleMesh mesh;
  const double h = 0.5 * side;
  mesh.vertices.positions = {{-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

pointcloud::TriangleMesh translated(pointcloud::TriangleMesh mesh, const Eigen::Vector3d& offset) {
  for (auto& p : mesh.vertices.positions) p += offset;
  return mesh;
}

}  // namespace pf::test
