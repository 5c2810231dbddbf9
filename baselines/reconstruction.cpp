// The baselines' one entry point: checks and prepares the input (finite, distinct, spacing,
// oriented normals), runs the method's translation unit, and cleans and orients what it
// returns, so every method's mesh obeys the same contract.

#include "baselines/reconstruction.h"

#include "baselines/methods.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/normals.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <queue>
#include <sstream>
#include <unordered_map>

namespace pf::baselines {

namespace fs = std::filesystem;
using pointcloud::PointCloud;
using pointcloud::Triangle;
using pointcloud::TriangleMesh;

namespace {

// Fewer distinct points than this cannot bound a volume with any resolution worth meshing.
constexpr std::size_t kMinimumPoints = 10;
// sqrt(lambda / lambda_max) of the points' covariance below this is a flat (or straight) set up
// to rounding: the eigenvalues carry an error of ~1e-16 lambda_max, so an exact plane gives up
// to ~1e-8; the flattest real scan gives ~1e-2.
constexpr double kFlatness = 1e-6;
// A face whose doubled area is below this fraction of its longest edge squared is degenerate
// (three nearly collinear points, as greedy projection makes on a grid): its orientation means
// nothing, so it is dropped.
constexpr double kDegenerateFace = 1e-12;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

struct Method2Name {
  Method method;
  const char* name;
};
constexpr std::array<Method2Name, 7> kNames{{{Method::CgalDelaunay, "cgal-delaunay"},
                                             {Method::CgalAlpha, "cgal-alpha"},
                                             {Method::CgalPoisson, "cgal-poisson"},
                                             {Method::PclGp3, "pcl-gp3"},
                                             {Method::PclHoppe, "pcl-hoppe"},
                                             {Method::Open3dBpa, "open3d-bpa"},
                                             {Method::Open3dTsdf, "open3d-tsdf"}}};

void requireFinite(const std::vector<Eigen::Vector3d>& positions, const std::string& what) {
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) {
      std::ostringstream message;
      message << what << ": vertex " << i << " has a non-finite coordinate (" << positions[i].x()
              << ", " << positions[i].y() << ", " << positions[i].z() << ")";
      throw InputError(message.str());
    }
  }
}

// The cloud without exact duplicate positions (the first of each kept, with its attributes).
PointCloud withoutDuplicates(const PointCloud& cloud, std::size_t& removed) {
  std::vector<std::uint32_t> order(cloud.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto& p = cloud.positions;
  auto less = [&](std::uint32_t a, std::uint32_t b) {
    if (p[a].x() != p[b].x()) return p[a].x() < p[b].x();
    if (p[a].y() != p[b].y()) return p[a].y() < p[b].y();
    if (p[a].z() != p[b].z()) return p[a].z() < p[b].z();
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<bool> keep(cloud.size(), true);
  removed = 0;
  for (std::size_t i = 1; i < order.size(); ++i) {
    if (p[order[i]] == p[order[i - 1]]) {
      keep[order[i]] = false;
      ++removed;
    }
  }
  return removed ? pointcloud::selectPoints(cloud, keep) : cloud;
}

// 0 = all points equal, 1 = collinear, 2 = coplanar, 3 = spread in 3D (up to kFlatness).
int spreadDimension(const std::vector<Eigen::Vector3d>& positions) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : positions) mean += q;
  mean /= double(positions.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& q : positions) covariance += (q - mean) * (q - mean).transpose();
  const Eigen::Vector3d eigen =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  const double largest = eigen[2];
  if (!(largest > 0)) return 0;
  if (std::sqrt(std::max(0.0, eigen[1]) / largest) < kFlatness) return 1;
  if (std::sqrt(std::max(0.0, eigen[0]) / largest) < kFlatness) return 2;
  return 3;
}

