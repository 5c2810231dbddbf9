#pragma once
// Section 5.1-5.2 of Linsen (2001): reducing a point cloud by deleting the point of least
// information content first, recording the detail vectors that let the deleted points be
// reinserted (the multiresolution hierarchy of pointcloud/hierarchy.h).

#include "pointcloud/hierarchy.h"
#include "pointcloud/information.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace pf::pointcloud {

/// How a MutableKnn starts and rebuilds its kd-tree. None of it changes a query's answer.
struct MutableKnnOptions {
  const std::vector<bool>* present = nullptr;           ///< see MutableKnn's constructor
  const std::vector<std::uint32_t>* tieRank = nullptr;  ///< see MutableKnn's constructor
  /// The positions lie along a Morton curve already (ascending index), as the reduction's do:
  /// the tree's copies keep that order instead of sorting again.
  bool mortonOrdered = false;
  /// Rebuild the tree after removals on a thread of its own, searching the old one until the
  /// new one is done (the reduction's loop did not have to wait for its three rebuilds, 0.27 s
  /// at 10^6 points). Rebuilds after many additions stay in the caller's thread.
  bool backgroundRebuild = false;
};

/// Exact k-nearest-neighbour queries over a point set that changes: points can be removed and
/// appended. Distances are squared Euclidean, evaluated as dx*dx + dy*dy + dz*dz (left to right),
/// and ties are broken by the smaller index, so that the answer is one well-defined list that a
/// brute-force search reproduces bit for bit. Removed points stay in the kd-tree, skipped, until
/// they make up half of it; appended points are searched linearly until there are enough of
/// them to rebuild. Holds a pointer to `positions`, which may grow (append) but must outlive it.
class MutableKnn {
 public:
  /// Every index of `positions` is present at the start unless `present` (same size) says no.
  /// With `tieRank` (one distinct value per index, outliving this), points of equal distance
  /// are ordered by tieRank[i] instead of i.
  explicit MutableKnn(const std::vector<Eigen::Vector3d>& positions,
                      const std::vector<bool>* present = nullptr,
                      const std::vector<std::uint32_t>* tieRank = nullptr);
  MutableKnn(const std::vector<Eigen::Vector3d>& positions, const MutableKnnOptions& options);
  ~MutableKnn();
  MutableKnn(const MutableKnn&) = delete;
  MutableKnn& operator=(const MutableKnn&) = delete;

  /// Removes point `i` (present) from the searchable set.
  void remove(std::uint32_t i);
  /// Adds point `i`, which must be positions.size() - 1 (just appended) or a removed point.
  void add(std::uint32_t i);
  bool present(std::uint32_t i) const;
  std::size_t presentCount() const;

  /// The `k` nearest present points to `query` other than `exclude`, nearest first (ties by
  /// index); fewer when fewer are present. Not thread-safe against remove/add.
  void nearest(const Eigen::Vector3d& query, std::size_t k, std::uint32_t exclude,
               std::vector<std::uint32_t>& out) const;

  /// nearest() from another thread while this one removes points, for sets that only lose
  /// points (points added since the last build are not seen): searches the tree as it stands,
  /// skipping points with removed[id] != 0 (an array the remover writes with atomic stores)
  /// instead of reading this object's own flags. The answer is the nearest points of a set
  /// between those present when the search ended and those present when it began.
  void nearestConcurrently(const Eigen::Vector3d& query, std::size_t k, std::uint32_t exclude,
                           const char* removed, std::vector<std::uint32_t>& out) const;

