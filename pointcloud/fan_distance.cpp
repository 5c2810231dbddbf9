// The reduction error of Linsen (2001), Figure 7 (fan_distance.h; why it is in the core is
// said there).

#include "pointcloud/fan_distance.h"

#include "pointcloud/local_ring.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/parallel.h"
#include "pointcloud/triangle_distance.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace pf::pointcloud {

FanDistance distanceToFans(const std::vector<Eigen::Vector3d>& points, const PointCloud& cloud,
                           int k, int searchPoints, int threads) {
  FanDistance out;
  if (points.empty() || cloud.empty()) return out;
  const auto& pos = cloud.positions;
  MutableKnn knn(pos);
  const std::size_t ringK = std::min<std::size_t>(std::size_t(std::max(k, 1)), pos.size() - 1);
  std::vector<LocalRing> rings(pos.size());
  parallelFor(pos.size(), threads, [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> scratch;
    knn.nearest(pos[i], ringK, std::uint32_t(i), scratch);
    rings[i] = sortRing(pos, std::uint32_t(i), scratch);
  });
  std::vector<double> dist(points.size());
  const std::size_t search =
      std::min<std::size_t>(std::size_t(std::max(searchPoints, 1)), pos.size());
  parallelFor(points.size(), threads, [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> near;
    const Eigen::Vector3d& x = points[i];
    knn.nearest(x, search, std::numeric_limits<std::uint32_t>::max(), near);
    double best = (x - pos[near[0]]).norm();
    for (std::uint32_t c : near) {
      const LocalRing& r = rings[c];
      const std::size_t m = r.ids.size();
      if (m < 2) continue;
      const std::size_t tris = r.closed ? m : m - 1;
      for (std::size_t j = 0; j < tris; ++j)
        best = std::min(best,
                        pointTriangleDistance(x, pos[c], pos[r.ids[j]], pos[r.ids[(j + 1) % m]]));
    }
    dist[i] = best;
  });
  double sum = 0;
  for (double d : dist) {
    sum += d;
    out.max = std::max(out.max, d);
  }
  out.mean = sum / double(dist.size());
  const std::size_t at =
      std::min(dist.size() - 1, std::size_t(std::ceil(0.95 * double(dist.size()))) - 1);
  std::nth_element(dist.begin(), dist.begin() + std::ptrdiff_t(at), dist.end());
  out.p95 = dist[at];
  return out;
}

}  // namespace pf::pointcloud
