#include "eval/range_scanner.h"

#include "eval/image_io.h"
#include "eval/renderer.h"
#include "pointcloud/atomic_file.h"
#include "pointcloud/io.h"

#include <Eigen/LU>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace pf::eval {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
    if (v.norm() > 1e-9) return v.normalized();
  }
}

nlohmann::json matrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  }
  return a;
}

std::string viewName(std::size_t i) {
  char name[32];
  std::snprintf(name, sizeof name, "scan_%03zu", i);
  return name;
}

// A generator for one artifact of one view: artifacts and views never share draws.
std::mt19937_64 artifactRng(std::uint64_t seed, std::size_t view, std::uint64_t artifact) {
  std::seed_seq seq{seed, std::uint64_t(view), artifact};
  return std::mt19937_64(seq);
}

// Density falloff, then missing patches, then outliers (each on what the one before left), on
// the view's depth image.
void applyArtifacts(const ScanOptions& o, std::size_t i, const RenderedView& view,
                    const Camera& camera, const Eigen::Vector3d& centre, double radius,
                    ScanView& scan) {
  auto& depth = scan.depth.depth;
  const int w = o.width, h = o.height;
  if (o.densityFalloff > 0.0) {
    float nearest = INFINITY;
    for (float d : depth)
      if (d > 0.0f) nearest = std::min(nearest, d);
    auto rng = artifactRng(o.seed, i, 1);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int v = 0; v < h; ++v) {
      for (int x = 0; x < w; ++x) {
        float& d = depth[std::size_t(v) * w + x];
        if (!(d > 0.0f)) continue;
        const double density = std::clamp(double(view.incidence.at<float>(v, x)), 0.0, 1.0) *
                               std::pow(double(nearest) / double(d), 2);
        if (u(rng) >= 1.0 - o.densityFalloff * (1.0 - density)) {
          d = 0.0f;
          ++scan.thinned;
        }
      }
    }
  }
  std::vector<std::size_t> returns;
  for (std::size_t p = 0; p < depth.size(); ++p)
    if (depth[p] > 0.0f) returns.push_back(p);
  if (o.dropoutFraction > 0.0 && !returns.empty()) {
    auto rng = artifactRng(o.seed, i, 2);
    const double r = o.dropoutPatchRadius * w;
    const auto target = std::size_t(std::ceil(o.dropoutFraction * double(returns.size())));
    std::uniform_int_distribution<std::size_t> pick(0, returns.size() - 1);
    while (scan.droppedInPatches < target) {
      const std::size_t c = returns[pick(rng)];
      const int cv = int(c / w), cu = int(c % w);
      for (int v = std::max(0, int(cv - r)); v <= std::min(h - 1, int(cv + r)); ++v) {
        for (int x = std::max(0, int(cu - r)); x <= std::min(w - 1, int(cu + r)); ++x) {
          float& d = depth[std::size_t(v) * w + x];
          if (d > 0.0f && (v - cv) * (v - cv) + (x - cu) * (x - cu) <= r * r) {
            d = 0.0f;
            ++scan.droppedInPatches;
          }
        }
      }
    }
    returns.clear();
    for (std::size_t p = 0; p < depth.size(); ++p)
      if (depth[p] > 0.0f) returns.push_back(p);
  }
  if (o.outlierFraction > 0.0) {
    auto rng = artifactRng(o.seed, i, 3);
    const double distance = (camera.position - centre).norm();
    const double nearDepth = std::max(1e-3 * distance, distance - radius);
    const double farDepth = distance + radius;
    std::uniform_real_distribution<double> z(nearDepth, farDepth);
    std::uniform_int_distribution<std::size_t> pixel(0, depth.size() - 1);
    const auto count = std::size_t(std::llround(o.outlierFraction * double(returns.size())));
    for (std::size_t k = 0; k < count; ++k) depth[pixel(rng)] = float(z(rng));
    scan.outliers = count;
  }
}

}  // namespace

