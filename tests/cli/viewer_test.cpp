// writeViewer and viewerHtml (apps/pointfan/viewer.h): the files of OUT/viewer/, the manifest's
// counts, decimation within the budget and close to the surface, the payloads' sizes, and bad
// input refused with nothing left behind. The page itself is tested in Chromium (tests/browser/).

#include "apps/pointfan/viewer.h"

#include "pointcloud/io.h"
#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
using cli::ViewerModel;

constexpr double kPi = 3.14159265358979323846;

// A closed latitude-longitude sphere: `rings` x `segments` quads as triangles plus the caps,
// outward normals when `withNormals`.
pointcloud::TriangleMesh uvSphere(int rings, int segments, double radius, bool withNormals) {
  pointcloud::TriangleMesh mesh;
  auto& v = mesh.vertices;
  v.positions.push_back({0, radius, 0});
  for (int r = 1; r < rings; ++r) {
    const double theta = kPi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * kPi * s / segments;
      v.positions.push_back(radius * Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                                     std::cos(theta),
                                                     std::sin(theta) * std::sin(phi)));
    }
  }
  v.positions.push_back({0, -radius, 0});
  const auto ring = [&](int r, int s) {
    return std::uint32_t(1 + (r - 1) * segments + (s % segments));
  };
  const std::uint32_t bottom = std::uint32_t(v.positions.size() - 1);
  for (int s = 0; s < segments; ++s) {
    mesh.faces.push_back({0, ring(1, s + 1), ring(1, s)});
    for (int r = 1; r + 1 < rings; ++r) {
      mesh.faces.push_back({ring(r, s), ring(r, s + 1), ring(r + 1, s)});
      mesh.faces.push_back({ring(r, s + 1), ring(r + 1, s + 1), ring(r + 1, s)});
    }
    mesh.faces.push_back({bottom, ring(rings - 1, s), ring(rings - 1, s + 1)});
  }
  if (withNormals) {
    for (const auto& p : v.positions) v.normals.push_back((p / radius).cast<float>());
  }
  return mesh;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<unsigned char> unbase64(const std::string& text) {
  std::vector<unsigned char> out;
  std::uint32_t buffer = 0;
  int bits = 0;
  for (char ch : text) {
    int v = -1;
    if (ch >= 'A' && ch <= 'Z') v = ch - 'A';
    if (ch >= 'a' && ch <= 'z') v = ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') v = ch - '0' + 52;
    if (ch == '+') v = 62;
    if (ch == '/') v = 63;
    if (v < 0) continue;
    buffer = (buffer << 6) | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back((buffer >> bits) & 0xff);
    }
  }
  return out;
}

// The JSON payload a models/*.js file assigns.
nlohmann::json payloadOf(const fs::path& script) {
  const std::string text = readText(script);
  const auto start = text.find("] = ");
  EXPECT_NE(start, std::string::npos) << script;
  std::string body = text.substr(start + 4);
  while (!body.empty() && (body.back() == '\n' || body.back() == ';')) body.pop_back();
  return nlohmann::json::parse(body);
}

template <typename T>
std::vector<T> decoded(const nlohmann::json& payload, const char* key) {
  const auto bytes = unbase64(payload.at(key).get<std::string>());
  EXPECT_EQ(bytes.size() % sizeof(T), 0u) << key;
  std::vector<T> values(bytes.size() / sizeof(T));
  std::memcpy(values.data(), bytes.data(), values.size() * sizeof(T));
  return values;
}

const nlohmann::json kCamera = {{"eye", {0.0, 0.5, 4.0}}, {"target", {0.0, 0.0, 0.0}},
                                {"up", {0.0, 1.0, 0.0}},  {"fov_deg", 40.0},
                                {"width", 512},           {"height", 384}};

