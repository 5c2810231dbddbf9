// The baselines' dispatcher: checks and prepares the input (finite, distinct, spacing,
// oriented normals), runs the method's translation unit from the method table, times the
// steps, and hands what it returns to the mesh repair (baselines/mesh_repair.h), so every
// method's mesh obeys the same contract.

#include "baselines/reconstruction.h"

#include "baselines/mesh_repair.h"
#include "baselines/methods.h"
#include "pointcloud/conf.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/normals.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>

namespace pf::baselines {

namespace fs = std::filesystem;
using pointcloud::PointCloud;

namespace {

// Fewer distinct points than this cannot bound a volume with any resolution worth meshing.
constexpr std::size_t kMinimumPoints = 10;
// sqrt(lambda / lambda_max) of the points' covariance below this is a flat (or straight) set up
// to rounding: the eigenvalues carry an error of ~1e-16 lambda_max, so an exact plane gives up
// to ~1e-8; the flattest real scan gives ~1e-2.
constexpr double kFlatness = 1e-6;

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

std::string settingsName(Settings settings) {
  return settings == Settings::Defaults ? "defaults" : "matched";
}

Settings parseSettings(const std::string& name) {
  if (name == "defaults") return Settings::Defaults;
  if (name == "matched") return Settings::Matched;
  throw InputError("--settings: unknown settings '" + name + "' (defaults or matched)");
}

ReconstructionOptions optionsFor(Settings settings) {
  ReconstructionOptions o;  // the matched settings
  o.settings = settings;
  if (settings == Settings::Matched) return o;
  // cgal-delaunay: advancing_front_surface_reconstruction's defaults are the struct's already.
  o.alphaRule = AlphaRule::OptimalOneComponent;
  // poisson_surface_reconstruction_delaunay(): sm_angle 20, sm_radius 30, sm_distance 0.375,
  // in the spacing its documentation and examples compute (compute_average_spacing, 6).
  o.poissonAngleDeg = 20.0;
  o.poissonRadiusSpacings = 30.0;
  o.poissonDistanceSpacings = 0.375;
  o.poissonCgalSpacing = true;
  // GreedyProjectionTriangulation as in PCL's tutorial (mu 2.5, 100 neighbours, 45 / 10 / 120
  // degrees: the struct's values), with PCL's default of not trusting the normals' orientation.
  o.gp3NormalConsistency = false;
  // MarchingCubesHoppe as constructed: a 32^3 grid, no extension, every node evaluated.
  o.hoppeGrid = 32;
  o.hoppeExtendGrid = 0.0;
  o.hoppeIgnoreVoxels = 0.0;
  o.hoppeKeepMargin = false;
  // ScalableTSDFVolume's default depth sampling stride.
  o.tsdfDepthStride = 4;
  return o;
}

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
  result.choices["settings"] = settingsName(options.settings);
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
  // The project's one .conf reader (pointcloud/conf.h), as `pointfan merge --conf` reads it;
  // a missing scan is reported by readFile ("FILE: no such file").
  const pointcloud::Conf entries = pointcloud::readConf(conf);
  std::vector<RangeScan> scans;
  scans.reserve(entries.scans.size());
  for (std::size_t i = 0; i < entries.scans.size(); ++i) {
    reportProgress(progress, "reading scans", double(i) / double(entries.scans.size()));
    const pointcloud::ConfScan& entry = entries.scans[i];
    pointcloud::ReadResult read = pointcloud::readFile(entry.file);
    RangeScan scan;
    scan.name = entry.file.filename().string();
    scan.cloud = std::move(read.mesh.vertices);
    scan.pose = entry.pose;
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
    if (options.spacing <= 0 && scan.cloud.size() >= 2) {
      const auto start = std::chrono::steady_clock::now();
      spacings.push_back(medianSpacing(scan.cloud.positions));
      result.seconds["spacing"] += secondsSince(start);
    }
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
  result.choices["settings"] = settingsName(options.settings);
  detail::runOpen3dTsdf(scans, spacing, options, result);
  finish(result, nullptr, options.tsdfLargestComponentOnly, false);
  result.choices["tsdf_pieces"] = options.tsdfLargestComponentOnly ? "largest only" : "all";
  return result;
}

}  // namespace pf::baselines