ScanResult scanMesh(const pointcloud::TriangleMesh& mesh, const ScanOptions& o) {
  if (mesh.faces.empty()) throw InputError("scan: the mesh has no faces");
  if (o.views < 1) throw InputError("scan: --views " + std::to_string(o.views) + " < 1");
  if (o.width <= 0 || o.height <= 0) {
    throw InputError("scan: image size " + std::to_string(o.width) + " x " +
                     std::to_string(o.height) + " is not positive");
  }
  if (!(o.noiseSigma >= 0.0))
    throw InputError("scan: --noise " + std::to_string(o.noiseSigma) + " < 0");
  if (!(o.poseErrorDeg >= 0.0) || !(o.poseErrorMm >= 0.0)) {
    throw InputError("scan: pose errors must be >= 0");
  }
  if (!(o.grazingCos >= 0.0 && o.grazingCos < 1.0)) {
    throw InputError("scan: grazing cosine " + std::to_string(o.grazingCos) + " outside [0, 1)");
  }
  if (!(o.outlierFraction >= 0.0 && o.outlierFraction < 1.0))
    throw InputError("scan: --outliers " + std::to_string(o.outlierFraction) + " outside [0, 1)");
  if (!(o.dropoutFraction >= 0.0 && o.dropoutFraction < 1.0))
    throw InputError("scan: --dropout " + std::to_string(o.dropoutFraction) + " outside [0, 1)");
  if (!(o.dropoutPatchRadius > 0.0 && o.dropoutPatchRadius <= 1.0)) {
    throw InputError("scan: dropout patch radius " + std::to_string(o.dropoutPatchRadius) +
                     " outside (0, 1]");
  }
  if (!(o.densityFalloff >= 0.0 && o.densityFalloff <= 1.0)) {
    throw InputError("scan: --density-falloff " + std::to_string(o.densityFalloff) +
                     " outside [0, 1]");
  }
  Renderer renderer(RendererOptions{o.threads});
  renderer.addMesh(mesh);
  const auto box = renderer.bounds();
  OrbitOptions orbit;
  orbit.views = o.views;
  orbit.width = o.width;
  orbit.height = o.height;
  orbit.verticalFovDeg = o.verticalFovDeg;
  orbit.elevationDeg = o.elevationDeg;
  orbit.up = o.up;
  const auto cameras = orbitCameras(box, orbit);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  const double radius = 0.5 * box.diagonal().norm();

  ScanResult result;
  result.options = o;
  result.options.progress = nullptr;
  const double farthest = (cameras.front().position - centre).norm() + radius;
  result.depthUnitsPerStep = depthUnitsPerStepFor(farthest);

  std::mt19937_64 poseRng(o.seed);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    reportProgress(o.progress, "scanning", double(i) / cameras.size());
    const Camera& camera = cameras[i];
    const RenderedView view = renderer.render(camera);
    ScanView scan;
    scan.camera = camera;
    scan.depth.intrinsics = camera.intrinsics;
    scan.depth.depth.assign(std::size_t(o.width) * o.height, 0.0f);
    // One generator per view, so a view's noise does not depend on the others.
    std::mt19937_64 noiseRng(o.seed * 0x9E3779B97F4A7C15ull + i + 1);
    std::normal_distribution<double> noise(0.0, 1.0);
    const auto& k = camera.intrinsics;
    for (int v = 0; v < o.height; ++v) {
      for (int u = 0; u < o.width; ++u) {
        const float depth = view.depth.at<float>(v, u);
        if (!(depth > 0.0f)) continue;
        if (view.incidence.at<float>(v, u) < o.grazingCos) continue;
        double d = depth;
        if (o.noiseSigma > 0.0) {
          // Noise along the ray: the ray (x, y, -1) has length |ray| per unit of z-depth.
          const double ray =
              std::sqrt(1.0 + std::pow((u - k.cx) / k.fx, 2) + std::pow((v - k.cy) / k.fy, 2));
          d += o.noiseSigma * noise(noiseRng) / ray;
        }
        if (d > 0.0) scan.depth.depth[std::size_t(v) * o.width + u] = float(d);
      }
    }
    applyArtifacts(o, i, view, cameras[i], centre, radius, scan);
    scan.cloud = pointcloud::depthToPointCloud(scan.depth);
    result.points += scan.cloud.size();
    scan.truePose = camera.cameraToWorld();
    // The perturbation moves the scan about the object's centre, so that the misalignment of
    // the object itself is the stated rotation and translation.
    const Eigen::AngleAxisd rotation(o.poseErrorDeg * kPi / 180.0, randomUnit(poseRng));
    const Eigen::Vector3d shift = o.poseErrorMm * o.unitsPerMm * randomUnit(poseRng);
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.linear() = rotation.toRotationMatrix();
    delta.translation() = centre - rotation * centre + shift;
    scan.perturbedPose = delta * scan.truePose;
    result.views.push_back(std::move(scan));
  }
  reportProgress(o.progress, "scanning", 1.0);
  return result;
}

