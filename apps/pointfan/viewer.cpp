#include "apps/pointfan/viewer.h"

#include "apps/pointfan/html_escape.h"

#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

// kViewerJs, kViewerCss: apps/pointfan/viewer/viewer.{js,css}, embedded by CMake so that the
// build tree and an installed program write the same files without looking for them on disk.
#include "apps/pointfan/viewer_assets.inc"

#ifndef PF_THREE_JS_DIR
#define PF_THREE_JS_DIR "/usr/share/javascript/three"
#endif

namespace pf::cli {

namespace {

namespace fs = std::filesystem;
using pointcloud::TriangleMesh;

// Cells grow by this factor per clustering round: at most ~5 % more triangles removed than
// needed, and a 10^6-triangle model fits a 1.5e5 budget in a handful of rounds.
constexpr double kCellGrowth = 1.25;
// The colour scale ends at this percentile of all distances, so that a few far outliers do not
// turn every other point the colour of zero.
constexpr double kScalePercentile = 0.95;

// What the browser gets of one model.
struct BrowserModel {
  std::vector<float> positions;  // xyz, relative to the common origin
  std::vector<float> normals;    // xyz, unit (zero where unknown)
  std::vector<std::uint32_t> indices;
  std::vector<float> distances;  // per vertex, or empty
  double cellSize = 0.0;         // 0 = not decimated
};

std::string base64(const void* data, std::size_t size) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < size) {
    std::uint32_t v = bytes[i] << 16;
    if (i + 1 < size) v |= bytes[i + 1] << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

template <typename T>
std::string base64Of(const std::vector<T>& values) {
  static_assert(std::is_arithmetic_v<T>);
  return base64(values.data(), values.size() * sizeof(T));
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw InputError(path.string() + ": cannot write");
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(path.string() +
                             ": missing (install Debian's libjs-three: scripts/setup does)");
  }
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::array<double, 3> vector3(const nlohmann::json& camera, const char* key) {
  const auto it = camera.find(key);
  if (it == camera.end() || !it->is_array() || it->size() != 3) {
    throw InputError(std::string("viewer: camera: \"") + key + "\" must be 3 numbers");
  }
  std::array<double, 3> v{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number() || !std::isfinite((*it)[i].get<double>())) {
      throw InputError(std::string("viewer: camera: \"") + key + "\" must be 3 finite numbers");
    }
    v[i] = (*it)[i].get<double>();
  }
  return v;
}

// The camera as the viewer uses it, after the checks eval::lookAt and pinholeFromFov make.
nlohmann::json checkedCamera(const nlohmann::json& camera) {
  if (camera.is_null()) return nullptr;
  if (!camera.is_object()) throw InputError("viewer: camera: not a JSON object");
  const auto eye = vector3(camera, "eye");
  const auto target = vector3(camera, "target");
  const auto up = vector3(camera, "up");
  const Eigen::Vector3d e(eye[0], eye[1], eye[2]), t(target[0], target[1], target[2]),
      u(up[0], up[1], up[2]);
  if (!((t - e).norm() > 0.0)) throw InputError("viewer: camera: eye and target coincide");
  if (!(u.cross((e - t).normalized()).norm() > 1e-9 * u.norm())) {
    throw InputError("viewer: camera: up is parallel to the view");
  }
  const auto fov = camera.find("fov_deg");
  if (fov == camera.end() || !fov->is_number() ||
      !(fov->get<double>() > 0.0 && fov->get<double>() < 180.0)) {
    throw InputError("viewer: camera: \"fov_deg\" must be a number in (0, 180)");
  }
  nlohmann::json checked = {
      {"eye", eye}, {"target", target}, {"up", up}, {"fov_deg", fov->get<double>()}};
  for (const char* key : {"width", "height"}) {
    const auto it = camera.find(key);
    if (it == camera.end() || !it->is_number_integer() || it->get<long long>() <= 0) {
      throw InputError(std::string("viewer: camera: \"") + key + "\" must be a positive integer");
    }
    checked[key] = it->get<long long>();
  }
  return checked;
}

// Area-weighted vertex normals (eval::vertexNormalsFromFaces, which `pointfan render` shades
// meshes without normals by), zero for a vertex in no face.
void normalsFromFaces(BrowserModel& m) {
  const std::size_t n = m.positions.size() / 3;
  std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
  auto p = [&](std::uint32_t i) {
    return Eigen::Vector3d(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
  };
  for (std::size_t f = 0; f + 2 < m.indices.size(); f += 3) {
    const std::uint32_t a = m.indices[f], b = m.indices[f + 1], c = m.indices[f + 2];
    const Eigen::Vector3d face = (p(b) - p(a)).cross(p(c) - p(a));
    sum[a] += face;
    sum[b] += face;
    sum[c] += face;
  }
  m.normals.assign(3 * n, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const double len = sum[i].norm();
    if (!(len > 0.0)) continue;
    for (int k = 0; k < 3; ++k) m.normals[3 * i + k] = float(sum[i][k] / len);
  }
}

// Vertex clustering with cells of `cell` (0 = every vertex its own cluster): the cluster of
// each vertex, and the triangles left (no two corners in one cluster, each set of three
// clusters once, in the order and orientation of its first triangle).
struct Clustering {
  std::vector<std::uint32_t> clusterOf;
  std::size_t clusters = 0;
  std::vector<std::uint32_t> triangles;
};

struct TripleHash {
  std::size_t operator()(const std::array<std::uint32_t, 3>& t) const {
    std::uint64_t h = t[0];
    h = h * 0x9E3779B97F4A7C15ull + t[1];
    h = h * 0x9E3779B97F4A7C15ull + t[2];
    return std::size_t(h ^ (h >> 29));
  }
};

Clustering cluster(const TriangleMesh& mesh, const Eigen::Vector3d& origin, double cell,
                   const std::vector<bool>& used) {
  Clustering c;
  const auto& pos = mesh.vertices.positions;
  c.clusterOf.assign(pos.size(), UINT32_MAX);
  std::unordered_map<std::uint64_t, std::uint32_t> cells;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    if (!used[i]) continue;
    if (cell <= 0.0) {
      c.clusterOf[i] = std::uint32_t(c.clusters++);
      continue;
    }
    // 21 bits per axis: 2 million cells a side, far beyond any budget's grid.
    std::uint64_t key = 0;
    for (int k = 0; k < 3; ++k) {
      const auto q =
          std::uint64_t(std::int64_t(std::floor((pos[i][k] - origin[k]) / cell)) & ((1 << 21) - 1));
      key = (key << 21) | q;
    }
    const auto [it, added] = cells.emplace(key, std::uint32_t(c.clusters));
    if (added) ++c.clusters;
    c.clusterOf[i] = it->second;
  }
  std::unordered_set<std::array<std::uint32_t, 3>, TripleHash> seen;
  seen.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) {
    const std::uint32_t a = c.clusterOf[f[0]], b = c.clusterOf[f[1]], d = c.clusterOf[f[2]];
    if (a == b || b == d || a == d) continue;
    std::array<std::uint32_t, 3> key{a, b, d};
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) continue;
    c.triangles.insert(c.triangles.end(), {a, b, d});
  }
  return c;
}

