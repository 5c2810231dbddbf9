#include "registration/merge.h"

#include "pointcloud/knn.h"
#include "pointcloud/reduction.h"
#include "registration/nearest.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace pf::registration {

using pointcloud::PointCloud;

namespace {

int arenaThreads(int threads) {
  return threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Points bucketed in cubic cells, sorted by cell, for exact fixed-radius queries (radius at
// most the cell size: the 27 cells around the query's cell hold every candidate).
class CellGrid {
 public:
  CellGrid(const std::vector<Eigen::Vector3d>& pts, double cell) : pts_(pts), cell_(cell) {
    if (pts.empty()) return;
    origin_ = pointcloud::boundingBox(pts).min;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) keyed[i] = {key(cellOf(pts[i])), std::uint32_t(i)};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(pts.size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      auto& r = ranges_[keyed[i].first];
      if (r.second == 0) r.first = std::uint32_t(i);
      r.second = std::uint32_t(i + 1);
    }
  }

  template <typename F>
  void forNear(const Eigen::Vector3d& q, F&& f) const {
    const Eigen::Array3i c = cellOf(q);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = ranges_.find(key(c + Eigen::Array3i(dx, dy, dz)));
          if (it == ranges_.end()) continue;
          for (std::uint32_t k = it->second.first; k < it->second.second; ++k)
            if (!f(order_[k])) return;
        }
  }

  Eigen::Array3i cellOf(const Eigen::Vector3d& p) const {
    return ((p - origin_) / cell_).array().floor().cast<int>();
  }

  static std::uint64_t key(const Eigen::Array3i& c) {
    constexpr std::int64_t kBias = std::int64_t(1) << 20;
    auto part = [](int v) { return std::uint64_t((std::int64_t(v) + kBias) & 0x1FFFFF); };
    return (part(c.x()) << 42) | (part(c.y()) << 21) | part(c.z());
  }

 private:
  const std::vector<Eigen::Vector3d>& pts_;
  double cell_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<std::uint32_t> order_;
  std::unordered_map<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>> ranges_;
};

// The overlap points and the points close enough to be in their neighbourhoods (within
// `reach`): the sub-cloud the masked smoothing and reduction need to see.
std::vector<bool> bandAround(const PointCloud& cloud, const std::vector<bool>& overlap,
                             double reach) {
  std::vector<bool> band(cloud.size(), false);
  std::vector<Eigen::Vector3d> seeds;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (overlap[i]) seeds.push_back(cloud.positions[i]);
  if (seeds.empty()) return band;
  const CellGrid grid(seeds, reach);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (overlap[i]) {
      band[i] = true;
      continue;
    }
    const Eigen::Vector3d& p = cloud.positions[i];
    grid.forNear(p, [&](std::uint32_t j) {
      if ((seeds[j] - p).squaredNorm() <= reach * reach) {
        band[i] = true;
        return false;
      }
      return true;
    });
  }
  return band;
}

std::vector<std::size_t> indicesOf(const std::vector<bool>& mask) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) out.push_back(i);
  return out;
}

// Median, over the points i with which[i] && present[i], of the distance to the nearest other
// present point (sameScan: the nearest present point of the same scan). 0 when there is none.
double medianNearest(const PointCloud& cloud, const std::vector<bool>& which,
                     const std::vector<bool>& present, bool sameScan, int threads) {
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> groups;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (present[i])
      groups[sameScan && cloud.hasScanIds() ? cloud.scanIds[i] : 0].push_back(std::uint32_t(i));
  std::vector<double> distances;
  tbb::task_arena arena(arenaThreads(threads));
  for (const auto& [id, members] : groups) {
    (void)id;
    if (members.size() < 2) continue;
    std::vector<Eigen::Vector3d> pts(members.size());
    std::vector<std::uint32_t> queries;
    for (std::size_t k = 0; k < members.size(); ++k) {
      pts[k] = cloud.positions[members[k]];
      if (which[members[k]]) queries.push_back(std::uint32_t(k));
    }
    const pointcloud::KnnIndex index(pts, threads);
    std::vector<double> d(queries.size());
    arena.execute([&] {
      tbb::parallel_for(std::size_t(0), queries.size(), [&](std::size_t q) {
        thread_local std::vector<pointcloud::Neighbour> nn;
        thread_local pointcloud::KnnScratch scratch;
        index.nearestOfPoint(queries[q], 1, nn, scratch);
        d[q] = std::sqrt(nn[0].squaredDistance);
      });
    });
    distances.insert(distances.end(), d.begin(), d.end());
  }
  if (distances.empty()) return 0.0;
  const auto mid = distances.begin() + std::ptrdiff_t(distances.size() / 2);
  std::nth_element(distances.begin(), mid, distances.end());
  return *mid;
}