// Merges vertices closer than `tolerance` (exact duplicates only when it is 0), drops faces
// that collapse or repeat another face's vertices, and vertices no face uses.
void cleanMesh(TriangleMesh& mesh, double tolerance) {
  auto& positions = mesh.vertices.positions;
  std::vector<std::uint32_t> representative(positions.size());
  if (tolerance > 0) {
    // Hash grid with cells of the tolerance: a vertex's partner lies in one of the 27 cells.
    struct KeyHash {
      std::size_t operator()(const std::array<std::int64_t, 3>& k) const {
        return std::size_t(k[0] * 73856093) ^ std::size_t(k[1] * 19349663) ^
               std::size_t(k[2] * 83492791);
      }
    };
    std::unordered_map<std::array<std::int64_t, 3>, std::vector<std::uint32_t>, KeyHash> grid;
    grid.reserve(positions.size());
    const double squared = tolerance * tolerance;
    for (std::uint32_t i = 0; i < positions.size(); ++i) {
      const std::array<std::int64_t, 3> key{std::int64_t(std::floor(positions[i].x() / tolerance)),
                                            std::int64_t(std::floor(positions[i].y() / tolerance)),
                                            std::int64_t(std::floor(positions[i].z() / tolerance))};
      std::uint32_t found = i;
      for (int dx = -1; dx <= 1 && found == i; ++dx) {
        for (int dy = -1; dy <= 1 && found == i; ++dy) {
          for (int dz = -1; dz <= 1 && found == i; ++dz) {
            const auto it = grid.find({key[0] + dx, key[1] + dy, key[2] + dz});
            if (it == grid.end()) continue;
            for (std::uint32_t j : it->second) {
              if ((positions[j] - positions[i]).squaredNorm() <= squared) {
                found = j;
                break;
              }
            }
          }
        }
      }
      representative[i] = found;
      if (found == i) grid[key].push_back(i);
    }
  } else {
    std::iota(representative.begin(), representative.end(), 0u);
  }

  std::vector<Triangle> faces;
  faces.reserve(mesh.faces.size());
  std::vector<std::array<std::uint32_t, 3>> seen;
  seen.reserve(mesh.faces.size());
  for (const Triangle& f : mesh.faces) {
    if (f[0] >= positions.size() || f[1] >= positions.size() || f[2] >= positions.size()) continue;
    const Triangle t{representative[f[0]], representative[f[1]], representative[f[2]]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    const Eigen::Vector3d e0 = positions[t[1]] - positions[t[0]],
                          e1 = positions[t[2]] - positions[t[0]];
    const double longest = std::max({e0.squaredNorm(), e1.squaredNorm(), (e1 - e0).squaredNorm()});
    if (e0.cross(e1).norm() <= kDegenerateFace * longest) continue;
    faces.push_back(t);
  }
  // Faces on the same three vertices (either orientation): keep the first.
  std::vector<std::size_t> order(faces.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto key = [&](std::size_t i) {
    std::array<std::uint32_t, 3> k{faces[i][0], faces[i][1], faces[i][2]};
    std::sort(k.begin(), k.end());
    return k;
  };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto ka = key(a), kb = key(b);
    return ka != kb ? ka < kb : a < b;
  });
  std::vector<bool> keepFace(faces.size(), true);
  for (std::size_t i = 1; i < order.size(); ++i) {
    if (key(order[i]) == key(order[i - 1])) keepFace[order[i]] = false;
  }

  std::vector<bool> used(positions.size(), false);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (!keepFace[i]) continue;
    for (std::uint32_t v : faces[i]) used[v] = true;
  }
  std::vector<std::uint32_t> newIndex(positions.size(), 0);
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < positions.size(); ++v) {
    if (used[v]) newIndex[v] = next++;
  }
  mesh.vertices = pointcloud::selectPoints(mesh.vertices, used);
  mesh.faces.clear();
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (!keepFace[i]) continue;
    mesh.faces.push_back({newIndex[faces[i][0]], newIndex[faces[i][1]], newIndex[faces[i][2]]});
  }
}

