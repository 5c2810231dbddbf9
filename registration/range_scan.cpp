#include "registration/range_scan.h"

#include "pointcloud/conf.h"
#include "pointcloud/io.h"
#include "registration/nearest.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace pf::registration {

using pointcloud::PointCloud;

namespace {

int arenaThreads(int threads) {
  return threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
}

Eigen::Vector3f orientTowards(Eigen::Vector3d n, const Eigen::Vector3d& p,
                              const Eigen::Vector3d& viewpoint) {
  if (n.dot(viewpoint - p) < 0) n = -n;
  return n.cast<float>();
}

// PCA normal of the k nearest points: the direction of least spread of the neighbourhood,
// centred on its mean so that large coordinates lose nothing.
bool pcaNormal(const std::vector<Eigen::Vector3d>& pts, const NearestNeighbours& tree,
               std::size_t i, int k, Eigen::Vector3d& normal) {
  std::vector<int> idx;
  std::vector<float> d2;
  tree.knn(pts[i], k, idx, d2);
  if (idx.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int j : idx) mean += pts[std::size_t(j)] - pts[i];
  mean /= double(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int j : idx) {
    const Eigen::Vector3d d = pts[std::size_t(j)] - pts[i] - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  // Collinear or coincident neighbours have no plane: the two smallest spreads tie.
  if (!(eig.eigenvalues()[1] > 1e-12 * std::max(1.0, eig.eigenvalues()[2]))) return false;
  normal = eig.eigenvectors().col(0);
  return true;
}

const pointcloud::RangeGrid* validGrid(const PointCloud& cloud) {
  return cloud.rangeGrid && cloud.rangeGrid->rows > 0 && cloud.rangeGrid->cols > 0 &&
                 std::size_t(cloud.rangeGrid->rows * cloud.rangeGrid->cols) ==
                     cloud.rangeGrid->pixelToPoint.size()
             ? &*cloud.rangeGrid
             : nullptr;
}

// The point at a pixel, -1 for an empty pixel or one off the image.
struct GridAccess {
  const pointcloud::RangeGrid* grid;
  std::size_t points;
  std::int64_t operator()(std::int64_t r, std::int64_t c) const {
    if (r < 0 || c < 0 || r >= grid->rows || c >= grid->cols) return -1;
    const std::int64_t v = grid->pixelToPoint[std::size_t(r * grid->cols + c)];
    return v >= 0 && std::size_t(v) < points ? v : -1;
  }
};

// The median of the right and up grid edges (every other row) times `factor`: longer edges
// are depth jumps. 0 when the grid has no edge.
double maxGridEdge(const PointCloud& cloud, const pointcloud::RangeGrid& grid, double factor) {
  const GridAccess at{&grid, cloud.size()};
  const auto& pts = cloud.positions;
  std::vector<double> edges;
  for (std::int64_t r = 0; r < grid.rows; r += 2)
    for (std::int64_t c = 0; c < grid.cols; ++c) {
      const std::int64_t a = at(r, c);
      if (a < 0) continue;
      if (const std::int64_t b = at(r, c + 1); b >= 0)
        edges.push_back((pts[std::size_t(a)] - pts[std::size_t(b)]).norm());
      if (const std::int64_t b = at(r + 1, c); b >= 0)
        edges.push_back((pts[std::size_t(a)] - pts[std::size_t(b)]).norm());
    }
  if (edges.empty()) return 0.0;
  auto mid = edges.begin() + std::ptrdiff_t(edges.size() / 2);
  std::nth_element(edges.begin(), mid, edges.end());
  return factor * *mid;
}

}  // namespace

std::vector<std::uint8_t> scanBoundary(const PointCloud& cloud, const ScanNormalOptions& options) {
  const pointcloud::RangeGrid* grid = validGrid(cloud);
  if (!grid || cloud.empty()) return {};
  const std::size_t n = cloud.size();
  const GridAccess at{grid, n};
  const double maxEdge = maxGridEdge(cloud, *grid, options.maxEdgeFactor);
  const auto& pts = cloud.positions;
  // Points the grid does not reach are not known to be inside: they count as border.
  std::vector<std::uint8_t> border(n, 1);
  static const int kDr[4] = {0, 1, 0, -1};
  static const int kDc[4] = {1, 0, -1, 0};
  for (std::int64_t r = 0; r < grid->rows; ++r)
    for (std::int64_t c = 0; c < grid->cols; ++c) {
      const std::int64_t i = at(r, c);
      if (i < 0) continue;
      bool inside = true;
      for (int k = 0; k < 4 && inside; ++k) {
        const std::int64_t j = at(r + kDr[k], c + kDc[k]);
        inside = j >= 0 && (pts[std::size_t(j)] - pts[std::size_t(i)]).norm() <= maxEdge;
      }
      border[std::size_t(i)] = inside ? 0 : 1;
    }
  return border;
}

Eigen::Vector3d scannerPosition(const RangeScan& scan) {
  return scan.pose.topRightCorner<3, 1>();
}

void transformCloud(PointCloud& cloud, const Eigen::Matrix4d& transform) {
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = transform.topRightCorner<3, 1>();
  for (auto& p : cloud.positions) p = r * p + t;
  const Eigen::Matrix3f rf = r.cast<float>();
  for (auto& n : cloud.normals) n = rf * n;
}

std::vector<Eigen::Vector3f> scanNormals(const PointCloud& cloud, const Eigen::Vector3d& viewpoint,
                                         const ScanNormalOptions& options) {
  const std::size_t n = cloud.size();
  std::vector<Eigen::Vector3f> normals(n, Eigen::Vector3f::Zero());
  if (n == 0) return normals;
  const auto& pts = cloud.positions;
  std::vector<std::uint8_t> done(n, 0);
  tbb::task_arena arena(arenaThreads(options.threads));

  const pointcloud::RangeGrid* grid = validGrid(cloud);
  if (grid) {
    const std::int64_t rows = grid->rows, cols = grid->cols;
    const GridAccess at{grid, n};
    const double maxEdge = maxGridEdge(cloud, *grid, options.maxEdgeFactor);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, rows), [&](const auto& range) {
        static const int kDr[4] = {0, 1, 0, -1};
        static const int kDc[4] = {1, 0, -1, 0};
        for (std::int64_t r = range.begin(); r < range.end(); ++r)
          for (std::int64_t c = 0; c < cols; ++c) {
            const std::int64_t i = at(r, c);
            if (i < 0) continue;
            const Eigen::Vector3d& p = pts[std::size_t(i)];
            Eigen::Vector3d e[4] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                    Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
            bool ok[4];
            for (int k = 0; k < 4; ++k) {
              const std::int64_t j = at(r + kDr[k], c + kDc[k]);
              ok[k] = j >= 0;
              if (ok[k]) {
                e[k] = pts[std::size_t(j)] - p;
                const double len = e[k].norm();
                ok[k] = len > 0.0 && len <= maxEdge;
              }
            }
            Eigen::Vector3d sum = Eigen::Vector3d::Zero();
            for (int k = 0; k < 4; ++k)
              if (ok[k] && ok[(k + 1) % 4]) sum += e[k].cross(e[(k + 1) % 4]);
            const double len = sum.norm();
            if (len > 0.0) {
              normals[std::size_t(i)] = orientTowards(sum / len, p, viewpoint);
              done[std::size_t(i)] = 1;
            }
          }
      });
    });
  }

  std::vector<std::size_t> rest;
  for (std::size_t i = 0; i < n; ++i)
    if (!done[i]) rest.push_back(i);
  if (rest.empty()) return normals;
  const NearestNeighbours tree(pts);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rest.size()), [&](const auto& range) {
      for (std::size_t j = range.begin(); j < range.end(); ++j) {
        const std::size_t i = rest[j];
        Eigen::Vector3d nrm;
        if (!pcaNormal(pts, tree, i, std::max(3, options.pcaNeighbours), nrm))
          nrm = Eigen::Vector3d::UnitZ();
        normals[i] = orientTowards(nrm, pts[i], viewpoint);
      }
    });
  });
  return normals;
}

RangeScan loadScan(const std::filesystem::path& path, const Eigen::Matrix4d& pose,
                   const ScanNormalOptions& options) {
  RangeScan scan;
  scan.file = path;
  scan.pose = pose;
  scan.cloud = pointcloud::readPointCloud(path);
  if (scan.cloud.empty()) throw InputError(path.string() + ": the scan has no points");
  if (!scan.cloud.hasNormals()) scan.cloud.normals = scanNormals(scan.cloud, {}, options);
  return scan;
}

std::vector<RangeScan> loadConfScans(const std::filesystem::path& confPath,
                                     const ScanNormalOptions& options) {
  const pointcloud::Conf conf = pointcloud::readConf(confPath);
  std::vector<RangeScan> scans;
  scans.reserve(conf.scans.size());
  for (const pointcloud::ConfScan& c : conf.scans)
    scans.push_back(loadScan(c.file, c.pose, options));
  return scans;
}

}  // namespace pf::registration
