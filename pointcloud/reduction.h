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
#include <string>
#include <vector>

namespace pf::pointcloud {

/// Most neighbours per point of the reduction (ReductionOptions::k), the command line's limit
/// since its first version: a ring's size is one byte in a .pfh hierarchy (hierarchy.h).
inline constexpr int kMaxReductionNeighbours = 255;

/// Most neighbours per point with angle rings: their rings may hold up to the 3k candidates
/// (gap fillers), and a ring's size is one byte in a .pfh hierarchy.
inline constexpr int kMaxAngleRingNeighbours = kMaxReductionNeighbours / 3;

/// Which neighbourhood M, the detail vectors and their frames are computed on (Section 5.1 asks
/// for the Section 3 neighbourhoods).
enum class ReductionRings {
  /// The Section 3 angle-criterion ring (local_ring.h selectAngleRingInto, the selection of
  /// `pointfan fans`) chosen from the 3k nearest present points, its plane fitted to all of them;
  /// a point whose k nearest lie on one side (the paper's Figure 1) gets a ring around it.
  Angle,
  /// The k nearest present points sorted by angle (local_ring.h sortRing), the plane fitted to
  /// them; the angle limit only sets the boundary flag.
  Nearest,
};

/// "angle" or "nearest", the words of the command line (--rings) and the JSON key `rings`.
const char* ringsName(ReductionRings rings);
/// ReductionRings from its name; throws InputError "rings = X: must be angle or nearest".
ReductionRings parseReductionRings(const std::string& name);

/// Options of reducePointCloud.
struct ReductionOptions {
  InformationWeights weights;  ///< alpha of M (Section 5.1); M_colour counts only with colours
  /// neighbours per point, 1 .. kMaxReductionNeighbours (angle rings: kMinNeighbours ..
  /// kMaxAngleRingNeighbours)
  int k = 8;
  double maxAngle = M_PI / 2.0;  ///< gap limit of the rings, radians
  /// The neighbourhood kind, see above. The k nearest by default, chosen by measuring both
  /// (`pointfan reduce IN --keep 0.1 --rings R --measure`: mean distance from the input points
  /// to the fans, k = 8, of the result; CPU seconds of the whole process with --threads 1, the
  /// machine's load counting little there; 2026-12-20):
  ///
  ///   input (points)                  nearest k=8   angle k=8    nearest k=4   angle k=4
  ///   bunny00.off vertices (37,706)   1.146e-3      1.139e-3     1.003e-3      1.233e-3
  ///   armadillo.off vertices (26,002) 0.218         0.235        0.203         0.263
  ///   bun000.ply scan (40,256)        7.76e-5       7.59e-5      6.34e-5       8.36e-5
  ///   bun000.ply at --keep 0.3        2.94e-5       2.96e-5      2.67e-5       3.47e-5
  ///   bunny00 sampled, 170,000        2.49e-4       2.03e-4      1.41e-4       2.28e-4
  ///   bunny00 sampled, 10^6           6.26e-5       4.63e-5      2.83e-5       -
  ///   CPU seconds, 170,000            3.5           13.2         1.7           7.1
  ///   CPU seconds, 10^6               23.8          89.3         -             -
  ///
  /// At k = 8 the angle rings lie nearer on the random samplings (-19 %, -26 %: there the k
  /// nearest are often one-sided, the paper's Figure 1), as near on bunny00 and bun000 (within
  /// 2 %), farther on the armadillo (+8 %), and take 3.6-4.1 times the CPU time (22.1 M ring
  /// and 48.8 M M updates against 8.0 M and 22.9 M at 10^6 points, each ring a plane fit over 24
  /// candidates); at k = 4 they are farther on every input, and the k nearest at k = 4 are the
  /// nearest of all four columns everywhere. The k nearest stay the default: the angle rings'
  /// gain is confined to random samplings at k = 8, and their fourfold CPU time puts 10^6 points
  /// far beyond the time the reduction must keep (to 10 % in under 10 s on 2 cores).
  ReductionRings rings = ReductionRings::Nearest;
  /// Points to keep; 0 = use keepFraction. Clamped to at least 1 (a non-empty input keeps a
  /// point) and, with a mask, to the points the mask protects.
  std::size_t targetPoints = 0;
  double keepFraction = 0.5;  ///< fraction of the points kept, in (0, 1], when targetPoints = 0
  /// Which points may be deleted: empty = all, else one entry per point. Unmasked points are
  /// never deleted but serve as neighbours of every point (registration reduces the overlap of
  /// merged scans this way).
  std::vector<bool> mask;
  /// Deletable only while redundant: with redundancyRadius > 0, a point may be deleted only
  /// while a point of its ring lies within this distance (model units; Section 5.1: "if two
  /// points are very close, one of them is supposed to be redundant"), and the reduction stops
  /// early when no deletable point has so close a neighbour. Among those, least M first as
  /// always. 0 = no such limit (the default; the result is then the plain Section 5.1 one).
  double redundancyRadius = 0.0;
  bool recordDetails = true;  ///< build the hierarchy (detail vectors, Section 5.2)
  /// Threads, 0 = all cores (of the enclosing task arena): the initial neighbourhoods use them
  /// all; with two or more the deletion loop also keeps a second thread busy (the kd-tree's
  /// rebuilds, candidate lists refilled ahead, and with nearest rings batches of deletions
  /// computed ahead on both threads, committed in the queue's order). The result is the same
  /// for every count.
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
  /// Deletions committed from batches computed ahead on two threads (nearest rings, two or more
  /// threads); the result is the one-at-a-time one all the same.
  std::size_t batchedDeletions = 0;
  std::size_t treeRebuilds = 0;      ///< kd-tree builds
  double secondsNeighbourhoods = 0;  ///< initial rings, normals and M
  double secondsReduction = 0;       ///< the deletion loop
};

/// Reduces `cloud` (Linsen 2001, Section 5.1): every point gets its LocalRing (options.rings: the
/// Section 3 angle-criterion ring of its 3k nearest present points, or its k nearest present
/// points), the plane normal of that ring and its information content M
/// (informationTerms with `weights`); then, repeatedly, the point of least M (ties: smaller index)
/// among the deletable ones is deleted, and the rings and normals of the points whose candidate
/// set (angle rings: the 3k nearest; nearest rings: the ring) contained it, and M of those points
/// and of every point whose ring contains one of them, are recomputed from the remaining points.
/// The result is exactly the one a brute-force recomputation of everything after each deletion
/// gives (pinned by a test). An indexed heap holds each deletable point once and moves it when its
/// M changes; each point keeps its 2k nearest as candidates, so that a ring is rebuilt from the
/// present ones without a tree search until fewer than k remain. With recordDetails the deleted
/// point's detail vector is stored (Section 5.2): p' from the geometric operator at lambda = 1 over
/// its ring (linsenWeights of pointcloud/smoothing.h, falling back to uniform weights where it
/// does), d = F^T (p - p') in the DetailFrame F of the ring. Throws InputError for options that
/// validate() refuses, a non-finite coordinate (naming the point) or a mask of the wrong size;
/// Cancelled when progress asks. An empty cloud gives an empty result; a cloud with at most k
/// points is reduced with all the others as neighbours.
ReductionResult reducePointCloud(const PointCloud& cloud, const ReductionOptions& options = {});

}  // namespace pf::pointcloud