Eigen::Vector3d areaNormal(const TriangleMesh& mesh, const Triangle& f) {
  const auto& p = mesh.vertices.positions;
  return 0.5 * (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
}

// Sorts the vertices by position and the faces (each rotated to start at its smallest index,
// orientation kept) so that a library's iteration order (CGAL's surface-mesher complex is
// walked through hash maps of pointers) does not change the output between runs.
void canonicalOrder(TriangleMesh& mesh) {
  const auto& p = mesh.vertices.positions;
  std::vector<std::uint32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (p[a].x() != p[b].x()) return p[a].x() < p[b].x();
    if (p[a].y() != p[b].y()) return p[a].y() < p[b].y();
    if (p[a].z() != p[b].z()) return p[a].z() < p[b].z();
    return a < b;
  });
  std::vector<std::uint32_t> newIndex(p.size());
  for (std::uint32_t i = 0; i < order.size(); ++i) newIndex[order[i]] = i;
  PointCloud sorted;
  sorted.positions.reserve(p.size());
  for (std::uint32_t i : order) sorted.positions.push_back(p[i]);
  // The method's vertices carry positions only (attributes would need the same permutation).
  mesh.vertices = std::move(sorted);
  for (Triangle& f : mesh.faces) {
    for (auto& v : f) v = newIndex[v];
  }
  for (Triangle& f : mesh.faces) {
    const int first = int(std::min_element(f.begin(), f.end()) - f.begin());
    std::rotate(f.begin(), f.begin() + first, f.end());
  }
  std::sort(mesh.faces.begin(), mesh.faces.end());
}

// Turns each face to the side its vertices' nearest reference normals point to: for methods
// whose vertices are the input points, whose faces may overlap or fold where manifold
// propagation would spread one wrong choice.
void orientByNormals(TriangleMesh& mesh, const PointCloud& reference) {
  const pointcloud::KnnIndex tree(reference.positions);
  std::vector<Eigen::Vector3d> normalOf(mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    normalOf[v] =
        reference.normals[tree.nearest(mesh.vertices.positions[v], 1).front().index].cast<double>();
  }
  for (Triangle& f : mesh.faces) {
    const Eigen::Vector3d n = normalOf[f[0]] + normalOf[f[1]] + normalOf[f[2]];
    if (areaNormal(mesh, f).dot(n) < 0) std::swap(f[1], f[2]);
  }
}

// Keeps the faces of the largest vertex-connected piece (by face count).
std::size_t keepLargestComponent(TriangleMesh& mesh) {
  std::vector<std::uint32_t> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Triangle& f : mesh.faces) {
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  std::unordered_map<std::uint32_t, std::size_t> count;
  for (const Triangle& f : mesh.faces) ++count[find(f[0])];
  std::uint32_t best = 0;
  std::size_t bestCount = 0;
  for (const auto& [root, n] : count) {
    if (n > bestCount || (n == bestCount && root < best)) {
      best = root;
      bestCount = n;
    }
  }
  const std::size_t pieces = count.size();
  std::vector<Triangle> kept;
  kept.reserve(bestCount);
  for (const Triangle& f : mesh.faces) {
    if (find(f[0]) == best) kept.push_back(f);
  }
  mesh.faces = std::move(kept);
  cleanMesh(mesh, 0);
  return pieces;
}