  std::size_t rebuilds() const;  ///< kd-tree builds so far (the first included)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A point's neighbourhood as reduction and refinement use it: its k nearest present points,
/// sorted counter-clockwise by angle in the least-squares plane of the point and those
/// neighbours (angle measured from the first-nearest neighbour, so the order is unique), and
/// that plane's unit normal (sign arbitrary). `closed` is false when some angular gap between
/// successive neighbours exceeds the limit (a boundary point); the ring is then rotated so that
/// the largest gap lies between the last and the first member, as in Section 3.
struct LocalRing {
  std::vector<std::uint32_t> ids;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  bool closed = true;
};

/// Sorts `nearest` (indices into `positions`, nearest first) into the LocalRing of point
/// `centre` with the gap limit `maxAngle` (radians). The plane is fitted to the centre and all of
/// `nearest`; the ring is made of the first `ringMembers` of them (all by default), as Section 3
/// fits the plane to k' candidates and keeps k.
LocalRing sortRing(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                   const std::vector<std::uint32_t>& nearest, double maxAngle = M_PI / 2.0,
                   std::size_t ringMembers = SIZE_MAX);

/// sortRing into `ring`, reusing its memory (the reduction sorts a few rings per deletion).
void sortRingInto(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                  const std::vector<std::uint32_t>& nearest, double maxAngle,
                  std::size_t ringMembers, LocalRing& ring);

/// Most neighbours per point of the reduction (ReductionOptions::k), the command line's limit
/// since its first version: a ring's size is one byte in a .pfh hierarchy (hierarchy.h).
inline constexpr int kMaxReductionNeighbours = 255;

/// Options of reducePointCloud.
struct ReductionOptions {
  InformationWeights weights;    ///< alpha of M (Section 5.1); M_colour counts only with colours
  int k = 8;                     ///< neighbours per point, 1 .. kMaxReductionNeighbours
  double maxAngle = M_PI / 2.0;  ///< gap limit of the rings (boundary detection), radians
  /// Points to keep; 0 = use keepFraction. Clamped to at least 1 (a non-empty input keeps a
  /// point) and, with a mask, to the points the mask protects.
  std::size_t targetPoints = 0;
  double keepFraction = 0.5;  ///< fraction of the points kept, in (0, 1], when targetPoints = 0
  /// Which points may be deleted: empty = all, else one entry per point. Unmasked points are
  /// never deleted but serve as neighbours of every point (registration reduces the overlap of
  /// merged scans this way).
  std::vector<bool> mask;
  bool recordDetails = true;  ///< build the hierarchy (detail vectors, Section 5.2)
  /// Threads, 0 = all cores (of the enclosing task arena): the initial neighbourhoods use them
  /// all; with two or more the deletion loop also keeps a second thread busy (the kd-tree's
  /// rebuilds, candidate lists refilled ahead). The result is the same for every count.
  int threads = 0;
  ProgressCallback progress;  ///< stages "neighbourhoods", "reduction"
};

/// Throws InputError when `options` are out of range, naming the option as the command line and
/// the Python module both call it: "k = 300: must be 1 to 255", "keep = 1.5: must be in (0, 1]"
/// (checked when targetPoints is 0), "max angle = 180 degrees: must lie strictly between 0 and
/// 180". O(1); reducePointCloud calls it first, the CLI before it reads its input.
void validate(const ReductionOptions& options);

/// What reducePointCloud did.
struct ReductionResult {
  /// The kept points in their input order, every attribute unchanged (positions, normals,
  /// colours, scalars, scan ids; the range grid remapped as selectPoints does).
  PointCloud cloud;
  std::vector<std::uint32_t> keptIds;        ///< input index of each kept point (ascending)
  std::vector<std::uint32_t> deletionOrder;  ///< input indices in the order they were deleted
  /// The multiresolution representation (when recordDetails): coarse level = `cloud`.
  MultiresolutionHierarchy hierarchy;
  std::size_t ringUpdates = 0;         ///< neighbourhoods recomputed after deletions
  std::size_t informationUpdates = 0;  ///< M values recomputed after deletions
  /// Queue entries skipped as outdated: always 0 since the queue holds each point once and
  /// moves it when its M changes (kept for the Python module's "stale_entries").
  std::size_t staleEntries = 0;
  std::size_t treeRebuilds = 0;      ///< kd-tree builds
  double secondsNeighbourhoods = 0;  ///< initial rings, normals and M
  double secondsReduction = 0;       ///< the deletion loop
};

/// Reduces `cloud` (Linsen 2001, Section 5.1): every point gets its LocalRing (k nearest present
/// points), the plane normal of that ring and its information content M (informationTerms with
/// `weights`); then, repeatedly, the point of least M (ties: smaller index) among the deletable
/// ones is deleted, and the rings and normals of the points whose ring contained it, and M of
/// those points and of every point whose ring contains one of them, are recomputed from the
/// remaining points. The result is exactly the one a brute-force recomputation of everything
/// after each deletion gives (pinned by a test). An indexed heap holds each deletable point once
/// and moves it when its M changes; each point keeps its 2k nearest as candidates, so that a
/// ring is rebuilt from the present ones without a tree search until fewer than k remain. With
/// recordDetails the deleted point's detail vector is stored (Section 5.2): p' from the geometric
/// operator at lambda = 1 over its ring (linsenWeights of pointcloud/smoothing.h, falling back to
/// uniform weights where it does), d = F^T (p - p') in the DetailFrame F of the ring. Throws
/// InputError for options that validate() refuses, a non-finite coordinate (naming the point) or
/// a mask of the wrong size; Cancelled when progress asks. An empty cloud gives an empty result; a
/// cloud with at most k points is reduced with all the others as neighbours.
ReductionResult reducePointCloud(const PointCloud& cloud, const ReductionOptions& options = {});

/// Distance from points to the triangle fans of a cloud, the reduction error of Figure 7.
struct FanDistance {
  double mean = 0;  ///< mean unsigned distance, model units
  double p95 = 0;   ///< 95th percentile
  double max = 0;   ///< largest
};

/// Distance from each of `points` to the surface made of the triangle fans (p, q_i, q_{i+1}) of
/// `cloud` (every point with its LocalRing of `k` neighbours; open rings give no triangle across
/// their gap): for each query point, the triangles of the fans of its `searchPoints` nearest
/// points of `cloud` are tested exactly (point-to-triangle distance); with no triangle near, the
/// distance to the nearest point. In parallel (threads, 0 = all cores).
FanDistance distanceToFans(const std::vector<Eigen::Vector3d>& points, const PointCloud& cloud,
                           int k = 8, int searchPoints = 8, int threads = 0);

}  // namespace pf::pointcloud