BrowserModel browserModel(const TriangleMesh& mesh, const std::vector<double>* distances,
                          const Eigen::Vector3d& origin, const ViewerOptions& options) {
  const auto& pos = mesh.vertices.positions;
  const bool points = mesh.faces.empty();
  // Triangles show only the vertices they use (fans leave isolated points out of every fan).
  std::vector<bool> used(pos.size(), points);
  for (const auto& f : mesh.faces) {
    for (auto v : f) used[v] = true;
  }
  const std::size_t budget = points ? options.pointBudget : options.triangleBudget;
  const std::size_t size = points ? pos.size() : mesh.faces.size();
  const auto box = pointcloud::boundingBox(pos);
  double cell = 0.0;
  Clustering c;
  if (size <= budget) {
    c = cluster(mesh, origin, 0.0, used);
  } else {
    // A grid of ~budget cells over the box's surface (triangles ~ 2 x cells for a closed one).
    cell = std::max(box.diagonal().norm(), 1e-12) /
           std::sqrt(double(std::max<std::size_t>(budget, 1)));
    for (;;) {
      c = cluster(mesh, box.min, cell, used);
      if ((points ? c.clusters : c.triangles.size() / 3) <= budget) break;
      cell *= kCellGrowth;
    }
  }
  BrowserModel m;
  m.cellSize = cell;
  m.indices = std::move(c.triangles);
  std::vector<Eigen::Vector3d> sumPos(c.clusters, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> sumNormal(c.clusters, Eigen::Vector3d::Zero());
  std::vector<double> sumDistance(c.clusters, 0.0);
  std::vector<std::uint32_t> count(c.clusters, 0);
  const bool normals = mesh.vertices.hasNormals();
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const std::uint32_t k = c.clusterOf[i];
    if (k == UINT32_MAX) continue;
    sumPos[k] += pos[i] - origin;
    if (normals && mesh.vertices.normals[i].allFinite()) {
      sumNormal[k] += mesh.vertices.normals[i].cast<double>();
    }
    if (distances) sumDistance[k] += (*distances)[i];
    ++count[k];
  }
  m.positions.resize(3 * c.clusters);
  for (std::size_t k = 0; k < c.clusters; ++k) {
    for (int a = 0; a < 3; ++a) m.positions[3 * k + a] = float(sumPos[k][a] / count[k]);
  }
  if (normals) {
    m.normals.assign(3 * c.clusters, 0.0f);
    for (std::size_t k = 0; k < c.clusters; ++k) {
      const double len = sumNormal[k].norm();
      if (!(len > 0.0)) continue;
      for (int a = 0; a < 3; ++a) m.normals[3 * k + a] = float(sumNormal[k][a] / len);
    }
  } else if (!points) {
    normalsFromFaces(m);
  }
  if (distances) {
    m.distances.resize(c.clusters);
    for (std::size_t k = 0; k < c.clusters; ++k) m.distances[k] = float(sumDistance[k] / count[k]);
  }
  return m;
}