// Makes the faces of every piece (faces joined through edges that exactly two faces share)
// agree in orientation, then turns each piece to face outward: towards the side the nearest
// reference normals point to when `reference` has normals, else so that the piece's signed
// volume about its centroid is positive (exact for closed pieces).
void orientOutward(TriangleMesh& mesh, const PointCloud* reference) {
  const std::size_t nf = mesh.faces.size();
  struct HalfEdge {
    std::uint32_t a, b;  // a < b
    std::uint32_t face;
    bool forward;  // the face runs a -> b
  };
  std::vector<HalfEdge> edges;
  edges.reserve(3 * nf);
  for (std::uint32_t f = 0; f < nf; ++f) {
    for (int j = 0; j < 3; ++j) {
      const std::uint32_t u = mesh.faces[f][j], v = mesh.faces[f][(j + 1) % 3];
      edges.push_back({std::min(u, v), std::max(u, v), f, u < v});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
  });
  // Neighbours across manifold edges: (other face, whether the pair already agrees).
  std::vector<std::vector<std::pair<std::uint32_t, bool>>> adjacent(nf);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
    if (j - i == 2) {
      const bool agree = edges[i].forward != edges[i + 1].forward;
      adjacent[edges[i].face].push_back({edges[i + 1].face, agree});
      adjacent[edges[i + 1].face].push_back({edges[i].face, agree});
    }
    i = j;
  }

  std::unique_ptr<pointcloud::KnnIndex> tree;
  if (reference && reference->hasNormals())
    tree = std::make_unique<pointcloud::KnnIndex>(reference->positions);

  std::vector<int> flip(nf, -1);  // -1 unvisited, else 0/1 relative to the piece's seed
  std::vector<std::uint32_t> piece;
  for (std::uint32_t seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    piece.clear();
    flip[seed] = 0;
    std::queue<std::uint32_t> queue;
    queue.push(seed);
    while (!queue.empty()) {
      const std::uint32_t f = queue.front();
      queue.pop();
      piece.push_back(f);
      for (const auto& [g, agree] : adjacent[f]) {
        if (flip[g] >= 0) continue;  // a non-orientable piece keeps its first choice
        flip[g] = agree ? flip[f] : 1 - flip[f];
        queue.push(g);
      }
    }
    for (std::uint32_t f : piece) {
      if (flip[f]) std::swap(mesh.faces[f][1], mesh.faces[f][2]);
    }
    double vote = 0;
    if (tree) {
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        const auto& p = mesh.vertices.positions;
        const Eigen::Vector3d centroid = (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
        const auto nearest = tree->nearest(centroid, 1);
        vote += areaNormal(mesh, t).dot(reference->normals[nearest.front().index].cast<double>());
      }
    } else {
      Eigen::Vector3d center = Eigen::Vector3d::Zero();
      double area = 0;
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        const auto& p = mesh.vertices.positions;
        const double a = areaNormal(mesh, t).norm();
        center += a * (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
        area += a;
      }
      if (area > 0) center /= area;
      for (std::uint32_t f : piece) {
        const Triangle& t = mesh.faces[f];
        vote += areaNormal(mesh, t).dot(mesh.vertices.positions[t[0]] - center);
      }
    }
    if (vote < 0) {
      for (std::uint32_t f : piece) std::swap(mesh.faces[f][1], mesh.faces[f][2]);
    }
  }
}

// Unit normals taken from the input or computed (Linsen Section 3), recorded in `result`.
void prepareNormals(PointCloud& cloud, const ReconstructionOptions& options,
                    ReconstructionResult& result) {
  if (cloud.hasNormals() && !options.recomputeNormals) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      Eigen::Vector3f& n = cloud.normals[i];
      const float length = n.norm();
      if (!(std::isfinite(length) && length > 0)) {
        throw InputError("normals: vertex " + std::to_string(i) +
                         " has a zero or non-finite normal");
      }
      n /= length;
    }
    result.choices["normals"] = "input";
    return;
  }
  pointcloud::NormalOptions normalOptions;
  normalOptions.neighbourhood.k = options.normalK;
  normalOptions.neighbourhood.threads = options.threads;
  normalOptions.neighbourhood.progress = options.progress;
  const bool scanner =
      !cloud.scanners.empty() && (cloud.scanners.size() == 1 || cloud.hasScanIds());
  normalOptions.orientation = scanner ? pointcloud::Orientation::TowardsScanner
                                      : pointcloud::Orientation::MinimalSpanningTree;
  const auto start = std::chrono::steady_clock::now();
  auto normals = pointcloud::computeOrientedNormals(cloud, normalOptions);
  result.seconds["normals"] = secondsSince(start);
  cloud.normals = std::move(normals.normals);
  result.choices["normals"] =
      scanner ? "computed, oriented towards the scanners" : "computed, oriented by MST";
  result.parameters["normal_k"] = options.normalK;
  result.parameters["normal_components"] = static_cast<double>(normals.components);
}