// OverlapReduction::Information on the band sub-cloud `sub` (overlap: its overlap points):
// reductions in grades of redundancy radius, each continuing from the last one's points,
// until the overlap spacing reaches `target`; then the shortest prefix of their joint
// deletion order that reaches it (a reduction stopped after m deletions deletes exactly the
// first m of a longer run: the loop is the same until it stops). Returns the keep mask of
// `sub`.
std::vector<bool> reduceByInformation(const PointCloud& sub, const std::vector<bool>& overlap,
                                      double target, const MergeOptions& options) {
  std::vector<bool> present(sub.size(), true);
  std::vector<std::uint32_t> order;  // sub indices, in the order deleted
  auto spacingAfter = [&](std::size_t m) {
    std::vector<bool> kept(sub.size(), true);
    for (std::size_t j = 0; j < m; ++j) kept[order[j]] = false;
    return medianNearest(sub, overlap, kept, false, options.threads);
  };
  for (double grade : kRedundancyGrades) {
    std::vector<std::uint32_t> ids;  // the present sub points, ascending
    for (std::size_t i = 0; i < sub.size(); ++i)
      if (present[i]) ids.push_back(std::uint32_t(i));
    std::vector<bool> mask(ids.size());
    for (std::size_t k = 0; k < ids.size(); ++k) mask[k] = overlap[ids[k]];
    pointcloud::ReductionOptions reduction;
    reduction.mask = std::move(mask);
    reduction.targetPoints = 1;  // clamped to the protected points: the radius stops it
    reduction.redundancyRadius = grade * target;
    reduction.recordDetails = false;
    reduction.threads = options.threads;
    reduction.progress = options.progress;
    const pointcloud::PointCloud current = pointcloud::selectPoints(sub, present);
    const pointcloud::ReductionResult r = pointcloud::reducePointCloud(current, reduction);
    for (std::uint32_t k : r.deletionOrder) {
      order.push_back(ids[k]);
      present[ids[k]] = false;
    }
    if (medianNearest(sub, overlap, present, false, options.threads) >= target) break;
  }
  // The spacing grows with the deletions (nearest distances only grow; the deleted points are
  // the closest ones): bisect for the first prefix that reaches the target.
  std::size_t lo = 0, hi = order.size();
  if (spacingAfter(hi) >= target) {
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (spacingAfter(mid) >= target)
        hi = mid;
      else
        lo = mid + 1;
    }
  }
  std::vector<bool> keep(sub.size(), true);
  for (std::size_t j = 0; j < hi; ++j) keep[order[j]] = false;
  return keep;
}

}  // namespace

std::vector<bool> overlapMask(const PointCloud& cloud, double radius, int threads) {
  std::vector<bool> result(cloud.size(), false);
  if (!cloud.hasScanIds() || !(radius > 0)) return result;
  const CellGrid grid(cloud.positions, radius);
  std::vector<std::uint8_t> flag(cloud.size(), 0);
  const double r2 = radius * radius;
  tbb::task_arena arena(arenaThreads(threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), cloud.size(), [&](std::size_t i) {
      const Eigen::Vector3d& p = cloud.positions[i];
      const std::uint32_t id = cloud.scanIds[i];
      grid.forNear(p, [&](std::uint32_t j) {
        if (cloud.scanIds[j] != id && (cloud.positions[j] - p).squaredNorm() <= r2) {
          flag[i] = 1;
          return false;
        }
        return true;
      });
    });
  });
  for (std::size_t i = 0; i < cloud.size(); ++i) result[i] = flag[i] != 0;
  return result;
}

std::vector<bool> thinPoints(const std::vector<Eigen::Vector3d>& positions,
                             const std::vector<bool>& candidates, double radius) {
  std::vector<bool> keep(positions.size(), true);
  if (!(radius > 0)) return keep;
  // Kept candidates, bucketed by cell as they are accepted.
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
  const Eigen::Vector3d origin = pointcloud::boundingBox(positions).min;
  auto cellOf = [&](const Eigen::Vector3d& p) {
    return ((p - origin) / radius).array().floor().cast<int>().eval();
  };
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!candidates[i]) continue;
    const Eigen::Vector3d& p = positions[i];
    const Eigen::Array3i c = cellOf(p);
    bool clear = true;
    for (int dx = -1; dx <= 1 && clear; ++dx)
      for (int dy = -1; dy <= 1 && clear; ++dy)
        for (int dz = -1; dz <= 1 && clear; ++dz) {
          const auto it = cells.find(CellGrid::key(c + Eigen::Array3i(dx, dy, dz)));
          if (it == cells.end()) continue;
          for (std::uint32_t j : it->second)
            if ((positions[j] - p).squaredNorm() < r2) {
              clear = false;
              break;
            }
        }
    keep[i] = clear;
    if (clear) cells[CellGrid::key(c)].push_back(std::uint32_t(i));
  }
  return keep;
}