// The model's payload script: assigns the base64 arrays to window.pfViewerModels[name].
std::string modelScript(const std::string& name, const BrowserModel& m) {
  std::vector<std::int16_t> normals(m.normals.size());
  for (std::size_t i = 0; i < normals.size(); ++i) {
    normals[i] = std::int16_t(std::lround(std::clamp(m.normals[i], -1.0f, 1.0f) * 32767.0f));
  }
  nlohmann::json payload = {{"vertices", m.positions.size() / 3},
                            {"positions", base64Of(m.positions)}};
  if (!normals.empty()) payload["normals"] = base64Of(normals);
  if (!m.indices.empty()) {
    if (m.positions.size() / 3 <= 65536) {
      std::vector<std::uint16_t> small(m.indices.begin(), m.indices.end());
      payload["indices"] = base64Of(small);
      payload["index_type"] = "uint16";
    } else {
      payload["indices"] = base64Of(m.indices);
      payload["index_type"] = "uint32";
    }
  }
  if (!m.distances.empty()) payload["distances"] = base64Of(m.distances);
  return "(window.pfViewerModels = window.pfViewerModels || {})[" + nlohmann::json(name).dump() +
         "] = " + payload.dump() + ";\n";
}

// A file name for model `index` called `name`: its index, then its letters and digits.
std::string modelFileName(std::size_t index, const std::string& name) {
  std::string stem;
  for (char ch : name) {
    const bool plain = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                       (ch >= '0' && ch <= '9') || ch == '-' || ch == '_';
    stem += plain ? ch : '_';
  }
  char prefix[32];  // room for any size_t: no truncation warning
  std::snprintf(prefix, sizeof prefix, "%02zu-", index);
  return prefix + stem.substr(0, 60) + ".js";
}