// The contract every result meets: clean, oriented, not empty.
void finish(ReconstructionResult& result, const PointCloud* reference, bool largestOnly,
            bool perFace) {
  const auto start = std::chrono::steady_clock::now();
  const auto tolerance = result.parameters.find("weld_tolerance");
  cleanMesh(result.mesh, tolerance == result.parameters.end() ? 0.0 : tolerance->second);
  if (largestOnly && !result.mesh.faces.empty()) {
    result.parameters["pieces_before_largest"] =
        static_cast<double>(keepLargestComponent(result.mesh));
  }
  if (result.mesh.faces.empty()) {
    throw ReconstructionFailed(methodName(result.method) + ": the method produced no triangles");
  }
  if (perFace && reference && reference->hasNormals()) {
    orientByNormals(result.mesh, *reference);
    result.choices["orientation"] = "each face towards its vertices' normals";
  } else {
    orientOutward(result.mesh, reference);
    result.choices["orientation"] = reference && reference->hasNormals()
                                        ? "consistent, towards the input normals"
                                        : "consistent, positive volume per piece";
  }
  canonicalOrder(result.mesh);
  result.seconds["cleanup"] = secondsSince(start);
}

std::string trimmed(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
}

}  // namespace

namespace detail {

double derivedLength(double given, double spacings, double spacing, const char* option) {
  const double length = given > 0 ? given : spacings * spacing;
  if (given < 0 || !(length > 0) || !std::isfinite(length)) {
    throw InputError(std::string(option) + ": must give a positive length, got " +
                     std::to_string(given > 0 || given < 0 ? given : spacings) +
                     (given != 0 ? "" : " spacings"));
  }
  return length;
}

}  // namespace detail

const std::vector<Method>& allMethods() {
  static const std::vector<Method> methods = [] {
    std::vector<Method> m;
    for (const auto& entry : kNames) m.push_back(entry.method);
    return m;
  }();
  return methods;
}

std::string methodName(Method method) {
  for (const auto& entry : kNames) {
    if (entry.method == method) return entry.name;
  }
  return "unknown";
}

Method parseMethod(const std::string& name) {
  std::string valid;
  for (const auto& entry : kNames) {
    if (name == entry.name) return entry.method;
    valid += (valid.empty() ? "" : ", ") + std::string(entry.name);
  }
  throw InputError("--method: unknown method '" + name + "' (one of " + valid + ")");
}

bool methodNeedsNormals(Method method) {
  return method == Method::CgalPoisson || method == Method::PclGp3 || method == Method::PclHoppe ||
         method == Method::Open3dBpa;
}

double medianSpacing(const std::vector<Eigen::Vector3d>& positions) {
  if (positions.size() < 2) return 0;
  const pointcloud::KnnIndex index(positions);
  const pointcloud::KnnGraph graph = index.allNearest(1);
  std::vector<double> d = graph.squaredDistances;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return std::sqrt(d[d.size() / 2]);
}