double singleScanEquivalent(const PointCloud& cloud, const std::vector<bool>& overlap,
                            double radius, int threads) {
  if (!cloud.hasScanIds() || !(radius > 0)) return 0.0;
  const CellGrid grid(cloud.positions, radius);
  const auto idx = indicesOf(overlap);
  std::vector<double> share(idx.size(), 0.0);
  const double r2 = radius * radius;
  tbb::task_arena arena(arenaThreads(threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), idx.size(), [&](std::size_t k) {
      const std::size_t i = idx[k];
      const Eigen::Vector3d& p = cloud.positions[i];
      std::size_t all = 0, own = 0;
      grid.forNear(p, [&](std::uint32_t j) {
        if ((cloud.positions[j] - p).squaredNorm() <= r2) {
          ++all;
          if (cloud.scanIds[j] == cloud.scanIds[i]) ++own;
        }
        return true;
      });
      share[k] = double(own) / double(std::max<std::size_t>(all, 1));
    });
  });
  return std::accumulate(share.begin(), share.end(), 0.0);
}

MergeResult mergeScans(const std::vector<RangeScan>& scans, const MergeOptions& options) {
  if (scans.empty()) throw InputError("merge: no scans");
  for (std::size_t s = 0; s < scans.size(); ++s)
    if (scans[s].cloud.empty())
      throw InputError("merge: scan " + std::to_string(s) + " (" + scans[s].file.string() +
                       ") has no points");
  const auto startMerge = std::chrono::steady_clock::now();
  MergeResult result;
  reportProgress(options.progress, "merge", 0.0);

  double spacing = options.spacing;
  if (!(spacing > 0)) {
    std::vector<double> spacings;
    for (const RangeScan& s : scans) spacings.push_back(medianSpacing(s.cloud.positions));
    std::nth_element(spacings.begin(), spacings.begin() + std::ptrdiff_t(spacings.size() / 2),
                     spacings.end());
    spacing = spacings[spacings.size() / 2];
  }
  if (!(spacing > 0)) throw InputError("merge: the scans' point spacing cannot be measured");
  result.spacing = spacing;

  // Concatenate in the first scan's frame.
  const Eigen::Matrix4d firstInverse = scans[0].pose.inverse();
  bool normals = true, colors = true;
  for (const RangeScan& s : scans) {
    normals = normals && s.cloud.hasNormals();
    colors = colors && s.cloud.hasColors();
  }
  PointCloud& merged = result.cloud;
  for (const auto& field : scans[0].cloud.scalars) {
    bool everywhere = true;
    for (const RangeScan& s : scans) {
      const auto* f = s.cloud.scalar(field.name);
      everywhere = everywhere && f && f->values.size() == s.cloud.size();
    }
    if (everywhere) merged.scalars.push_back({field.name, field.plyType, {}});
  }
  for (std::size_t s = 0; s < scans.size(); ++s) {
    PointCloud part = scans[s].cloud;
    const Eigen::Matrix4d toFirst = firstInverse * scans[s].pose;
    transformCloud(part, toFirst);
    merged.positions.insert(merged.positions.end(), part.positions.begin(), part.positions.end());
    if (normals)
      merged.normals.insert(merged.normals.end(), part.normals.begin(), part.normals.end());
    if (colors) merged.colors.insert(merged.colors.end(), part.colors.begin(), part.colors.end());
    for (auto& field : merged.scalars) {
      const auto& values = part.scalar(field.name)->values;
      field.values.insert(field.values.end(), values.begin(), values.end());
    }
    merged.scanIds.insert(merged.scanIds.end(), part.size(), std::uint32_t(s));
    merged.scanners.push_back(toFirst.topRightCorner<3, 1>());
  }
  result.pointsIn = merged.size();
  std::vector<bool> overlap =
      overlapMask(merged, options.overlapDistance * spacing, options.threads);
  result.overlapPoints = std::size_t(std::count(overlap.begin(), overlap.end(), true));
  result.secondsMerge = secondsSince(startMerge);
  reportProgress(options.progress, "merge", 1.0);

  // The neighbourhoods of the overlap points reach a few spacings beyond it.
  const double reach = 4.0 * spacing;
  constexpr std::size_t kSmallestSmoothable = 16;  // smoothing needs more points than k = 8
  // The Section 4 operator, masked to the overlap (the rest stays bit-identical).
  auto smoothTheOverlap = [&] {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<bool> band = bandAround(merged, overlap, reach);
    const auto bandIdx = indicesOf(band);
    if (bandIdx.size() >= kSmallestSmoothable) {
      PointCloud sub = pointcloud::selectPoints(merged, band);
      pointcloud::SmoothingOptions smoothing;
      smoothing.op = pointcloud::SmoothingOperator::Linsen;
      smoothing.iterations = options.smoothingIterations;
      smoothing.mask.resize(bandIdx.size());
      for (std::size_t k = 0; k < bandIdx.size(); ++k) smoothing.mask[k] = overlap[bandIdx[k]];
      smoothing.updateNormals = sub.hasNormals();
      smoothing.threads = options.threads;
      smoothing.progress = options.progress;
      const pointcloud::SmoothingResult smoothed = pointcloud::smoothPointCloud(sub, smoothing);
      for (std::size_t k = 0; k < bandIdx.size(); ++k) {
        if (!smoothing.mask[k]) continue;  // the rest stays bit-identical
        merged.positions[bandIdx[k]] = smoothed.cloud.positions[k];
        if (normals && smoothed.cloud.hasNormals())
          merged.normals[bandIdx[k]] = smoothed.cloud.normals[k];
      }
    }
    result.secondsSmoothing += secondsSince(start);
  };
  if (options.smoothOverlap && result.overlapPoints > 0) smoothTheOverlap();

  if (result.overlapPoints > 0) {
    // The spacings are measured on the band: the nearest neighbour of an overlap point lies
    // within it unless it is more than `reach` away.
    const auto start = std::chrono::steady_clock::now();
    const std::vector<bool> band = bandAround(merged, overlap, reach);
    const auto bandIdx = indicesOf(band);
    PointCloud sub = pointcloud::selectPoints(merged, band);
    std::vector<bool> subOverlap(bandIdx.size());
    for (std::size_t k = 0; k < bandIdx.size(); ++k) subOverlap[k] = overlap[bandIdx[k]];
    const std::vector<bool> all(sub.size(), true);
    result.singleScanSpacing = medianNearest(sub, subOverlap, all, true, options.threads);
    result.overlapSpacingBefore = medianNearest(sub, subOverlap, all, false, options.threads);
    result.overlapSpacingAfter = result.overlapSpacingBefore;
    result.singleScanPoints =
        singleScanEquivalent(merged, overlap, options.overlapDistance * spacing, options.threads);
    if (options.reduceOverlap) {
      std::vector<bool> keep;
      if (options.reduction == OverlapReduction::Thinning) {
        keep = thinPoints(merged.positions, overlap, options.thinningRadius * spacing);
      } else {
        const std::vector<bool> subKeep =
            reduceByInformation(sub, subOverlap, result.singleScanSpacing, options);
        keep.assign(merged.size(), true);
        for (std::size_t k = 0; k < bandIdx.size(); ++k) keep[bandIdx[k]] = subKeep[k];
      }
      merged = pointcloud::selectPoints(merged, keep);
      std::vector<bool> kept;
      for (std::size_t i = 0; i < keep.size(); ++i)
        if (keep[i]) kept.push_back(overlap[i]);
      overlap.swap(kept);
    }
    result.overlapPointsAfter = std::size_t(std::count(overlap.begin(), overlap.end(), true));
    result.secondsReduction = secondsSince(start);
    // The information reduction keeps, of each redundant pair, the point of more information,
    // which in an overlap whose layers a calibration error keeps apart is the one farther from
    // its neighbours' plane (M_p, M_u): the overlap is smoothed once more on what is left
    // (Section 7: the smoothing is there for the calibration errors). Measured on the ten bunny
    // scans: the median distance to the zipper mesh 7.07e-5 without it, 6.12e-5 with it
    // (concatenation 6.43e-5).
    if (options.reduceOverlap) {
      if (options.smoothOverlap && options.reduction == OverlapReduction::Information &&
          result.overlapPointsAfter > 0)
        smoothTheOverlap();
      result.overlapSpacingAfter = medianNearest(
          merged, overlap, std::vector<bool>(merged.size(), true), false, options.threads);
    }
  }
  result.pointsOut = merged.size();
  result.overlap = std::move(overlap);
  return result;
}

}  // namespace pf::registration
