#include "eval/closest_point.h"

#include "pointcloud/kd_tree.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pf::eval {

namespace {

void checkFinite(const pointcloud::PointCloud& cloud) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.positions[i].allFinite()) {
      throw InputError("closest point: vertex " + std::to_string(i) +
                       " has a non-finite coordinate");
    }
  }
}

}  // namespace

struct ClosestPointIndex::Impl {
  // Faces.
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<pointcloud::Triangle> faces;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // Embree holds vertices relative to it
  // Points.
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3f> pointNormals;
  std::unique_ptr<pointcloud::KdTree<double>> tree;  // over `points`

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

struct QueryState {
  const std::vector<Eigen::Vector3d>* vertices;
  const std::vector<pointcloud::Triangle>* faces;
  Eigen::Vector3d p;
  ClosestHit best;
};

bool pointQueryCallback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<QueryState*>(args->userPtr);
  const auto& f = (*state->faces)[args->primID];
  const auto& v = *state->vertices;
  const Eigen::Vector3d q = closestPointOnTriangle(state->p, v[f[0]], v[f[1]], v[f[2]]);
  const double d = (q - state->p).norm();
  if (d < state->best.distance) {
    state->best.distance = d;
    state->best.point = q;
    state->best.primitive = args->primID;
    // Embree's bounds are single precision: keep the search sphere a little larger than the
    // exact distance so that no closer face is culled by rounding.
    args->query->radius = float(d * (1.0 + 1e-5) + 1e-7);
    return true;
  }
  return false;
}

}  // namespace

ClosestPointIndex::ClosestPointIndex(const pointcloud::TriangleMesh& mesh)
    : impl_(std::make_unique<Impl>()) {
  if (mesh.faces.empty()) throw InputError("closest point: the mesh has no faces");
  checkFinite(mesh.vertices);
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (std::uint32_t index : mesh.faces[f]) {
      if (index >= nv) {
        throw InputError("closest point: face " + std::to_string(f) + " uses vertex " +
                         std::to_string(index) + " of " + std::to_string(nv));
      }
    }
  }
  impl_->vertices = mesh.vertices.positions;
  impl_->faces = mesh.faces;
  const auto box = pointcloud::boundingBox(impl_->vertices);
  impl_->origin = 0.5 * (box.min + box.max);
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw std::runtime_error("closest point: Embree device could not be created");
  impl_->scene = rtcNewScene(impl_->device);
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  for (std::size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3f p = (impl_->vertices[i] - impl_->origin).cast<float>();
    for (int c = 0; c < 3; ++c) vertices[3 * i + c] = p[c];
  }
  auto* indices = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(unsigned), mesh.faces.size()));
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) indices[3 * f + c] = mesh.faces[f][c];
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
}

ClosestPointIndex::ClosestPointIndex(const pointcloud::PointCloud& cloud)
    : impl_(std::make_unique<Impl>()) {
  if (cloud.empty()) throw InputError("closest point: the point cloud is empty");
  checkFinite(cloud);
  impl_->points = cloud.positions;
  if (cloud.hasNormals()) impl_->pointNormals = cloud.normals;
  impl_->tree = std::make_unique<pointcloud::KdTree<double>>(impl_->points, 10);
}

ClosestPointIndex::~ClosestPointIndex() = default;

bool ClosestPointIndex::overFaces() const {
  return impl_->scene != nullptr;
}

ClosestHit ClosestPointIndex::closest(const Eigen::Vector3d& p) const {
  if (!overFaces()) {
    std::uint32_t index = 0;
    double d2 = 0.0;
    impl_->tree->nearest(p, 1, &index, &d2);
    ClosestHit hit;
    hit.distance = std::sqrt(d2);
    hit.point = impl_->points[index];
    hit.primitive = index;
    if (!impl_->pointNormals.empty())
      hit.normal = impl_->pointNormals[index].cast<double>().normalized();
    return hit;
  }
  QueryState state{&impl_->vertices, &impl_->faces, p, {}};
  RTCPointQuery query;
  const Eigen::Vector3f local = (p - impl_->origin).cast<float>();
  query.x = local.x();
  query.y = local.y();
  query.z = local.z();
  query.time = 0.0f;
  query.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->scene, &query, &context, pointQueryCallback, &state);
  if (state.best.primitive >= 0) {
    const auto& f = impl_->faces[state.best.primitive];
    const auto& v = impl_->vertices;
    const Eigen::Vector3d n = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
    if (n.norm() > 0.0) state.best.normal = n.normalized();
  }
  return state.best;
}

double ClosestPointIndex::nearestOther(std::size_t i) const {
  if (overFaces()) throw std::logic_error("nearestOther: the index is over faces");
  if (impl_->points.size() < 2) return std::numeric_limits<double>::infinity();
  std::uint32_t indices[2];
  double d2[2];
  const std::size_t found = impl_->tree->nearest(impl_->points[i], 2, indices, d2);
  // The query point itself is one of the two (or a duplicate at distance 0 is).
  for (std::size_t j = 0; j < found; ++j) {
    if (indices[j] != i) return std::sqrt(d2[j]);
  }
  return std::numeric_limits<double>::infinity();
}

std::vector<ClosestHit> ClosestPointIndex::closestAll(const std::vector<Eigen::Vector3d>& queries,
                                                      int threads, const ProgressCallback& progress,
                                                      const std::string& stage) const {
  std::vector<ClosestHit> hits(queries.size());
  ProgressCounter counter(progress, stage, queries.size());
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t i = range.begin(); i < range.end(); ++i) {
                          hits[i] = closest(queries[i]);
                        }
                        counter.add(range.size());
                      });
  });
  counter.finish();
  return hits;
}

}  // namespace pf::eval
