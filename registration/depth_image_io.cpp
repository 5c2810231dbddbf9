#include "registration/depth_image_io.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace pf::registration {

namespace fs = std::filesystem;

namespace {

std::string lowerExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::vector<unsigned char> readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open the file");
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), {});
}

double number(const nlohmann::json& j, const fs::path& path, const char* key) {
  if (!j.contains(key) || !j[key].is_number())
    throw InputError(path.string() + ": '" + key + "' is missing or not a number");
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw InputError(path.string() + ": '" + key + "' is not finite");
  return v;
}

}  // namespace

fs::path depthSidecarPath(const fs::path& image) {
  fs::path sidecar = image;
  sidecar.replace_extension(".json");
  const std::string stem = image.stem().string();
  const std::string suffix = "-depth";
  if (!fs::exists(sidecar) && stem.size() > suffix.size() &&
      stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0) {
    const fs::path scanner = image.parent_path() / (stem.substr(0, stem.size() - suffix.size()) + ".json");
    if (fs::exists(scanner)) return scanner;
  }
  return sidecar;
}

DepthImageFile readDepthImage(const fs::path& path) {
  fs::path image = path;
  fs::path sidecarPath;
  nlohmann::json j;
  auto loadSidecar = [&](const fs::path& p) {
    const std::vector<unsigned char> bytes = readBytes(p);
    try {
      j = nlohmann::json::parse(bytes.begin(), bytes.end());
    } catch (const std::exception& e) {
      throw InputError(p.string() + ": not JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw InputError(p.string() + ": not a JSON object");
  };
  if (lowerExtension(path) == ".json") {
    sidecarPath = path;
    loadSidecar(sidecarPath);
    if (!j.contains("depth_png") || !j["depth_png"].is_string())
      throw InputError(sidecarPath.string() + ": 'depth_png' (the image file) is missing");
    image = sidecarPath.parent_path() / j["depth_png"].get<std::string>();
  } else {
    sidecarPath = depthSidecarPath(path);
  }
  const std::string ext = lowerExtension(image);
  if (ext != ".png" && ext != ".exr")
    throw InputError(image.string() + ": depth images are .png (16-bit) or .exr (float)");
  if (j.is_null()) loadSidecar(sidecarPath);
  DepthImageFile out;
  auto& in = out.image.intrinsics;
  const nlohmann::json& k = j.contains("intrinsics") && j["intrinsics"].is_object() ? j["intrinsics"] : j;
  // A size beyond int is refused before the conversion (which would be undefined behaviour).
  auto pixels = [&](const char* key) {
    const double v = number(k, sidecarPath, key);
    if (std::abs(v) >= 2147483648.0)
      throw InputError(sidecarPath.string() + ": '" + key + "' = " + std::to_string(v) +
                       " is not a pixel count");
    return int(v);
  };
  in.width = pixels("width");
  in.height = pixels("height");
  in.fx = number(k, sidecarPath, "fx");
  in.fy = number(k, sidecarPath, "fy");
  in.cx = number(k, sidecarPath, "cx");
  in.cy = number(k, sidecarPath, "cy");
  out.depthScale = number(j, sidecarPath, "depth_scale");
  if (!in.valid()) throw InputError(sidecarPath.string() + ": width, height, fx and fy must be positive");
  if (!(out.depthScale > 0)) throw InputError(sidecarPath.string() + ": depth_scale must be positive");
  if (!j.contains("pose") || !j["pose"].is_array() || j["pose"].size() != 16)
    throw InputError(sidecarPath.string() + ": 'pose' must be 16 numbers (row-major)");
  for (int q = 0; q < 16; ++q) {
    const auto& v = j["pose"][std::size_t(q)];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw InputError(sidecarPath.string() + ": pose[" + std::to_string(q) + "] is not a finite number");
    out.pose(q / 4, q % 4) = v.get<double>();
  }

  const std::vector<unsigned char> bytes = readBytes(image);
  cv::Mat mat;
  try {
    mat = cv::imdecode(bytes, cv::IMREAD_ANYDEPTH | cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(image.string() + ": cannot decode (" + e.what() + ")");
  }
  if (mat.empty()) throw InputError(image.string() + ": cannot decode the image");
  if (mat.channels() != 1)
    throw InputError(image.string() + ": " + std::to_string(mat.channels()) +
                     " channels, a depth image has one");
  if (mat.cols != in.width || mat.rows != in.height)
    throw InputError(image.string() + ": " + std::to_string(mat.cols) + " x " +
                     std::to_string(mat.rows) + " pixels but the sidecar says " +
                     std::to_string(in.width) + " x " + std::to_string(in.height));
  if (ext == ".png" && mat.depth() != CV_16U)
    throw InputError(image.string() + ": a depth PNG must be 16-bit unsigned");
  if (ext == ".exr" && mat.depth() != CV_32F)
    throw InputError(image.string() + ": a depth EXR must be 32-bit float");
  out.image.depth.resize(std::size_t(in.width) * std::size_t(in.height));
  for (int v = 0; v < in.height; ++v)
    for (int u = 0; u < in.width; ++u) {
      const double raw =
          ext == ".png" ? double(mat.at<std::uint16_t>(v, u)) : double(mat.at<float>(v, u));
      out.image.depth[std::size_t(v) * in.width + u] =
          std::isfinite(raw) && raw > 0 ? float(raw * out.depthScale) : 0.f;
    }
  return out;
}

void writeDepthImage(const fs::path& image, const DepthImageFile& depth) {
  const std::string ext = lowerExtension(image);
  const auto& in = depth.image.intrinsics;
  if (ext != ".png" && ext != ".exr")
    throw InputError(image.string() + ": depth images are written as .png or .exr");
  if (!in.valid() || depth.image.depth.size() != std::size_t(in.width) * std::size_t(in.height))
    throw InputError(image.string() + ": the depth values do not match the intrinsics' size");
  if (!(depth.depthScale > 0)) throw InputError(image.string() + ": depth_scale must be positive");
  cv::Mat mat(in.height, in.width, ext == ".png" ? CV_16UC1 : CV_32FC1);
  for (int v = 0; v < in.height; ++v)
    for (int u = 0; u < in.width; ++u) {
      const double d = depth.image.depth[std::size_t(v) * in.width + u];
      const double value = std::isfinite(d) && d > 0 ? d / depth.depthScale : 0.0;
      if (ext == ".png") {
        const double rounded = std::round(value);
        if (rounded > 65535.0)
          throw InputError(image.string() + ": pixel (" + std::to_string(u) + ", " +
                           std::to_string(v) + ") depth " + std::to_string(d) +
                           " does not fit 16 bits at depth_scale " + std::to_string(depth.depthScale));
        mat.at<std::uint16_t>(v, u) = std::uint16_t(rounded);
      } else {
        mat.at<float>(v, u) = float(value);
      }
    }
  std::vector<unsigned char> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(ext, mat, bytes);
  } catch (const cv::Exception& e) {
    throw InputError(image.string() + ": cannot encode (" + e.what() + ")");
  }
  if (!ok) throw InputError(image.string() + ": OpenCV cannot encode " + ext);
  nlohmann::json j;
  j["depth_png"] = image.filename().string();
  j["depth_scale"] = depth.depthScale;
  j["depth_meaning"] = "z-depth along the optical axis = pixel value * depth_scale model units; 0 = none";
  j["intrinsics"] = {{"width", in.width}, {"height", in.height}, {"fx", in.fx},
                     {"fy", in.fy},       {"cx", in.cx},         {"cy", in.cy}};
  j["pose"] = nlohmann::json::array();
  for (int k = 0; k < 16; ++k) j["pose"].push_back(depth.pose(k / 4, k % 4));
  pointcloud::AtomicFile file(image);
  file.write(bytes.data(), bytes.size());
  file.commit();
  fs::path sidecar = image;
  sidecar.replace_extension(".json");
  pointcloud::writeTextFileAtomically(sidecar, j.dump(2) + "\n");
}

RangeScan depthImageToScan(const DepthImageFile& depth, const ScanNormalOptions& options) {
  RangeScan scan;
  scan.cloud = pointcloud::depthToPointCloud(depth.image);
  scan.pose = depth.pose;
  scan.cloud.normals = scanNormals(scan.cloud, Eigen::Vector3d::Zero(), options);
  return scan;
}

}  // namespace pf::registration
