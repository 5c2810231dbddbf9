#include "apps/pointfan/report_viewer.h"

#include "apps/pointfan/report.h"

#include "eval/camera.h"
#include "pointcloud/io.h"

#include <cmath>
#include <fstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

// The width of a PNG from its IHDR chunk (bytes 16-19, big-endian); 0 when not a PNG.
int pngWidth(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[24] = {};
  if (!in.read(reinterpret_cast<char*>(header), sizeof header) || header[1] != 'P' ||
      header[2] != 'N' || header[3] != 'G')
    return 0;
  return int(header[16]) << 24 | int(header[17]) << 16 | int(header[18]) << 8 | int(header[19]);
}

nlohmann::json vector3(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

}  // namespace

std::vector<ViewerModel> reportViewerModels(const ReportInputs& in) {
  std::vector<ViewerModel> models;
  if (!in.evaluation) return models;
  if (!in.reference.empty()) models.push_back({"reference", in.reference, {}});
  auto add = [&](const std::string& name) {
    const auto file = in.candidateFiles.find(name);
    if (file == in.candidateFiles.end()) return;
    std::error_code ec;
    const fs::path distances = in.evalDir / (name + "-distances.ply");
    models.push_back(
        {name, file->second,
         !in.evalDir.empty() && fs::is_regular_file(distances, ec) ? distances : fs::path()});
  };
  add("fans");
  for (const auto& [name, run] : in.timings)
    if (name != "fans" && run.json.contains("method") && run.json.contains("faces")) add(name);
  return models;
}

nlohmann::json evaluationCamera(const ReportInputs& in) {
  if (!in.evaluation || in.reference.empty()) return nullptr;
  const auto& ev = in.evaluation->json;
  int size = ev.contains("size") && ev["size"].is_number_integer() ? ev["size"].get<int>() : 0;
  if (size <= 0 && !in.evalDir.empty()) size = pngWidth(in.evalDir / "reference-v00-shaded.png");
  if (size <= 0) size = 512;
  eval::OrbitOptions orbit;
  orbit.views = std::max(1, ev.value("views", 1));
  orbit.width = orbit.height = size;
  const auto reference = pointcloud::readMesh(in.reference);
  const auto box = pointcloud::boundingBox(reference.vertices.positions);
  const eval::Camera camera = eval::orbitCameras(box, orbit).at(0);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  const double distance = (centre - camera.position).norm();
  const auto& k = camera.intrinsics;
  const double fovDeg = 2 * std::atan(0.5 * k.height / k.fy) * 180 / M_PI;
  return {{"eye", vector3(camera.position)},
          {"target", vector3(camera.position + distance * camera.forward())},
          {"up", vector3(camera.rotation.col(1))},
          {"fov_deg", fovDeg},
          {"width", k.width},
          {"height", k.height}};
}

}  // namespace pf::cli
