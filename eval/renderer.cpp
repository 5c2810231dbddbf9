#include "eval/renderer.h"

#include "eval/closest_point.h"
#include "pointcloud/progress.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace pf::eval {

namespace {

constexpr int kTile = 16;  // 256 rays per stream: coherent enough for Embree's packet traversal
constexpr float kAlbedo = 0.85f;
constexpr float kAmbient = 0.08f;
constexpr float kSpecular = 0.2f;
// Phong exponent 32, taken as five squarings instead of std::pow per light and pixel.
constexpr int kShininessSquarings = 5;

float phongPower(float x) {
  for (int i = 0; i < kShininessSquarings; ++i) x *= x;
  return x;
}

void checkFinite(const pointcloud::PointCloud& cloud, const char* what) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.positions[i].allFinite()) {
      throw InputError(std::string(what) + ": vertex " + std::to_string(i) +
                       " has a non-finite coordinate");
    }
  }
}

// A unit vector in 4 bytes: octahedral mapping, two snorm16 coordinates (Cigolle et al. 2014,
// "A survey of efficient representations for independent unit vectors"); the decoded
// direction is within about 1e-4 rad of the original.
struct OctNormal {
  std::int16_t u = 0, v = 0;
};

OctNormal encodeOct(Eigen::Vector3f n) {
  const float l1 = std::abs(n.x()) + std::abs(n.y()) + std::abs(n.z());
  if (!(l1 > 0.0f) || !std::isfinite(l1)) return {};  // decodes to +z
  n /= l1;
  float u = n.x(), v = n.y();
  if (n.z() < 0.0f) {
    u = (1.0f - std::abs(n.y())) * (n.x() >= 0.0f ? 1.0f : -1.0f);
    v = (1.0f - std::abs(n.x())) * (n.y() >= 0.0f ? 1.0f : -1.0f);
  }
  auto snorm = [](float x) {
    return std::int16_t(std::lround(std::clamp(x, -1.0f, 1.0f) * 32767.0f));
  };
  return {snorm(u), snorm(v)};
}

Eigen::Vector3f decodeOct(OctNormal e) {
  const float u = e.u * (1.0f / 32767.0f), v = e.v * (1.0f / 32767.0f);
  Eigen::Vector3f n(u, v, 1.0f - std::abs(u) - std::abs(v));
  const float t = std::max(-n.z(), 0.0f);
  n.x() += n.x() >= 0.0f ? -t : t;
  n.y() += n.y() >= 0.0f ? -t : t;
  return n.normalized();
}

// What shading needs to know about each Embree geometry, by geomID.
struct GeometryData {
  bool splats = false;
  // The vertex normals of each face's three corners, stored with the face (empty = use
  // Embree's geometric normal): one 12-byte read per hit, prefetched for the whole tile,
  // instead of the face's indices and then three scattered vertex normals. The cache misses
  // of that read were most of the shading cost (perf, bench_eval_render on 10^6-point fans).
  std::vector<std::array<OctNormal, 3>> cornerNormals;
};

}  // namespace

