// CSG classifier benchmark: `csg_classifier_bench [--repeat 3] [--threads T] [--json PATH]
// [--mesh bunny00.off] [--scale 1]` (--help lists them with their defaults).
// Compares the two inside/outside classifiers of `pointfan csg` (pointcloud/csg.h), Section
// 6.3's walk along the Section 3 tree (`tree`) and the ray-parity votes (`rays`), point by point
// against the true answer: on near-uniform (Fibonacci) and uniformly random spheres, on a random
// torus with a sphere, a near-uniform one with a sphere, and on a sample of a closed reconstruction
// of the Stanford bunny (CGAL's bunny00.off, no border edge) with a sphere. For every case,
// classifier and direction (A in B, B in A) it counts the points farther than two sample spacings
// of the other surface (`beyond`) and those within (`band`), the misclassified ones of each, and
// how far the farthest misclassified point lies from the other surface (in its spacings); times are
// the medians of
// --repeat runs of csg(), the classifiers alternating. Prints one JSON object
// (bench/bench_report.h) and the table of the README on stderr.

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "bench/thread_limit.h"
#include "pointcloud/csg.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/sampling.h"
#include "pointcloud/triangle_distance.h"

#include <oneapi/tbb/parallel_for.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace pf;
using Vec = Eigen::Vector3d;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

pointcloud::PointCloud randomSphere(std::size_t n, double radius, const Vec& center,
                                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss;
  pointcloud::PointCloud c;
  for (std::size_t i = 0; i < n; ++i)
    c.positions.push_back(center + radius * Vec(gauss(rng), gauss(rng), gauss(rng)).normalized());
  return c;
}

pointcloud::PointCloud fibonacciSphere(std::size_t n, double radius, const Vec& center) {
  pointcloud::PointCloud c;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    c.positions.push_back(center + radius * Vec(r * std::cos(golden * double(i)),
                                                r * std::sin(golden * double(i)), z));
  }
  return c;
}