std::string confLine(const std::string& file, const Eigen::Isometry3d& pose) {
  // p_common = R(q)^T p + t, so R(q) is the transpose of the pose's rotation.
  const Eigen::Quaterniond q(Eigen::Matrix3d(pose.linear().transpose()));
  const Eigen::Vector3d& t = pose.translation();
  char line[512];
  std::snprintf(line, sizeof line, "bmesh %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
                file.c_str(), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

std::vector<fs::path> writeScanFolder(const ScanResult& result, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": cannot create the folder");
  std::vector<fs::path> written;
  std::string truth, perturbed;
  for (std::size_t i = 0; i < result.views.size(); ++i) {
    const ScanView& view = result.views[i];
    const std::string name = viewName(i);
    const auto& k = view.depth.intrinsics;

    pointcloud::WriteOptions options;
    options.comments.push_back(pointcloud::formatPinholeComment(k));
    options.comments.push_back("pointfan virtual range scan, view " + std::to_string(i) +
                               ", scanner frame: x right, y up, looking along -z");
    writePly(dir / (name + ".ply"), view.cloud, options);
    written.push_back(dir / (name + ".ply"));

    cv::Mat depth(k.height, k.width, CV_32FC1, const_cast<float*>(view.depth.depth.data()));
    writePng(dir / (name + "-depth.png"), depthTo16(depth, result.depthUnitsPerStep));
    written.push_back(dir / (name + "-depth.png"));

    // Open3D / OpenCV cameras look along +z with y down: flip y and z of the scanner frame.
    Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
    flip(1, 1) = -1.0;
    flip(2, 2) = -1.0;
    nlohmann::json sidecar;
    sidecar["ply"] = name + ".ply";
    sidecar["depth_png"] = name + "-depth.png";
    sidecar["depth_scale"] = result.depthUnitsPerStep;
    sidecar["depth_meaning"] =
        "z-depth along the optical axis = png value * depth_scale model units; 0 = no return";
    sidecar["intrinsics"] = {{"width", k.width}, {"height", k.height}, {"fx", k.fx},
                             {"fy", k.fy},       {"cx", k.cx},         {"cy", k.cy}};
    sidecar["pose"] = matrixJson(view.truePose.matrix());
    sidecar["pose_meaning"] =
        "row-major 4x4, scanner frame (x right, y up, looking along -z) "
        "to the mesh frame";
    sidecar["extrinsic_opencv"] = matrixJson(flip * view.truePose.inverse().matrix());
    pointcloud::writeTextFileAtomically(dir / (name + ".json"), sidecar.dump(2) + "\n");
    written.push_back(dir / (name + ".json"));

    truth += confLine(name + ".ply", view.truePose) + "\n";
    perturbed += confLine(name + ".ply", view.perturbedPose) + "\n";
  }
  pointcloud::writeTextFileAtomically(dir / "truth.conf", truth);
  pointcloud::writeTextFileAtomically(dir / "scans.conf", perturbed);
  written.push_back(dir / "truth.conf");
  written.push_back(dir / "scans.conf");

  const ScanOptions& o = result.options;
  nlohmann::json settings;
  settings["views"] = result.views.size();
  settings["width"] = o.width;
  settings["height"] = o.height;
  settings["seed"] = o.seed;
  settings["artifacts"] = {{"noise", o.noiseSigma},
                           {"outliers", o.outlierFraction},
                           {"dropout", o.dropoutFraction},
                           {"dropout_patch_radius", o.dropoutPatchRadius},
                           {"density_falloff", o.densityFalloff},
                           {"grazing_cos", o.grazingCos},
                           {"pose_error_deg", o.poseErrorDeg},
                           {"pose_error_mm", o.poseErrorMm}};
  nlohmann::json perView = nlohmann::json::array();
  for (std::size_t i = 0; i < result.views.size(); ++i) {
    const ScanView& view = result.views[i];
    perView.push_back({{"ply", viewName(i) + ".ply"},
                       {"points", view.cloud.size()},
                       {"outliers", view.outliers},
                       {"dropped_in_patches", view.droppedInPatches},
                       {"thinned", view.thinned}});
  }
  settings["per_view"] = perView;
  pointcloud::writeTextFileAtomically(dir / "scans.json", settings.dump(2) + "\n");
  written.push_back(dir / "scans.json");
  return written;
}

}  // namespace pf::eval