struct Renderer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::unique_ptr<tbb::task_arena> arena;
  std::vector<GeometryData> geometries;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  bool haveOrigin = false;
  pointcloud::BoundingBox box;

  void setOrigin(const pointcloud::PointCloud& cloud) {
    const auto b = pointcloud::boundingBox(cloud.positions);
    if (!haveOrigin) {
      origin = 0.5 * (b.min + b.max);
      haveOrigin = true;
    }
    if (box.empty()) {
      box = b;
    } else {
      box.min = box.min.cwiseMin(b.min);
      box.max = box.max.cwiseMax(b.max);
    }
  }

  void attach(RTCGeometry geometry, GeometryData data) {
    rtcCommitGeometry(geometry);
    const unsigned id = rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    if (geometries.size() <= id) geometries.resize(id + 1);
    geometries[id] = std::move(data);
    arena->execute([&] { rtcCommitScene(scene); });
  }

  // The light rig turned into the world frame of one camera.
  struct WorldLight {
    Eigen::Vector3f direction;
    float intensity;
  };

  // Traces one tile; `kShade` decides whether the buffers are filled (every pixel of the tile,
  // misses with zeros, so the buffers need no clearing beforehand) or hits only counted.
  template <bool kShade>
  std::size_t traceTile(const Camera& camera, const std::vector<WorldLight>& lights, int x0, int y0,
                        RenderedView* out) const {
    const int w = camera.intrinsics.width;
    const int h = camera.intrinsics.height;
    const int x1 = std::min(x0 + kTile, w);
    const int y1 = std::min(y0 + kTile, h);
    alignas(64) RTCRayHit rays[kTile * kTile];
    const Eigen::Vector3f org = (camera.position - origin).cast<float>();
    const Eigen::Matrix3d& R = camera.rotation;
    const auto& k = camera.intrinsics;
    int n = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x, ++n) {
        // Camera-frame direction with z = -1, so tfar is the z-depth.
        const Eigen::Vector3d local((x - k.cx) / k.fx, -(y - k.cy) / k.fy, -1.0);
        const Eigen::Vector3f d = (R * local).cast<float>();
        RTCRayHit& r = rays[n];
        r.ray.org_x = org.x();
        r.ray.org_y = org.y();
        r.ray.org_z = org.z();
        r.ray.dir_x = d.x();
        r.ray.dir_y = d.y();
        r.ray.dir_z = d.z();
        r.ray.tnear = 0.0f;
        r.ray.tfar = std::numeric_limits<float>::infinity();
        r.ray.time = 0.0f;
        r.ray.mask = 0xFFFFFFFFu;
        r.ray.id = unsigned(n);
        r.ray.flags = 0;
        r.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        r.hit.primID = RTC_INVALID_GEOMETRY_ID;
        r.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      }
    }
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect1M(scene, &context, rays, unsigned(n), sizeof(RTCRayHit));

    if constexpr (kShade) {
      // Every hit's shading data requested before any is used: the misses of a tile overlap
      // instead of stalling the shading loop one after another.
      for (int i = 0; i < n; ++i) {
        const RTCHit& hit = rays[i].hit;
        if (hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        const GeometryData& g = geometries[hit.geomID];
        if (!g.cornerNormals.empty()) __builtin_prefetch(&g.cornerNormals[hit.primID]);
      }
    }
    std::size_t hits = 0;
    n = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x, ++n) {
        const RTCRayHit& r = rays[n];
        if (r.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
          if constexpr (kShade) {
            out->shaded.at<std::uint8_t>(y, x) = 0;
            out->depth.at<float>(y, x) = 0.0f;
            out->normals.at<cv::Vec3f>(y, x) = cv::Vec3f(0.0f, 0.0f, 0.0f);
            out->mask.at<std::uint8_t>(y, x) = 0;
            out->incidence.at<float>(y, x) = 0.0f;
          }
          continue;
        }
        ++hits;
        if constexpr (kShade) {
          const Eigen::Vector3f dir(r.ray.dir_x, r.ray.dir_y, r.ray.dir_z);
          const Eigen::Vector3f view = -dir.normalized();
          Eigen::Vector3f ng(r.hit.Ng_x, r.hit.Ng_y, r.hit.Ng_z);
          const float ngNorm = ng.norm();
          ng = ngNorm > 0.0f ? Eigen::Vector3f(ng / ngNorm) : view;
          Eigen::Vector3f n = ng;
          const GeometryData& g = geometries[r.hit.geomID];
          if (!g.splats && !g.cornerNormals.empty()) {
            const auto& c = g.cornerNormals[r.hit.primID];
            const Eigen::Vector3f s = (1.0f - r.hit.u - r.hit.v) * decodeOct(c[0]) +
                                      r.hit.u * decodeOct(c[1]) + r.hit.v * decodeOct(c[2]);
            if (s.norm() > 1e-12f) n = s.normalized();
          }
          // Two-sided: whichever way a fan or splat is oriented, it faces the camera.
          if (n.dot(view) < 0.0f) n = -n;
          float intensity = kAmbient;
          for (const WorldLight& light : lights) {
            const Eigen::Vector3f& l = light.direction;
            const float diffuse = std::max(0.0f, n.dot(l));
            const Eigen::Vector3f reflected = 2.0f * n.dot(l) * n - l;
            const float specular =
                diffuse > 0.0f ? phongPower(std::max(0.0f, reflected.dot(view))) : 0.0f;
            intensity += light.intensity * (kAlbedo * diffuse + kSpecular * specular);
          }
          out->shaded.at<std::uint8_t>(y, x) =
              std::uint8_t(std::clamp(intensity * 255.0f + 0.5f, 0.0f, 255.0f));
          out->depth.at<float>(y, x) = r.ray.tfar;
          out->normals.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
          out->mask.at<std::uint8_t>(y, x) = 255;
          out->incidence.at<float>(y, x) = std::abs(ng.dot(view));
        }
      }
    }
    return hits;
  }

  template <bool kShade>
  std::size_t trace(const Camera& camera, RenderedView* out) const {
    const int w = camera.intrinsics.width;
    const int h = camera.intrinsics.height;
    std::atomic<std::size_t> hits{0};
    std::vector<WorldLight> lights;
    if constexpr (kShade) {
      for (const Light& light : defaultLightRig()) {
        lights.push_back(
            {(camera.rotation.cast<float>() * light.direction).normalized(), light.intensity});
      }
    }
    arena->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range2d<int>(0, (h + kTile - 1) / kTile, 0, (w + kTile - 1) / kTile),
          [&](const tbb::blocked_range2d<int>& range) {
            std::size_t local = 0;
            for (int ty = range.rows().begin(); ty < range.rows().end(); ++ty) {
              for (int tx = range.cols().begin(); tx < range.cols().end(); ++tx) {
                local += traceTile<kShade>(camera, lights, tx * kTile, ty * kTile, out);
              }
            }
            hits += local;
          });
    });
    return hits.load();
  }
};

