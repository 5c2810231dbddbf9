#include "pointcloud/sampling.h"

#include "pointcloud/progress.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

namespace pf::pointcloud {

namespace {

// A uniform double in [0, 1) from the top 53 bits: unlike std::uniform_real_distribution its
// values are fixed by the standard engine alone, so samples repeat across standard libraries.
double uniform01(std::mt19937_64& rng) {
  return double(rng() >> 11) * 0x1.0p-53;
}

}  // namespace

PointCloud sampleSurface(const TriangleMesh& mesh, std::size_t n, std::uint64_t seed) {
  const auto& v = mesh.vertices.positions;
  const std::size_t faces = mesh.faces.size();
  std::vector<double> cumulative(faces);
  double total = 0;
  for (std::size_t f = 0; f < faces; ++f) {
    const Triangle& t = mesh.faces[f];
    for (int c = 0; c < 3; ++c)
      if (t[c] >= v.size())
        throw InputError("sampling: face " + std::to_string(f) + " uses vertex " +
                         std::to_string(t[c]) + ", the mesh has " + std::to_string(v.size()));
    // Relative to the first corner: the area of a small face far from the origin stays exact.
    const double area = 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    if (std::isfinite(area)) total += area;
    cumulative[f] = total;
  }
  if (!(total > 0))
    throw InputError("sampling: the mesh has no face of positive area (" + std::to_string(faces) +
                     " faces)");

  const bool vertexNormals = mesh.vertices.hasNormals();
  const bool colours = mesh.vertices.hasColors();
  PointCloud out;
  out.positions.resize(n);
  out.normals.resize(n);
  if (colours) out.colors.resize(n);
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    const double target = uniform01(rng) * total;
    std::size_t f = std::size_t(std::upper_bound(cumulative.begin(), cumulative.end(), target) -
                                cumulative.begin());
    f = std::min(f, faces - 1);
    const Triangle& t = mesh.faces[f];
    // Uniform in the triangle: w = (1 - sqrt(r1), sqrt(r1) (1 - r2), sqrt(r1) r2).
    const double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    const double w0 = 1 - r1, w1 = r1 * (1 - r2), w2 = r1 * r2;
    const Eigen::Vector3d e1 = v[t[1]] - v[t[0]], e2 = v[t[2]] - v[t[0]];
    out.positions[i] = v[t[0]] + w1 * e1 + w2 * e2;
    Eigen::Vector3d normal = e1.cross(e2).normalized();
    if (vertexNormals) {
      const auto& vn = mesh.vertices.normals;
      const Eigen::Vector3d interpolated =
          (w0 * vn[t[0]] + w1 * vn[t[1]] + w2 * vn[t[2]]).cast<double>();
      if (interpolated.norm() > 1e-12) normal = interpolated.normalized();
    }
    out.normals[i] = normal.cast<float>();
    if (colours) {
      const auto& c = mesh.vertices.colors;
      out.colors[i] = float(w0) * c[t[0]] + float(w1) * c[t[1]] + float(w2) * c[t[2]];
    }
  }
  return out;
}

}  // namespace pf::pointcloud