double percentile(std::vector<float> values, double q) {
  if (values.empty()) return 0.0;
  const std::size_t k =
      std::min(values.size() - 1, std::size_t(q * double(values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  return values[k];
}

std::string withThousands(std::uint64_t n) {
  std::string digits = std::to_string(n);
  for (int i = int(digits.size()) - 3; i > 0; i -= 3) digits.insert(std::size_t(i), ",");
  return digits;
}

// What one model's caption says about its counts.
std::string countsText(const nlohmann::json& model) {
  const bool points = model["kind"] == "points";
  const char* unit = points ? " points" : " triangles";
  const auto shown =
      points ? model["vertices"].get<std::uint64_t>() : model["faces"].get<std::uint64_t>();
  const auto input =
      points ? model["vertices_in"].get<std::uint64_t>() : model["faces_in"].get<std::uint64_t>();
  std::string text = withThousands(shown) + unit;
  if (model["decimated"].get<bool>()) text += " (decimated from " + withThousands(input) + ")";
  return text;
}

// The block with its asset paths under `prefix` ("viewer/" from OUT, "" from OUT/viewer/).
std::string viewerBlock(const nlohmann::json& manifest, const std::string& prefix) {
  std::ostringstream html;
  html << "<section class=\"pf-viewer-section\">\n<link rel=\"stylesheet\" href=\"" << prefix
       << "viewer.css\">\n<div class=\"pf-viewer\" id=\"pf-viewer\" data-status=\"loading\">\n"
       << "<div class=\"pf-viewer-toolbar\">\n"
       << "<button type=\"button\" data-action=\"reset\">Reset view</button>\n";
  if (!manifest["camera"].is_null()) {
    html
        << "<button type=\"button\" data-action=\"embree-view-0\" title=\"The camera of the Embree "
           "still image (URL #embree-view-0)\">Embree view 0</button>\n";
  }
  html << "<label>Shading <select data-control=\"shading\"><option value=\"phong\">Phong "
          "(vertex normals)</option><option value=\"flat\">flat (face normals)</option>"
          "</select></label>\n"
       << "<label><input type=\"checkbox\" data-control=\"wireframe\"> wireframe</label>\n";
  if (!manifest["colour_scale"].is_null()) {
    html << "<label><input type=\"checkbox\" data-control=\"distances\"> distance to the "
            "reference</label>\n";
  }
  html << "</div>\n<p class=\"pf-viewer-nowebgl\" hidden>WebGL is not available in this browser: "
          "the still images of the report show the same models.</p>\n"
       << "<div class=\"pf-viewer-grid\">\n";
  for (const auto& model : manifest["models"]) {
    const std::string name = model["name"];
    html << "<figure class=\"pf-viewer-cell\" data-model=\"" << htmlEscape(name)
         << "\"><div class=\"pf-viewer-canvas\"></div><figcaption><b>" << htmlEscape(name)
         << "</b>: " << countsText(model) << "</figcaption></figure>\n";
  }
  html << "</div>\n<div class=\"pf-viewer-legend\" hidden></div>\n"
       << "<p class=\"pf-viewer-caption\">Every canvas shows its model from one shared camera: "
          "drag to orbit, right-drag (or shift-drag) to pan, wheel to zoom, in any canvas. "
          "Lighting as in the Embree stills (key, fill and head lights fixed to the camera). ";
  const auto& d = manifest["decimation"];
  html << "Models over " << withThousands(d["triangle_budget"].get<std::uint64_t>())
       << " triangles (" << withThousands(d["point_budget"].get<std::uint64_t>())
       << " points without faces) are decimated for the browser by " << htmlEscape(d["method"])
       << "; the counts are under each canvas.";
  if (!manifest["colour_scale"].is_null()) {
    html << " Distance colours: unsigned distance of each vertex to the reference (pointfan "
            "evaluate), mean over a decimation cell, on a scale ending at the 95th percentile of "
            "all models' distances.";
  }
  html << "</p>\n</div>\n";
  for (const char* script : {"three.min.js", "OrbitControls.js", "manifest.js"}) {
    html << "<script src=\"" << prefix << script << "\"></script>\n";
  }
  for (const auto& model : manifest["models"]) {
    html << "<script src=\"" << prefix << "models/" << model["file"].get<std::string>()
         << "\"></script>\n";
  }
  html << "<script src=\"" << prefix << "viewer.js\"></script>\n</section>\n";
  return html.str();
}

}  // namespace

nlohmann::json writeViewer(const fs::path& out, const std::vector<ViewerModel>& models,
                           const nlohmann::json& embreeCamera, const ViewerOptions& options) {
  if (models.empty()) throw InputError("viewer: no models to show");
  if (options.triangleBudget < 1 || options.pointBudget < 1) {
    throw InputError("viewer: the triangle and point budgets must be positive");
  }
  std::set<std::string> names;
  for (const auto& model : models) {
    if (model.name.empty()) throw InputError(model.mesh.string() + ": the model has no name");
    if (!names.insert(model.name).second) {
      throw InputError("viewer: the name \"" + model.name + "\" is given twice");
    }
  }
  const nlohmann::json camera = checkedCamera(embreeCamera);

  std::vector<TriangleMesh> meshes;
  std::vector<std::vector<double>> distances(models.size());
  for (std::size_t i = 0; i < models.size(); ++i) {
    meshes.push_back(pointcloud::readMesh(models[i].mesh));
    if (meshes.back().vertices.empty())
      throw InputError(models[i].mesh.string() + ": has no points");
    if (models[i].distances.empty()) continue;
    const auto cloud = pointcloud::readPointCloud(models[i].distances);
    const auto* field = cloud.scalar("distance");
    if (!field) {
      throw InputError(models[i].distances.string() + ": has no vertex property \"distance\"");
    }
    if (field->values.size() != meshes.back().vertices.size()) {
      throw InputError(models[i].distances.string() + ": " + std::to_string(field->values.size()) +
                       " distances for the " + std::to_string(meshes.back().vertices.size()) +
                       " vertices of " + models[i].mesh.string());
    }
    distances[i] = field->values;
  }

  // One origin for all (the first model's box centre): float32 positions keep their precision.
  const auto firstBox = pointcloud::boundingBox(meshes.front().vertices.positions);
  const Eigen::Vector3d origin = 0.5 * (firstBox.min + firstBox.max);
  double radius = 0.0;
  for (const auto& mesh : meshes) {
    for (const auto& p : mesh.vertices.positions) radius = std::max(radius, (p - origin).norm());
  }

  std::vector<BrowserModel> browser;
  std::vector<float> allDistances;
  for (std::size_t i = 0; i < models.size(); ++i) {
    browser.push_back(browserModel(meshes[i], models[i].distances.empty() ? nullptr : &distances[i],
                                   origin, options));
    allDistances.insert(allDistances.end(), browser.back().distances.begin(),
                        browser.back().distances.end());
  }

  const fs::path finalDir = out / "viewer";
  const fs::path tmp = out / ".viewer.pftmp";
  std::error_code ec;
  fs::create_directories(out, ec);
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp / "models", ec);
  if (!fs::is_directory(tmp / "models"))
    throw InputError(out.string() + ": cannot create the folder");

  nlohmann::json manifest;
  manifest["version"] = 1;
  manifest["three"] = "three.js r111 (Debian libjs-three), copied beside the page";
  manifest["decimation"] = {
      {"method", "vertex clustering on a uniform grid (cluster = mean of its vertices)"},
      {"triangle_budget", options.triangleBudget},
      {"point_budget", options.pointBudget}};
  manifest["origin"] = {origin.x(), origin.y(), origin.z()};
  manifest["radius"] = radius;
  manifest["camera"] = camera;
  manifest["models"] = nlohmann::json::array();
  try {
    for (std::size_t i = 0; i < models.size(); ++i) {
      const BrowserModel& m = browser[i];
      const bool points = meshes[i].faces.empty();
      nlohmann::json entry = {{"name", models[i].name},
                              {"file", modelFileName(i, models[i].name)},
                              {"kind", points ? "points" : "triangles"},
                              {"vertices_in", meshes[i].vertices.size()},
                              {"faces_in", meshes[i].faces.size()},
                              {"vertices", m.positions.size() / 3},
                              {"faces", m.indices.size() / 3},
                              {"decimated", m.cellSize > 0.0},
                              {"has_normals", !m.normals.empty()},
                              {"has_distances", !m.distances.empty()}};
      if (m.cellSize > 0.0) entry["cell_size"] = m.cellSize;
      if (!m.distances.empty()) {
        const auto [lo, hi] = std::minmax_element(m.distances.begin(), m.distances.end());
        entry["distance"] = {{"min", *lo},
                             {"max", *hi},
                             {"mean", std::accumulate(m.distances.begin(), m.distances.end(), 0.0) /
                                          double(m.distances.size())}};
      }
      writeText(tmp / "models" / entry["file"].get<std::string>(), modelScript(models[i].name, m));
      manifest["models"].push_back(entry);
    }
    if (allDistances.empty()) {
      manifest["colour_scale"] = nullptr;
    } else {
      const double top = percentile(allDistances, kScalePercentile);
      const double max = *std::max_element(allDistances.begin(), allDistances.end());
      manifest["colour_scale"] = {
          {"quantity", "unsigned distance to the reference"},
          {"property", "distance"},
          {"units", "model units"},
          {"map", "viridis"},
          {"min", 0.0},
          {"max", top > 0.0 ? top : (max > 0.0 ? max : 1.0)},
          {"max_is", "95th percentile of all models' distances (larger ones clipped)"}};
    }
    const fs::path three = PF_THREE_JS_DIR;
    writeText(tmp / "three.min.js", readText(three / "three.min.js"));
    writeText(tmp / "OrbitControls.js", readText(three / "examples/js/controls/OrbitControls.js"));
    writeText(tmp / "viewer.js", kViewerJs);
    writeText(tmp / "viewer.css", kViewerCss);
    writeText(tmp / "manifest.js", "window.pfViewerManifest = " + manifest.dump() + ";\n");
    writeText(tmp / "index.html",
              "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<meta "
              "name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>pointfan "
              "viewer</title>\n<style>body{font-family:sans-serif;margin:16px;max-width:1248px}"
              "</style></head>\n<body>\n<h1>pointfan viewer</h1>\n" +
                  viewerBlock(manifest, "") + "</body></html>\n");
    fs::remove_all(finalDir, ec);
    fs::rename(tmp, finalDir);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  return manifest;
}

std::string viewerHtml(const nlohmann::json& manifest) {
  return viewerBlock(manifest, "viewer/");
}

}  // namespace pf::cli