Renderer::Renderer(const RendererOptions& options) : impl_(std::make_unique<Impl>()) {
  const std::string config =
      options.threads > 0 ? "threads=" + std::to_string(options.threads) : std::string();
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) throw std::runtime_error("renderer: Embree device could not be created");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  impl_->arena = options.threads > 0 ? std::make_unique<tbb::task_arena>(options.threads)
                                     : std::make_unique<tbb::task_arena>();
}

Renderer::~Renderer() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

void Renderer::addMesh(const pointcloud::TriangleMesh& mesh) {
  if (mesh.faces.empty()) throw InputError("renderer: the mesh has no faces");
  checkFinite(mesh.vertices, "renderer");
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (std::uint32_t index : mesh.faces[f]) {
      if (index >= nv) {
        throw InputError("renderer: face " + std::to_string(f) + " uses vertex " +
                         std::to_string(index) + " of " + std::to_string(nv));
      }
    }
  }
  impl_->setOrigin(mesh.vertices);
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  for (std::size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3f p = (mesh.vertices.positions[i] - impl_->origin).cast<float>();
    vertices[3 * i] = p.x();
    vertices[3 * i + 1] = p.y();
    vertices[3 * i + 2] = p.z();
  }
  auto* indices = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(unsigned), mesh.faces.size()));
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) indices[3 * f + c] = mesh.faces[f][c];
  }
  GeometryData data;
  if (mesh.vertices.hasNormals()) {
    std::vector<OctNormal> encoded(nv);
    std::vector<bool> usable(nv);
    for (std::size_t i = 0; i < nv; ++i) {
      const Eigen::Vector3f& n = mesh.vertices.normals[i];
      usable[i] = n.allFinite() && n.squaredNorm() > 0.0f;
      encoded[i] = encodeOct(n);
    }
    data.cornerNormals.resize(mesh.faces.size());
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const auto& face = mesh.faces[f];
      for (int c = 0; c < 3; ++c) {
        if (usable[face[c]]) {
          data.cornerNormals[f][c] = encoded[face[c]];
          continue;
        }
        // A corner without a usable normal takes the face's own.
        const auto& p = mesh.vertices.positions;
        data.cornerNormals[f][c] = encodeOct(
            (p[face[1]] - p[face[0]]).cross(p[face[2]] - p[face[0]]).normalized().cast<float>());
      }
    }
  }
  impl_->attach(geometry, std::move(data));
}

double Renderer::addSplats(const pointcloud::PointCloud& cloud, const SplatOptions& options) {
  if (cloud.empty()) throw InputError("renderer: the point cloud is empty");
  checkFinite(cloud, "renderer");
  double radius = options.radius;
  if (!(radius > 0.0)) {
    radius = options.spacingFactor * estimateSpacing(cloud);
    // Coincident points only: any small disc shows them.
    if (!(radius > 0.0))
      radius = 1e-3 * std::max(1e-9, pointcloud::boundingBox(cloud.positions).diagonal().norm());
  }
  impl_->setOrigin(cloud);
  const bool oriented = cloud.hasNormals() && !options.ignoreNormals;
  RTCGeometry geometry =
      rtcNewGeometry(impl_->device, oriented ? RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT
                                             : RTC_GEOMETRY_TYPE_DISC_POINT);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), cloud.size()));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = (cloud.positions[i] - impl_->origin).cast<float>();
    vertices[4 * i] = p.x();
    vertices[4 * i + 1] = p.y();
    vertices[4 * i + 2] = p.z();
    vertices[4 * i + 3] = float(radius);
  }
  if (oriented) {
    auto* normals = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_NORMAL, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), cloud.size()));
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      Eigen::Vector3f n = cloud.normals[i];
      // A zero normal would make a degenerate disc: face the default axis instead.
      if (!(n.norm() > 0.0f) || !n.allFinite()) n = Eigen::Vector3f::UnitZ();
      n.normalize();
      normals[3 * i] = n.x();
      normals[3 * i + 1] = n.y();
      normals[3 * i + 2] = n.z();
    }
  }
  GeometryData data;
  data.splats = true;
  impl_->attach(geometry, std::move(data));
  return radius;
}