ReconstructionResult reconstruct(const PointCloud& input, Method method,
                                 const ReconstructionOptions& options) {
  if (method == Method::Open3dTsdf) {
    throw InputError(
        "open3d-tsdf: integrates range images, not a point cloud (give a .conf of range scans)");
  }
  ReconstructionResult result;
  result.method = method;
  pointcloud::checkConsistent(input);
  requireFinite(input.positions, "points");
  reportProgress(options.progress, "preparing", 0.0);

  PointCloud cloud = withoutDuplicates(input, result.duplicatesRemoved);
  result.points = cloud.size();
  const std::string name = methodName(method);
  if (cloud.size() < kMinimumPoints) {
    throw InputError("points: " + name + " needs at least " + std::to_string(kMinimumPoints) +
                     " distinct points, got " + std::to_string(cloud.size()));
  }
  const int dimension = spreadDimension(cloud.positions);
  const bool surfaceMethod = method == Method::PclGp3 || method == Method::Open3dBpa;
  if (dimension < 2 || (dimension < 3 && !surfaceMethod)) {
    throw InputError(std::string("points: all ") + (dimension < 2 ? "collinear" : "coplanar") +
                     ", " + name +
                     (dimension < 2 ? " needs a surface" : " needs points spread in 3D"));
  }
  if (options.spacing < 0 || !std::isfinite(options.spacing)) {
    throw InputError("spacing: must be >= 0, got " + std::to_string(options.spacing));
  }
  auto start = std::chrono::steady_clock::now();
  const double spacing = options.spacing > 0 ? options.spacing : medianSpacing(cloud.positions);
  result.seconds["spacing"] = secondsSince(start);
  result.parameters["spacing"] = spacing;
  result.choices["spacing"] = options.spacing > 0 ? "given" : "median nearest-neighbour distance";
  result.parameters["seed"] = static_cast<double>(options.seed);
  result.parameters["duplicates_removed"] = static_cast<double>(result.duplicatesRemoved);
  reportProgress(options.progress, "preparing", 1.0);

  if (methodNeedsNormals(method)) {
    prepareNormals(cloud, options, result);
  } else if (!cloud.hasNormals()) {
    cloud.normals.clear();
  }
  reportProgress(options.progress, name, 0.0);
  const detail::MethodInput methodInput{cloud, spacing, options};
  switch (method) {
    case Method::CgalDelaunay:
      detail::runCgalDelaunay(methodInput, result);
      break;
    case Method::CgalAlpha:
      detail::runCgalAlpha(methodInput, result);
      break;
    case Method::CgalPoisson:
      detail::runCgalPoisson(methodInput, result);
      break;
    case Method::PclGp3:
      detail::runPclGp3(methodInput, result);
      break;
    case Method::PclHoppe:
      detail::runPclHoppe(methodInput, result);
      break;
    case Method::Open3dBpa:
      detail::runOpen3dBpa(methodInput, result);
      break;
    case Method::Open3dTsdf:
      break;  // refused above
  }
  reportProgress(options.progress, name, 1.0);
  finish(result, cloud.hasNormals() ? &cloud : nullptr, false, surfaceMethod);
  return result;
}

std::vector<RangeScan> readRangeScans(const fs::path& conf, const ProgressCallback& progress) {
  std::ifstream in(conf);
  if (!in) throw InputError(conf.string() + ": cannot be read");
  struct Entry {
    fs::path file;
    Eigen::Vector3d t;
    Eigen::Quaterniond q;
    int line;
  };
  std::vector<Entry> entries;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string text = trimmed(line);
    if (text.empty() || text[0] == '#') continue;
    std::istringstream words(text);
    std::string keyword;
    words >> keyword;
    if (keyword == "camera" || keyword == "mesh") continue;
    if (keyword != "bmesh") {
      throw InputError(conf.string() + ": line " + std::to_string(number) + ": unknown keyword '" +
                       keyword + "' (expected bmesh, mesh or camera)");
    }
    std::string file;
    double v[7];
    words >> file;
    for (double& x : v) words >> x;
    std::string extra;
    if (!words || file.empty() || (words >> extra)) {
      throw InputError(conf.string() + ": line " + std::to_string(number) +
                       ": expected 'bmesh FILE tx ty tz qx qy qz qw', got '" + text + "'");
    }
    // Scalar-last quaternion (qx, qy, qz, qw); Eigen's constructor takes w first.
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 0) || !std::isfinite(q.norm())) {
      throw InputError(conf.string() + ": line " + std::to_string(number) +
                       ": the quaternion is zero or not finite");
    }
    q.normalize();
    entries.push_back({conf.parent_path() / file, Eigen::Vector3d(v[0], v[1], v[2]), q, number});
  }
  if (entries.empty())
    throw InputError(conf.string() + ": no bmesh lines (not a .conf of range scans?)");

  std::vector<RangeScan> scans;
  scans.reserve(entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    reportProgress(progress, "reading scans", double(i) / double(entries.size()));
    const Entry& e = entries[i];
    std::error_code ec;
    if (!fs::is_regular_file(e.file, ec)) {
      throw InputError(conf.string() + ": line " + std::to_string(e.line) + ": no such scan " +
                       e.file.string());
    }
    pointcloud::ReadResult read = pointcloud::readFile(e.file);
    RangeScan scan;
    scan.name = e.file.filename().string();
    scan.cloud = std::move(read.mesh.vertices);
    // p_world = R(q)^T p + t (../shared/data/README.md).
    scan.pose.topLeftCorner<3, 3>() = e.q.toRotationMatrix().transpose();
    scan.pose.topRightCorner<3, 1>() = e.t;
    if (scan.cloud.rangeGrid)
      scan.intrinsics = pointcloud::findPinhole(read.comments, *scan.cloud.rangeGrid);
    scans.push_back(std::move(scan));
  }
  reportProgress(progress, "reading scans", 1.0);
  return scans;
}