// n points uniformly by area on the torus of radii R > r about the z axis (rejection of the
// angle of the tube by the circumference it sweeps).
pointcloud::PointCloud randomTorus(std::size_t n, double R, double r, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI), unit(0, 1);
  pointcloud::PointCloud c;
  while (c.size() < n) {
    const double u = angle(rng), v = angle(rng);
    if (unit(rng) * (R + r) > R + r * std::cos(v)) continue;
    c.positions.emplace_back((R + r * std::cos(v)) * std::cos(u),
                             (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
  }
  return c;
}

// About n points near-uniformly on the same torus: rings of the tube at even angles, each with
// points in proportion to its circumference, every other ring staggered by half a step.
pointcloud::PointCloud regularTorus(std::size_t n, double R, double r) {
  const double step = std::sqrt(4 * M_PI * M_PI * R * r / double(n));
  const int rings = int(std::lround(2 * M_PI * r / step));
  pointcloud::PointCloud c;
  for (int j = 0; j < rings; ++j) {
    const double v = 2 * M_PI * j / rings, rho = R + r * std::cos(v);
    const int m = int(std::lround(2 * M_PI * rho / step));
    for (int i = 0; i < m; ++i) {
      const double u = 2 * M_PI * (i + 0.5 * (j % 2)) / m;
      c.positions.emplace_back(rho * std::cos(u), rho * std::sin(u), r * std::sin(v));
    }
  }
  return c;
}

// A solid with its true inside test and distance to its surface.
struct Solid {
  std::function<bool(const Vec&)> inside;
  std::function<double(const Vec&)> distance;
  double spacing = 0;  // of the cloud sampling its surface: sqrt(area / points)
};

Solid sphereSolid(const Vec& c, double radius, std::size_t n) {
  return {[=](const Vec& p) { return (p - c).norm() < radius; },
          [=](const Vec& p) { return std::abs((p - c).norm() - radius); },
          std::sqrt(4 * M_PI * radius * radius / double(n))};
}

Solid torusSolid(double R, double r, std::size_t n) {
  auto tube = [=](const Vec& p) { return std::hypot(std::hypot(p.x(), p.y()) - R, p.z()); };
  return {[=](const Vec& p) { return tube(p) < r; },
          [=](const Vec& p) { return std::abs(tube(p) - r); },
          std::sqrt(4 * M_PI * M_PI * R * r / double(n))};
}

// The solid of a closed triangle mesh: inside by the parity of crossings along +x, +y and +z
// (majority, for rays through an edge), each over a 2D grid of the triangles' projections;
// distance from the triangles incident to the 8 nearest vertices.
class MeshSolid {
 public:
  MeshSolid(const pointcloud::TriangleMesh& mesh) : v_(mesh.vertices.positions), f_(mesh.faces) {
    lo_ = hi_ = v_.front();
    for (const Vec& p : v_) lo_ = lo_.cwiseMin(p), hi_ = hi_.cwiseMax(p);
    for (int axis = 0; axis < 3; ++axis) {
      auto& cells = cells_[axis];
      cells.assign(kGrid * kGrid, {});
      for (std::uint32_t t = 0; t < f_.size(); ++t) {
        Eigen::Vector2d a = uv(v_[f_[t][0]], axis), b = a;
        for (int k = 1; k < 3; ++k)
          a = a.cwiseMin(uv(v_[f_[t][k]], axis)), b = b.cwiseMax(uv(v_[f_[t][k]], axis));
        const auto [i0, j0] = cell(a, axis);
        const auto [i1, j1] = cell(b, axis);
        for (int i = i0; i <= i1; ++i)
          for (int j = j0; j <= j1; ++j) cells[i * kGrid + j].push_back(t);
      }
    }
    incident_.resize(v_.size());
    for (std::uint32_t t = 0; t < f_.size(); ++t)
      for (int k = 0; k < 3; ++k) incident_[f_[t][k]].push_back(t);
    knn_ = std::make_unique<pointcloud::KnnIndex>(v_, 0);
  }
  bool inside(const Vec& p) const {
    int odd = 0;
    for (int axis = 0; axis < 3; ++axis) odd += parity(p, axis);
    return odd >= 2;
  }
  double distance(const Vec& p) const {
    double best = INFINITY;
    for (const auto& nb : knn_->nearest(p, 8))
      for (std::uint32_t t : incident_[nb.index])
        best = std::min(
            best, pointcloud::pointTriangleDistance(p, v_[f_[t][0]], v_[f_[t][1]], v_[f_[t][2]]));
    return best;
  }
  double area() const {
    double a = 0;
    for (const auto& t : f_) a += 0.5 * (v_[t[1]] - v_[t[0]]).cross(v_[t[2]] - v_[t[0]]).norm();
    return a;
  }
  Vec lo() const { return lo_; }
  Vec hi() const { return hi_; }

 private:
  static constexpr int kGrid = 256;
  Eigen::Vector2d uv(const Vec& p, int axis) const {
    return {p[(axis + 1) % 3], p[(axis + 2) % 3]};
  }
  std::pair<int, int> cell(const Eigen::Vector2d& q, int axis) const {
    const Eigen::Vector2d l = uv(lo_, axis), h = uv(hi_, axis);
    auto at = [&](double x, double a, double b) {
      return std::clamp(int((x - a) / (b - a) * kGrid), 0, kGrid - 1);
    };
    return {at(q.x(), l.x(), h.x()), at(q.y(), l.y(), h.y())};
  }
  int parity(const Vec& p, int axis) const {
    const Eigen::Vector2d q = uv(p, axis);
    const auto [i, j] = cell(q, axis);
    int count = 0;
    for (std::uint32_t t : cells_[axis][i * kGrid + j]) {
      const Vec &a = v_[f_[t][0]], &b = v_[f_[t][1]], &c = v_[f_[t][2]];
      const Eigen::Vector2d a2 = uv(a, axis), b2 = uv(b, axis), c2 = uv(c, axis);
      auto cross = [](const Eigen::Vector2d& x, const Eigen::Vector2d& y) {
        return x.x() * y.y() - x.y() * y.x();
      };
      const double area = cross(b2 - a2, c2 - a2);
      if (area == 0) continue;
      const double wa = cross(b2 - q, c2 - q) / area, wb = cross(c2 - q, a2 - q) / area;
      const double wc = 1 - wa - wb;
      if (wa < 0 || wb < 0 || wc < 0) continue;
      if (wa * a[axis] + wb * b[axis] + wc * c[axis] > p[axis]) ++count;
    }
    return count & 1;
  }
  const std::vector<Vec>& v_;
  const std::vector<pointcloud::Triangle>& f_;
  Vec lo_, hi_;
  std::vector<std::vector<std::uint32_t>> cells_[3];
  std::vector<std::vector<std::uint32_t>> incident_;
  std::unique_ptr<pointcloud::KnnIndex> knn_;
};

struct Case {
  std::string name;
  pointcloud::PointCloud a, b;
  Solid solidA, solidB;
};

// Misclassified points of `points` against `other` (beyond and within two of its spacings).
nlohmann::json score(const std::vector<Vec>& points, const std::vector<std::uint8_t>& inside,
                     const Solid& other) {
  const std::size_t n = points.size();
  std::vector<std::uint8_t> wrong(n), beyond(n);
  std::vector<double> distance(n);
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    distance[i] = other.distance(points[i]);
    beyond[i] = distance[i] > 2 * other.spacing;
    wrong[i] = (inside[i] != 0) != other.inside(points[i]);
  });
  std::size_t nBeyond = 0, wrongBeyond = 0, wrongBand = 0;
  double farthest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    nBeyond += beyond[i];
    (beyond[i] ? wrongBeyond : wrongBand) += wrong[i];
    if (wrong[i]) farthest = std::max(farthest, distance[i] / other.spacing);
  }
  return {{"beyond", nBeyond},
          {"wrong_beyond", wrongBeyond},
          {"band", n - nBeyond},
          {"wrong_band", wrongBand},
          {"wrong_farthest_spacings", farthest}};
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0, repeat = 3;
  double scale = 1;
  std::string jsonPath, meshPath = std::string(PF_SOURCE_DIR) + "/data/meshes/bunny00.off";
  CLI::App app{"CSG classifiers (tree walk of Section 6.3, ray votes) against the true answer"};
  app.add_option("--threads", threads, "Threads (0 = all cores)")->capture_default_str();
  app.add_option("--json", jsonPath, "Write the JSON to this file instead of stdout (- = stdout)");
  app.add_option("--mesh", meshPath, "Closed mesh sampled for the last case")
      ->capture_default_str();
  app.add_option("--scale", scale, "Multiplies every case's point counts")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--repeat", repeat, "Runs of every classifier on every case")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  const pf::bench::ThreadLimit limit(threads);
  nlohmann::json out = pf::bench::reportHeader(repeat);
  out["order"] = "per case: tree_every_edge, tree, rays, repeated";
  out["threads"] = {{"pointfan", pf::bench::ThreadLimit::active()}};
  auto count = [&](double n) { return std::size_t(std::llround(n * scale)); };

  std::vector<Case> cases;
  const Vec ca(0, 0, 0), cb(0.9, 0.3, -0.2);
  {
    const std::size_t na = count(6000), nb = count(5000);
    cases.push_back({"Fibonacci spheres", fibonacciSphere(na, 1.0, ca),
                     fibonacciSphere(nb, 0.8, cb), sphereSolid(ca, 1.0, na),
                     sphereSolid(cb, 0.8, nb)});
  }
  for (const std::uint64_t seed : {11u, 12u, 13u}) {
    const std::size_t na = count(30000), nb = count(20000);
    cases.push_back({"random spheres " + std::to_string(seed), randomSphere(na, 1.0, ca, seed),
                     randomSphere(nb, 0.8, cb, seed + 100), sphereSolid(ca, 1.0, na),
                     sphereSolid(cb, 0.8, nb)});
  }
  const Vec ct(1.0, 0.0, 0.2);
  {
    const std::size_t na = count(40000), nb = count(20000);
    cases.push_back({"random torus, sphere", randomTorus(na, 1.0, 0.35, 7),
                     fibonacciSphere(nb, 0.5, ct), torusSolid(1.0, 0.35, na),
                     sphereSolid(ct, 0.5, nb)});
  }
  {
    const pointcloud::PointCloud torus = regularTorus(count(40000), 1.0, 0.35);
    const std::size_t nb = count(20000);
    cases.push_back({"regular torus, sphere", torus, fibonacciSphere(nb, 0.5, ct),
                     torusSolid(1.0, 0.35, torus.size()), sphereSolid(ct, 0.5, nb)});
  }
  std::unique_ptr<pointcloud::TriangleMesh> mesh;
  std::unique_ptr<MeshSolid> meshSolid;
  if (std::filesystem::exists(meshPath)) {
    mesh = std::make_unique<pointcloud::TriangleMesh>(pointcloud::readMesh(meshPath));
    meshSolid = std::make_unique<MeshSolid>(*mesh);
    const std::size_t na = count(100000), nb = count(60000);
    const Vec c = 0.5 * (meshSolid->lo() + meshSolid->hi());
    const double radius = 0.25 * (meshSolid->hi() - meshSolid->lo()).maxCoeff();
    const MeshSolid* m = meshSolid.get();
    Solid bunny{[m](const Vec& p) { return m->inside(p); },
                [m](const Vec& p) { return m->distance(p); }, std::sqrt(m->area() / double(na))};
    cases.push_back({std::filesystem::path(meshPath).filename().string() + " sample, sphere",
                     pointcloud::sampleSurface(*mesh, na, 5), fibonacciSphere(nb, radius, c), bunny,
                     sphereSolid(c, radius, nb)});
  } else {
    out["skipped"] = meshPath + " not found";
  }

  std::fprintf(stderr,
               "| case | points A + B | classifier | wrong beyond 2 spacings | wrong in band | "
               "farthest wrong (spacings) | seconds |\n|---|---:|---|---:|---:|---:|---:|\n");
  for (const Case& c : cases) {
    nlohmann::json jc = {{"name", c.name}, {"points_a", c.a.size()}, {"points_b", c.b.size()}};
    std::vector<double> runs[3], classification[3];
    pointcloud::CsgResult first[3];
    for (int r = 0; r < repeat; ++r)
      for (int k = 0; k < 3; ++k) {
        pointcloud::CsgOptions o;
        o.threads = threads;
        o.classifier = k < 2 ? pointcloud::CsgClassifier::Tree : pointcloud::CsgClassifier::Rays;
        o.everyEdge = k == 0;
        const auto start = std::chrono::steady_clock::now();
        pointcloud::CsgResult res = pointcloud::csg(c.a, c.b, pointcloud::CsgOperation::Union, o);
        runs[k].push_back(seconds(start));
        classification[k].push_back(res.secondsClassification);
        if (r == 0) first[k] = std::move(res);
      }
    for (int k = 0; k < 3; ++k) {
      const pointcloud::CsgResult& res = first[k];
      nlohmann::json j = {{"a_in_b", score(c.a.positions, res.aInsideB, c.solidB)},
                          {"b_in_a", score(c.b.positions, res.bInsideA, c.solidA)},
                          {"crossing_edges", res.crossingsA + res.crossingsB},
                          {"multiple_crossing_edges", res.multipleCrossings},
                          {"components", res.componentsA + res.componentsB}};
      pf::bench::putTime(j, "seconds", runs[k]);
      pf::bench::putTime(j, "seconds_classification", classification[k]);
      const char* name = k == 0 ? "tree_every_edge" : k == 1 ? "tree" : "rays";
      jc[name] = j;
      const auto& x = j["a_in_b"];
      const auto& y = j["b_in_a"];
      const std::size_t beyond = x["beyond"].get<std::size_t>() + y["beyond"].get<std::size_t>();
      const std::size_t band = x["band"].get<std::size_t>() + y["band"].get<std::size_t>();
      const std::size_t wb =
          x["wrong_beyond"].get<std::size_t>() + y["wrong_beyond"].get<std::size_t>();
      const std::size_t wn =
          x["wrong_band"].get<std::size_t>() + y["wrong_band"].get<std::size_t>();
      std::fprintf(stderr,
                   "| %s | %zu + %zu | %s | %zu of %zu (%.3g %%) | %zu of %zu (%.3g %%) | %.1f | "
                   "%.2f (%.2f) |\n",
                   c.name.c_str(), c.a.size(), c.b.size(), name, wb, beyond,
                   100.0 * double(wb) / double(std::max<std::size_t>(beyond, 1)), wn, band,
                   100.0 * double(wn) / double(std::max<std::size_t>(band, 1)),
                   std::max(x["wrong_farthest_spacings"].get<double>(),
                            y["wrong_farthest_spacings"].get<double>()),
                   pf::bench::median(runs[k]), pf::bench::median(classification[k]));
    }
    out["cases"].push_back(jc);
  }
  const std::string text = out.dump(2) + "\n";
  if (jsonPath.empty() || jsonPath == "-")
    std::cout << text;
  else
    std::ofstream(jsonPath) << text;
  return 0;
}