class WriteViewer : public ::testing::Test {
 protected:
  void SetUp() override {
    // 60 x 120: 14,160 triangles, 7,082 vertices.
    fine_ = uvSphere(60, 120, 1.0, true);
    pointcloud::writePly(dir_ / "fine.ply", fine_);
    auto coarse = uvSphere(10, 20, 1.0, false);
    pointcloud::writePly(dir_ / "coarse.ply", coarse);
    coarseVertices_ = coarse.vertices.size();
    pointcloud::PointCloud points = sphere(5000, 1.0);
    pointcloud::writePly(dir_ / "points.ply", points);
    // Distances of the fine sphere's vertices: their height above the equator (analytic).
    pointcloud::PointCloud distances = fine_.vertices;
    pointcloud::ScalarField field{"distance", "float", {}};
    for (const auto& p : distances.positions) field.values.push_back(std::abs(p.y()));
    distances.scalars.push_back(field);
    pointcloud::writePly(dir_ / "fine-distances.ply", distances);
  }
  std::vector<ViewerModel> models() const {
    return {{"reference", dir_ / "fine.ply", {}},
            {"fans", dir_ / "fine.ply", dir_ / "fine-distances.ply"},
            {"coarse (Poisson)", dir_ / "coarse.ply", {}},
            {"points", dir_ / "points.ply", {}}};
  }
  TempDir dir_;
  pointcloud::TriangleMesh fine_;
  std::size_t coarseVertices_ = 0;
};

TEST_F(WriteViewer, WritesEveryFileAndTheCountsOfEachModel) {
  const auto manifest = cli::writeViewer(dir_ / "out", models(), kCamera);
  const fs::path viewer = dir_ / "out" / "viewer";
  for (const char* file : {"three.min.js", "OrbitControls.js", "viewer.js", "viewer.css",
                           "manifest.js", "index.html"}) {
    EXPECT_TRUE(fs::is_regular_file(viewer / file)) << file;
    EXPECT_GT(fs::file_size(viewer / file), 100u) << file;
  }
  EXPECT_FALSE(fs::exists(dir_ / "out" / ".viewer.pftmp"));
  ASSERT_EQ(manifest["models"].size(), 4u);
  const auto& ref = manifest["models"][0];
  EXPECT_EQ(ref["name"], "reference");
  EXPECT_EQ(ref["kind"], "triangles");
  EXPECT_EQ(ref["vertices_in"], fine_.vertices.size());
  EXPECT_EQ(ref["faces_in"], fine_.faces.size());
  // Under the budget: every vertex and triangle kept.
  EXPECT_EQ(ref["vertices"], fine_.vertices.size());
  EXPECT_EQ(ref["faces"], fine_.faces.size());
  EXPECT_FALSE(ref["decimated"].get<bool>());
  EXPECT_EQ(manifest["models"][2]["file"], "02-coarse__Poisson_.js");
  EXPECT_EQ(manifest["models"][3]["kind"], "points");
  EXPECT_EQ(manifest["models"][3]["vertices"], 5000);
  EXPECT_EQ(manifest["camera"], kCamera);
  for (const auto& m : manifest["models"]) {
    const fs::path script = viewer / "models" / m["file"].get<std::string>();
    ASSERT_TRUE(fs::is_regular_file(script)) << script;
    const auto payload = payloadOf(script);
    EXPECT_EQ(decoded<float>(payload, "positions").size(), 3 * m["vertices"].get<std::size_t>());
    if (m["kind"] == "triangles") {
      // Normals everywhere: the file's own, or area-weighted from the faces (coarse.ply).
      EXPECT_EQ(decoded<std::int16_t>(payload, "normals").size(),
                3 * m["vertices"].get<std::size_t>());
      ASSERT_EQ(payload["index_type"], "uint16");
      const auto indices = decoded<std::uint16_t>(payload, "indices");
      EXPECT_EQ(indices.size(), 3 * m["faces"].get<std::size_t>());
      for (auto i : indices) ASSERT_LT(i, m["vertices"].get<std::size_t>());
    }
  }
}

