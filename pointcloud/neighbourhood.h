#pragma once
// Section 3 of Linsen (2001): neighbourhoods chosen with the angle criterion.

#include "pointcloud/progress.h"

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// A contiguous run of point indices (one neighbourhood ring).
struct IndexRange {
  const std::uint32_t* first = nullptr;
  const std::uint32_t* last = nullptr;
  const std::uint32_t* begin() const { return first; }
  const std::uint32_t* end() const { return last; }
  std::size_t size() const { return static_cast<std::size_t>(last - first); }
  bool empty() const { return first == last; }
  std::uint32_t operator[](std::size_t i) const { return first[i]; }
};

/// Fewest neighbours per point (NeighbourhoodOptions::k): a ring of fewer than three members
/// cannot surround a point under the angle criterion.
inline constexpr int kMinNeighbours = 3;
/// Most neighbours per point, the command line's limit since its first version; with it the
/// default 3k candidates stay within kMaxCandidates.
inline constexpr int kMaxNeighbours = 255;
/// Most candidates k' searched per point (NeighbourhoodOptions::candidates): each thread holds
/// the kNN rows of a block of 1024 points, k' entries of 24 bytes each (24 MiB at this limit).
inline constexpr int kMaxCandidates = 1024;
static_assert(3 * kMaxNeighbours <= kMaxCandidates,
              "the default 3k candidates must stay within kMaxCandidates for every k");

/// Options of computeNeighbourhoods.
struct NeighbourhoodOptions {
  int k = 8;           ///< neighbours chosen per point, kMinNeighbours .. kMaxNeighbours
  int candidates = 0;  ///< k' nearest points searched (> k, <= kMaxCandidates); 0 = 3k
  /// Angle criterion: largest gap between successive neighbours, radians, in (0, pi).
  double maxAngle = M_PI / 2.0;
  int threads = 0;  ///< 0 = all cores
  ProgressCallback progress;
};

/// Throws InputError when `options` lie outside the ranges above, with a message that names
/// the option as the command line and the Python module both call it and its value, e.g.
/// "k = 300: must be 3 to 255", "candidates = 5: must exceed k = 8 and be at most 1024 (or 0
/// for 3k)", "max angle = 180 degrees: must lie strictly between 0 and 180". O(1). Every
/// entry point that computes neighbourhoods (here, normals.h, fans.h, smoothing.h) calls it
/// first; the CLI and the Python module call it before they read their input, so that both
/// refuse the same values with the same words.
void validate(const NeighbourhoodOptions& options);

/// The angle criterion's part of validate, shared with the reduction's rings: throws InputError
/// "max angle = A degrees: must lie strictly between 0 and 180" unless `maxAngle` (radians) lies
/// in (0, pi).
void validateMaxAngle(double maxAngle);

/// Every point's neighbourhood, stored flat: the ring of point i is
/// `indices[offsets[i] .. offsets[i + 1])`, sorted counter-clockwise by angle around
/// `planeNormals[i]` in the least-squares plane of the point and its candidates. For a
/// boundary point (the candidates cannot close the ring under the angle criterion) the ring is
/// rotated so that the gap larger than the limit lies between the last and the first entry.
/// Indices refer to the caller's point order. A ring has k members where the k nearest
/// candidates already surround the point; it can be longer where gap fillers were needed and
/// cannot be thinned back to k without opening a gap (see the rule at computeNeighbourhoods).
struct Neighbourhoods {
  std::vector<std::uint64_t> offsets;         ///< n + 1 entries
  std::vector<std::uint32_t> indices;         ///< ring members
  std::vector<std::uint8_t> boundary;         ///< 1 where the ring does not close
  std::vector<Eigen::Vector3f> planeNormals;  ///< unit normal of the fitted plane, not oriented

  std::size_t size() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  IndexRange ring(std::size_t i) const {
    return {indices.data() + offsets[i], indices.data() + offsets[i + 1]};
  }
  bool isBoundary(std::size_t i) const { return boundary[i] != 0; }
};

/// Computes the neighbourhoods of all points (Linsen 2001, Section 3): the k' nearest
/// candidates, their least-squares plane (PCA of coordinates centred on the point, so that
/// survey coordinates far from the origin keep their precision), projection, angular sort and
/// the choice of k neighbours, nearest first, such that no angular gap exceeds maxAngle.
///
/// The choice (the paper leaves it open): take the k nearest candidates; while a gap exceeds
/// maxAngle, add further candidates in distance order that lie strictly inside such a gap;
/// once the ring closes, remove surplus members back towards k, each time the one whose
/// removal leaves the smallest merged gap (ties: the farther point, then the larger index),
/// never opening a gap above maxAngle. A ring that cannot close is a boundary ring.
/// Candidates at distance 0 (duplicates of the point) or straight above it along the normal
/// have no direction and are never ring members; a point without usable candidates has an
/// empty boundary ring and the plane normal +z. With fewer than k' + 1 points, all other
/// points are the candidates. Normals and rings do not depend on the thread count.
/// Throws InputError for options that validate() refuses, or when a coordinate is not finite
/// (naming the point).
Neighbourhoods computeNeighbourhoods(const std::vector<Eigen::Vector3d>& positions,
                                     const NeighbourhoodOptions& options = {});

class KnnIndex;

/// computeNeighbourhoods over a kNN index the caller built on `positions` (and keeps for other
/// queries, e.g. CSG's distances to a surface's points), instead of one built and dropped here.
Neighbourhoods computeNeighbourhoods(const KnnIndex& index,
                                     const std::vector<Eigen::Vector3d>& positions,
                                     const NeighbourhoodOptions& options = {});

/// The same rings as computeNeighbourhoods(index, positions, options), renamed to the index's
/// Morton order: entry s (ring, boundary flag, plane normal) belongs to point index.order()[s],
/// and ring members are named by their slots. For callers that work on a Morton-ordered copy
/// of the points (smoothing); renaming the caller-order result instead cost a random lookup per
/// ring member (0.26 s at 10^6 points, k = 16). kNN ties are still broken by caller's indices.
Neighbourhoods computeNeighbourhoodsBySlot(const KnnIndex& index,
                                           const std::vector<Eigen::Vector3d>& positions,
                                           const NeighbourhoodOptions& options = {});

}  // namespace pf::pointcloud
