#include "eval/renderer.h"

#include "eval/closest_point.h"
#include "pointcloud/progress.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace pf::eval {

namespace {

constexpr int kTile = 16;  // 256 rays per stream: coherent enough for Embree's packet traversal
constexpr float kAlbedo = 0.85f;
constexpr float kAmbient = 0.08f;
constexpr float kSpecular = 0.2f;
constexpr float kShininess = 32.0f;

void checkFinite(const pointcloud::PointCloud& cloud, const char* what) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.positions[i].allFinite()) {
      throw InputError(std::string(what) + ": vertex " + std::to_string(i) +
                       " has a non-finite coordinate");
    }
  }
}

// What shading needs to know about each Embree geometry, by geomID.
struct GeometryData {
  bool splats = false;
  std::vector<pointcloud::Triangle> faces;
  std::vector<Eigen::Vector3f> normals;  // per vertex; empty = use Embree's geometric normal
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

  // Traces one tile; `shade` decides whether the buffers are filled or hits only counted.
  template <bool kShade>
  std::size_t traceTile(const Camera& camera, int x0, int y0, RenderedView* out) const {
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

    std::size_t hits = 0;
    n = 0;
    std::vector<Light> lights;
    if constexpr (kShade) lights = defaultLightRig();
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x, ++n) {
        const RTCRayHit& r = rays[n];
        if (r.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        ++hits;
        if constexpr (kShade) {
          const Eigen::Vector3f dir(r.ray.dir_x, r.ray.dir_y, r.ray.dir_z);
          const Eigen::Vector3f view = -dir.normalized();
          Eigen::Vector3f ng(r.hit.Ng_x, r.hit.Ng_y, r.hit.Ng_z);
          const float ngNorm = ng.norm();
          ng = ngNorm > 0.0f ? Eigen::Vector3f(ng / ngNorm) : view;
          Eigen::Vector3f n = ng;
          const GeometryData& g = geometries[r.hit.geomID];
          if (!g.splats && !g.normals.empty()) {
            const auto& f = g.faces[r.hit.primID];
            const Eigen::Vector3f s = (1.0f - r.hit.u - r.hit.v) * g.normals[f[0]] +
                                      r.hit.u * g.normals[f[1]] + r.hit.v * g.normals[f[2]];
            if (s.norm() > 1e-12f) n = s.normalized();
          }
          // Two-sided: whichever way a fan or splat is oriented, it faces the camera.
          if (n.dot(view) < 0.0f) n = -n;
          float intensity = kAmbient;
          for (const Light& light : lights) {
            const Eigen::Vector3f l = (R.cast<float>() * light.direction).normalized();
            const float diffuse = std::max(0.0f, n.dot(l));
            const Eigen::Vector3f reflected = 2.0f * n.dot(l) * n - l;
            const float specular =
                diffuse > 0.0f ? std::pow(std::max(0.0f, reflected.dot(view)), kShininess) : 0.0f;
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
    arena->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range2d<int>(0, (h + kTile - 1) / kTile, 0, (w + kTile - 1) / kTile),
          [&](const tbb::blocked_range2d<int>& range) {
            std::size_t local = 0;
            for (int ty = range.rows().begin(); ty < range.rows().end(); ++ty) {
              for (int tx = range.cols().begin(); tx < range.cols().end(); ++tx) {
                local += traceTile<kShade>(camera, tx * kTile, ty * kTile, out);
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
    data.faces = mesh.faces;
    data.normals = mesh.vertices.normals;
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
  const int w = camera.intrinsics.width;
  const int h = camera.intrinsics.height;
  if (w <= 0 || h <= 0) throw InputError("renderer: image size is not positive");
  RenderedView view;
  view.shaded = cv::Mat::zeros(h, w, CV_8UC1);
  view.depth = cv::Mat::zeros(h, w, CV_32FC1);
  view.normals = cv::Mat::zeros(h, w, CV_32FC3);
  view.mask = cv::Mat::zeros(h, w, CV_8UC1);
  view.incidence = cv::Mat::zeros(h, w, CV_32FC1);
  if (!impl_->geometries.empty()) impl_->trace<true>(camera, &view);
  return view;
}

std::size_t Renderer::castPrimaryRays(const Camera& camera) const {
  if (impl_->geometries.empty()) return 0;
  return impl_->trace<false>(camera, nullptr);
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