PointCloud mergeRangeScans(const std::vector<RangeScan>& scans) {
  PointCloud merged;
  bool everyScanHasIntrinsics = !scans.empty();
  for (std::size_t s = 0; s < scans.size(); ++s) {
    const RangeScan& scan = scans[s];
    const Eigen::Matrix3d rotation = scan.pose.topLeftCorner<3, 3>();
    const Eigen::Vector3d translation = scan.pose.topRightCorner<3, 1>();
    for (const auto& p : scan.cloud.positions) {
      merged.positions.push_back(rotation * p + translation);
      merged.scanIds.push_back(static_cast<std::uint32_t>(s));
    }
    // A pinhole scanner sits at its frame's origin; the Cyberware scans' scanner position is
    // not known, so their normals are then oriented by the spanning tree instead.
    merged.scanners.push_back(translation);
    everyScanHasIntrinsics = everyScanHasIntrinsics && scan.intrinsics.has_value();
  }
  if (!everyScanHasIntrinsics) {
    merged.scanners.clear();
    merged.scanIds.clear();
  }
  return merged;
}

ReconstructionResult reconstructFromRangeImages(const std::vector<RangeScan>& scans,
                                                const ReconstructionOptions& options) {
  if (scans.empty()) throw InputError("open3d-tsdf: no range scans given");
  ReconstructionResult result;
  result.method = Method::Open3dTsdf;
  std::vector<double> spacings;
  for (const RangeScan& scan : scans) {
    const std::string name = scan.name.empty() ? "range scan" : scan.name;
    if (!scan.intrinsics) {
      throw InputError(
          name +
          ": no pinhole intrinsics (PLY comment 'pointfan_pinhole fx fy cx cy'); open3d-tsdf "
          "integrates "
          "pinhole range images and the real Stanford scans are not (use another --method)");
    }
    if (!scan.intrinsics->valid()) {
      throw InputError(name + ": pinhole intrinsics need a positive size and focal lengths");
    }
    if (scan.cloud.empty()) throw InputError(name + ": no points");
    requireFinite(scan.cloud.positions, name);
    if (!scan.pose.allFinite()) throw InputError(name + ": the pose is not finite");
    result.points += scan.cloud.size();
    if (options.spacing <= 0 && scan.cloud.size() >= 2)
      spacings.push_back(medianSpacing(scan.cloud.positions));
  }
  if (result.points < kMinimumPoints) {
    throw InputError("open3d-tsdf: needs at least " + std::to_string(kMinimumPoints) +
                     " points, got " + std::to_string(result.points));
  }
  double spacing = options.spacing;
  if (spacing <= 0) {
    std::nth_element(spacings.begin(), spacings.begin() + spacings.size() / 2, spacings.end());
    spacing = spacings.empty() ? 0 : spacings[spacings.size() / 2];
    result.choices["spacing"] = "median over the scans of their median nearest-neighbour distance";
  } else {
    result.choices["spacing"] = "given";
  }
  if (!(spacing > 0))
    throw InputError("open3d-tsdf: the scans' point spacing is 0 (all points coincide)");
  result.parameters["spacing"] = spacing;
  result.parameters["scans"] = static_cast<double>(scans.size());
  detail::runOpen3dTsdf(scans, spacing, options, result);
  finish(result, nullptr, options.tsdfLargestComponentOnly, false);
  result.choices["tsdf_pieces"] = options.tsdfLargestComponentOnly ? "largest only" : "all";
  return result;
}

}  // namespace pf::baselines
