#include "bench/smoothing/cgal_peer.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/bilateral_smooth_point_set.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/property_map.h>
#include <CGAL/tags.h>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <utility>

namespace pf::bench {

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using Triangle = Kernel::Triangle_3;
using PointVector = std::pair<Point, Vector>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
using Concurrency = CGAL::Parallel_if_available_tag;

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Point toPoint(const Eigen::Vector3d& p) {
  return Point(p.x(), p.y(), p.z());
}

}  // namespace

double cgalJetSmooth(std::vector<Eigen::Vector3d>& points, int k) {
  std::vector<Point> pts;
  pts.reserve(points.size());
  for (const auto& p : points) pts.push_back(toPoint(p));
  const auto start = std::chrono::steady_clock::now();
  CGAL::jet_smooth_point_set<Concurrency>(pts, unsigned(k));
  const double s = seconds(start);
  for (std::size_t i = 0; i < pts.size(); ++i) points[i] = {pts[i].x(), pts[i].y(), pts[i].z()};
  return s;
}

double cgalJetNormals(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector3f>& orientation, int k,
                      std::vector<Eigen::Vector3d>& normals) {
  std::vector<PointVector> pv;
  pv.reserve(points.size());
  for (const auto& p : points) pv.emplace_back(toPoint(p), Vector(0, 0, 0));
  const auto start = std::chrono::steady_clock::now();
  CGAL::jet_estimate_normals<Concurrency>(
      pv, unsigned(k),
      CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PointVector>())
          .normal_map(CGAL::Second_of_pair_property_map<PointVector>()));
  const double s = seconds(start);
  normals.resize(points.size());
  for (std::size_t i = 0; i < pv.size(); ++i) {
    Eigen::Vector3d n(pv[i].second.x(), pv[i].second.y(), pv[i].second.z());
    if (n.dot(orientation[i].cast<double>()) < 0) n = -n;
    normals[i] = n;
  }
  return s;
}

double cgalBilateralSmooth(std::vector<Eigen::Vector3d>& points,
                           std::vector<Eigen::Vector3d>& normals, int k) {
  std::vector<PointVector> pv;
  pv.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    pv.emplace_back(toPoint(points[i]), Vector(normals[i].x(), normals[i].y(), normals[i].z()));
  }
  const auto start = std::chrono::steady_clock::now();
  CGAL::bilateral_smooth_point_set<Concurrency>(
      pv, unsigned(k),
      CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PointVector>())
          .normal_map(CGAL::Second_of_pair_property_map<PointVector>())
          .sharpness_angle(30.0));
  const double s = seconds(start);
  for (std::size_t i = 0; i < pv.size(); ++i) {
    points[i] = {pv[i].first.x(), pv[i].first.y(), pv[i].first.z()};
    normals[i] = {pv[i].second.x(), pv[i].second.y(), pv[i].second.z()};
  }
  return s;
}

struct MeshDistance::Impl {
  std::vector<Triangle> triangles;
  Tree tree;
};

MeshDistance::MeshDistance(const std::vector<Eigen::Vector3d>& vertices,
                           const std::vector<std::array<std::uint32_t, 3>>& faces)
    : impl_(std::make_unique<Impl>()) {
  impl_->triangles.reserve(faces.size());
  for (const auto& f : faces) {
    impl_->triangles.emplace_back(toPoint(vertices[f[0]]), toPoint(vertices[f[1]]),
                                  toPoint(vertices[f[2]]));
  }
  impl_->tree.insert(impl_->triangles.begin(), impl_->triangles.end());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

MeshDistance::~MeshDistance() = default;

std::vector<double> MeshDistance::distances(const std::vector<Eigen::Vector3d>& points) const {
  std::vector<double> d(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        d[i] = std::sqrt(impl_->tree.squared_distance(toPoint(points[i])));
                      }
                    });
  return d;
}

}  // namespace pf::bench