TEST_F(WriteViewer, PositionsAreRelativeToTheCommonOriginAndNormalsPointOutwards) {
  const auto manifest = cli::writeViewer(dir_ / "out", models(), kCamera);
  // The unit sphere is centred at 0: the origin is its box centre, the radius 1.
  constexpr double kFloat = 1e-6;  // float32 coordinates of a unit sphere
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(manifest["origin"][k].get<double>(), 0.0, kFloat);
  EXPECT_NEAR(manifest["radius"].get<double>(), 1.0, kFloat);
  const auto payload = payloadOf(dir_ / "out/viewer/models/02-coarse__Poisson_.js");
  const auto p = decoded<float>(payload, "positions");
  const auto n = decoded<std::int16_t>(payload, "normals");
  // Area-weighted normals of a convex sphere point outwards, within the facet angle (18 deg).
  for (std::size_t i = 0; i < p.size() / 3; ++i) {
    const Eigen::Vector3d pos(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    const Eigen::Vector3d normal = Eigen::Vector3d(n[3 * i], n[3 * i + 1], n[3 * i + 2]) / 32767.0;
    EXPECT_NEAR(pos.norm(), 1.0, kFloat);
    EXPECT_GT(normal.normalized().dot(pos.normalized()), std::cos(18.0 * kPi / 180.0)) << i;
  }
}

TEST_F(WriteViewer, DecimatesOverTheBudgetCloseToTheSurface) {
  cli::ViewerOptions options;
  options.triangleBudget = 2000;
  options.pointBudget = 1000;
  const auto manifest = cli::writeViewer(dir_ / "out", models(), kCamera, options);
  const auto& fans = manifest["models"][1];
  EXPECT_TRUE(fans["decimated"].get<bool>());
  EXPECT_LE(fans["faces"].get<std::size_t>(), options.triangleBudget);
  // The cell grows by 1.25x a round: the result is not far under the budget either.
  EXPECT_GT(fans["faces"].get<std::size_t>(), options.triangleBudget / 3);
  EXPECT_EQ(fans["faces_in"], fine_.faces.size());
  const double cell = fans["cell_size"].get<double>();
  const auto payload = payloadOf(dir_ / "out/viewer/models/01-fans.js");
  const auto p = decoded<float>(payload, "positions");
  const auto d = decoded<float>(payload, "distances");
  ASSERT_EQ(d.size(), p.size() / 3);
  for (std::size_t i = 0; i < p.size() / 3; ++i) {
    const Eigen::Vector3d pos(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    // A cluster's mean lies inside the sphere's chord region of its cell: within one cell
    // diagonal of the surface.
    EXPECT_NEAR(pos.norm(), 1.0, std::sqrt(3.0) * cell) << i;
    // The mean |y| of a cell's vertices is within a cell of the mean position's |y|.
    EXPECT_NEAR(d[i], std::abs(pos.y()), std::sqrt(3.0) * cell) << i;
  }
  const auto& points = manifest["models"][3];
  EXPECT_TRUE(points["decimated"].get<bool>());
  EXPECT_LE(points["vertices"].get<std::size_t>(), options.pointBudget);
  // The colour scale: 0 to the 95th percentile of |y| over the fans' clusters, below 1.
  const auto& scale = manifest["colour_scale"];
  EXPECT_EQ(scale["units"], "model units");
  EXPECT_GT(scale["max"].get<double>(), 0.8);
  EXPECT_LT(scale["max"].get<double>(), 1.0);
  // The caption says what was decimated, from how much.
  const std::string html = cli::viewerHtml(manifest);
  EXPECT_NE(html.find("(decimated from 14,160)"), std::string::npos) << html;
  EXPECT_NE(html.find("vertex clustering"), std::string::npos);
}

TEST_F(WriteViewer, TheHtmlBlockLoadsEveryScriptRelativeToOut) {
  const auto manifest = cli::writeViewer(dir_ / "out", models(), nullptr);
  EXPECT_TRUE(manifest["camera"].is_null());
  EXPECT_TRUE(manifest["colour_scale"].is_object());
  const std::string html = cli::viewerHtml(manifest);
  for (const char* src :
       {"viewer/three.min.js", "viewer/OrbitControls.js", "viewer/manifest.js",
        "viewer/models/00-reference.js", "viewer/models/03-points.js", "viewer/viewer.js"}) {
    const std::string tag = std::string("<script src=\"") + src + "\"></script>";
    EXPECT_NE(html.find(tag), std::string::npos) << tag;
    EXPECT_TRUE(fs::exists(dir_ / "out" / src)) << src;
  }
  EXPECT_EQ(html.find("Embree view 0"), std::string::npos) << "no camera, no button";
  EXPECT_NE(html.find("coarse (Poisson)"), std::string::npos);
  // The standalone page loads the same scripts from its own folder.
  const std::string index = readText(dir_ / "out/viewer/index.html");
  EXPECT_NE(index.find("<script src=\"models/00-reference.js\"></script>"), std::string::npos);
}

TEST_F(WriteViewer, RefusesBadInputAndLeavesNothing) {
  const auto refused = [&](const std::vector<ViewerModel>& m, const nlohmann::json& camera) {
    EXPECT_THROW(cli::writeViewer(dir_ / "bad", m, camera), InputError);
    EXPECT_FALSE(fs::exists(dir_ / "bad" / "viewer"));
    EXPECT_FALSE(fs::exists(dir_ / "bad" / ".viewer.pftmp"));
  };
  refused({}, kCamera);
  refused({{"", dir_ / "fine.ply", {}}}, kCamera);
  refused({{"a", dir_ / "fine.ply", {}}, {"a", dir_ / "coarse.ply", {}}}, kCamera);
  refused({{"a", dir_ / "missing.ply", {}}}, kCamera);
  // Distances of another mesh (vertex count differs), and a file without `distance`.
  refused({{"a", dir_ / "coarse.ply", dir_ / "fine-distances.ply"}}, kCamera);
  refused({{"a", dir_ / "fine.ply", dir_ / "fine.ply"}}, kCamera);
  pointcloud::writePly(dir_ / "empty.ply", pointcloud::TriangleMesh{});
  refused({{"a", dir_ / "empty.ply", {}}}, kCamera);
  const std::vector<ViewerModel> one = {{"a", dir_ / "fine.ply", {}}};
  for (const char* key : {"eye", "target", "up", "fov_deg", "width", "height"}) {
    auto camera = kCamera;
    camera.erase(key);
    refused(one, camera);
  }
  auto camera = kCamera;
  camera["fov_deg"] = 180.0;
  refused(one, camera);
  camera = kCamera;
  camera["target"] = camera["eye"];
  refused(one, camera);
  camera = kCamera;
  camera["up"] = {0.0, 0.5, 4.0};  // along the view
  refused(one, camera);
  camera = kCamera;
  camera["width"] = 0;
  refused(one, camera);
  camera = kCamera;
  camera["eye"] = {0.0, std::nan(""), 1.0};
  refused(one, camera);
  refused(one, "camera");
}

TEST_F(WriteViewer, OnePointDuplicatesCollinearAndNaN) {
  pointcloud::TriangleMesh one;
  one.vertices.positions = {{1.0, 2.0, 3.0}};
  pointcloud::writePly(dir_ / "one.ply", one);
  // 100 copies of one point, and a fan of degenerate triangles on a line.
  pointcloud::TriangleMesh same;
  same.vertices.positions.assign(100, Eigen::Vector3d(0.5, 0.5, 0.5));
  pointcloud::writePly(dir_ / "same.ply", same);
  pointcloud::TriangleMesh line;
  for (int i = 0; i < 50; ++i) line.vertices.positions.push_back({double(i), 0.0, 0.0});
  for (std::uint32_t i = 0; i + 2 < 50; ++i) line.faces.push_back({i, i + 1, i + 2});
  pointcloud::writePly(dir_ / "line.ply", line);
  cli::ViewerOptions options;
  options.pointBudget = 10;
  options.triangleBudget = 10;
  const auto manifest = cli::writeViewer(dir_ / "out",
                                         {{"one", dir_ / "one.ply", {}},
                                          {"same", dir_ / "same.ply", {}},
                                          {"line", dir_ / "line.ply", {}}},
                                         kCamera, options);
  const auto& m = manifest["models"];
  EXPECT_EQ(m[0]["vertices"], 1);
  EXPECT_EQ(m[0]["kind"], "points");
  for (int k = 0; k < 3; ++k) EXPECT_EQ(manifest["origin"][k], one.vertices.positions[0][k]);
  // 100 copies over the budget of 10: one cluster, one point.
  EXPECT_TRUE(m[1]["decimated"].get<bool>());
  EXPECT_EQ(m[1]["vertices"], 1);
  // 48 degenerate triangles over the budget of 10: clustered until at most 10 are left.
  EXPECT_EQ(m[2]["faces_in"], 48);
  EXPECT_LE(m[2]["faces"].get<std::size_t>(), 10u);
  // A non-finite coordinate is refused by the reader, naming the file.
  {
    std::ofstream nan(dir_ / "nan.ply");
    nan << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
           "property float z\nend_header\n0 0 0\nnan 1 2\n";
  }
  try {
    cli::writeViewer(dir_ / "bad", {{"nan", dir_ / "nan.ply", {}}}, kCamera);
    ADD_FAILURE() << "a NaN coordinate was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nan.ply"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "viewer"));
}

TEST_F(WriteViewer, RewritesAnEarlierViewer) {
  cli::writeViewer(dir_ / "out", models(), kCamera);
  const auto manifest =
      cli::writeViewer(dir_ / "out", {{"only", dir_ / "coarse.ply", {}}}, kCamera);
  EXPECT_EQ(manifest["models"][0]["vertices"], coarseVertices_);
  std::size_t scripts = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "out/viewer/models"))
    scripts += e.is_regular_file();
  EXPECT_EQ(scripts, 1u) << "the earlier models are gone";
}

}  // namespace
}  // namespace pf::test