pointcloud::BoundingBox Renderer::bounds() const {
  return impl_->box;
}

RenderedView Renderer::render(const Camera& camera) const {
  RenderedView view;
  render(camera, view);
  return view;
}

void Renderer::render(const Camera& camera, RenderedView& view) const {
  const int w = camera.intrinsics.width;
  const int h = camera.intrinsics.height;
  if (w <= 0 || h <= 0) throw InputError("renderer: image size is not positive");
  // create() keeps buffers of the right size and type: a caller rendering many views into one
  // RenderedView saves the allocation and the page faults of 22 bytes per pixel.
  view.shaded.create(h, w, CV_8UC1);
  view.depth.create(h, w, CV_32FC1);
  view.normals.create(h, w, CV_32FC3);
  view.mask.create(h, w, CV_8UC1);
  view.incidence.create(h, w, CV_32FC1);
  if (impl_->geometries.empty()) {
    view.shaded.setTo(0);
    view.depth.setTo(0);
    view.normals.setTo(cv::Scalar::all(0));
    view.mask.setTo(0);
    view.incidence.setTo(0);
    return;
  }
  // Not cleared beforehand: the tiles write every pixel, hit or not, in parallel.
  impl_->trace<true>(camera, &view);
}

std::size_t Renderer::castPrimaryRays(const Camera& camera) const {
  if (impl_->geometries.empty()) return 0;
  return impl_->trace<false>(camera, nullptr);
}

std::vector<Eigen::Vector3f> vertexNormalsFromFaces(const pointcloud::TriangleMesh& mesh) {
  const auto& p = mesh.vertices.positions;
  std::vector<Eigen::Vector3d> sum(p.size(), Eigen::Vector3d::Zero());
  for (const auto& f : mesh.faces) {
    if (f[0] >= p.size() || f[1] >= p.size() || f[2] >= p.size()) continue;
    // The unnormalised cross product: twice the area times the unit normal.
    const Eigen::Vector3d n = (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
    for (std::uint32_t v : f) sum[v] += n;
  }
  std::vector<Eigen::Vector3f> normals(p.size(), Eigen::Vector3f::Zero());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double length = sum[i].norm();
    if (length > 0.0 && std::isfinite(length)) normals[i] = (sum[i] / length).cast<float>();
  }
  return normals;
}

std::string addForEvaluation(Renderer& renderer, const pointcloud::TriangleMesh& mesh,
                             bool flatShading) {
  if (mesh.faces.empty()) {
    renderer.addSplats(mesh.vertices);
    return "splats";
  }
  if (mesh.vertices.hasNormals()) {
    renderer.addMesh(mesh);
    return "vertex normals";
  }
  if (flatShading) {
    renderer.addMesh(mesh);
    return "face normals";
  }
  pointcloud::TriangleMesh shaded;
  shaded.vertices.positions = mesh.vertices.positions;
  shaded.vertices.normals = vertexNormalsFromFaces(mesh);
  shaded.faces = mesh.faces;
  renderer.addMesh(shaded);
  return "vertex normals from faces";
}

double estimateSpacing(const pointcloud::PointCloud& cloud, std::size_t sampleCount) {
  if (cloud.size() < 2) return 0.0;
  ClosestPointIndex index(cloud);
  const std::size_t stride =
      std::max<std::size_t>(1, cloud.size() / std::max<std::size_t>(1, sampleCount));
  std::vector<double> distances;
  for (std::size_t i = 0; i < cloud.size(); i += stride) {
    const double d = index.nearestOther(i);
    if (d > 0.0 && std::isfinite(d)) distances.push_back(d);
  }
  if (distances.empty()) return 0.0;
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  return distances[distances.size() / 2];
}

}  // namespace pf::eval
