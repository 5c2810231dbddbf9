// Section 3 of Linsen (2001): a point's neighbours sorted by angle around it (local_ring.h).

#include "pointcloud/local_ring.h"

#include "pointcloud/angle.h"
#include "pointcloud/information.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <utility>

namespace pf::pointcloud {

LocalRing sortRing(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                   const std::vector<std::uint32_t>& nearest, double maxAngle,
                   std::size_t ringMembers) {
  LocalRing ring;
  sortRingInto(positions, centre, nearest, maxAngle, ringMembers, ring);
  return ring;
}

void sortRingInto(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                  const std::vector<std::uint32_t>& nearest, double maxAngle,
                  std::size_t ringMembers, LocalRing& ring) {
  ring.ids.clear();
  ring.normal = Eigen::Vector3d::UnitZ();
  ring.closed = true;
  const Eigen::Vector3d& p = positions[centre];
  thread_local std::vector<Eigen::Vector3d> pts;
  pts.clear();
  for (std::uint32_t q : nearest) pts.push_back(positions[q]);
  ring.normal = leastSquaresNormal(p, pts);
  const std::size_t m = std::min(ringMembers, nearest.size());
  pts.resize(m);
  if (m == 0) return;
  const Eigen::Vector3d& n = ring.normal;
  // In-plane axes from the nearest neighbour whose projection is not negligible.
  Eigen::Vector3d e1 = Eigen::Vector3d::Zero();
  double scale2 = 0;
  for (const auto& q : pts) scale2 = std::max(scale2, (q - p).squaredNorm());
  constexpr double kNegligible = 1e-24;
  for (const auto& q : pts) {
    const Eigen::Vector3d d = q - p;
    const Eigen::Vector3d t = d - d.dot(n) * n;
    if (t.squaredNorm() > kNegligible * scale2 && t.squaredNorm() > 0) {
      e1 = t.normalized();
      break;
    }
  }
  if (e1.squaredNorm() == 0) e1 = n.unitOrthogonal();
  const Eigen::Vector3d e2 = n.cross(e1);
  thread_local std::vector<std::pair<double, std::uint32_t>> byAngle;
  byAngle.clear();
  for (std::size_t j = 0; j < m; ++j) {
    const Eigen::Vector3d d = pts[j] - p;
    double a = polarAngle(d.dot(e2), d.dot(e1));
    if (a < 0) a += 2 * M_PI;
    byAngle.emplace_back(a, std::uint32_t(j));  // j: nearness rank breaks angle ties
  }
  std::sort(byAngle.begin(), byAngle.end());
  // The largest gap, the closing one (last to first, across 2 pi) included.
  std::size_t gapAfter = m - 1;
  double largest = 2 * M_PI - byAngle[m - 1].first + byAngle[0].first;
  for (std::size_t j = 0; j + 1 < m; ++j) {
    const double gap = byAngle[j + 1].first - byAngle[j].first;
    if (gap > largest) {
      largest = gap;
      gapAfter = j;
    }
  }
  ring.closed = m >= 3 && largest <= maxAngle;
  const std::size_t start = ring.closed ? 0 : (gapAfter + 1) % m;
  ring.ids.reserve(m);
  for (std::size_t j = 0; j < m; ++j) ring.ids.push_back(nearest[byAngle[(start + j) % m].second]);
}

}  // namespace pf::pointcloud
