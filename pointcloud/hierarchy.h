#pragma once
// Section 5.2 of Linsen (2001): the multiresolution representation of a point cloud (the
// coarse level, the order in which the other points were deleted and their detail vectors in
// local frames), reinsertion to any level, and the `.pfh` file that stores it progressively.
//
// The .pfh format, version 1 (all numbers little endian; "u32" = uint32, "f64" = IEEE double):
//
//   header   magic "PFH\x1a" (4 bytes), u32 version = 1, u64 total points, u64 coarse points,
//            u64 records, u32 flags (bit 0 normals, bit 1 colours, bit 2 scan ids),
//            u32 scalar fields, u32 scanners; per scalar field: u32 name length, name bytes,
//            u32 type length, PLY type bytes; per scanner: 3 f64; then u32 CRC-32 of all the
//            header bytes before it.
//   coarse   per coarse point, in ascending original index: u32 original index, 3 f64 position,
//            [3 f32 normal], [3 f32 colour], [u32 scan id], [one f64 per scalar field];
//            then u32 CRC-32 of the coarse block.
//   records  one per deleted point, in REVERSE deletion order (the last point deleted first),
//            so that every prefix of the records rebuilds a valid finer level: u32 original
//            index, u8 flags (bit 0: the ring is closed), u8 ring size m, m u32 neighbour
//            original indices (ring order), m f32 weights gamma, 3 f64 detail (u, v, w
//            components in the local frame), the optional attributes as for coarse points;
//            then u32 CRC-32 of the record's bytes.
//
// A reader that stops early (progressive transmission) or meets a truncated or damaged record
// keeps the level built so far, which is a valid cloud; a damaged header or coarse block is an
// InputError. A record whose checksum is right but refers to a point not yet present is an
// InputError too (the file was not written by this format).

#include "pointcloud/point_cloud.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// The local frame of a deleted point's neighbours in which its detail vector is stored
/// (Section 5.2, Figure 10): `origin` = centroid of the ring, `axes` columns u, v, w (orthonormal,
/// right-handed). w is the normal of the neighbours' least-squares plane, its sign chosen so that
/// the ring runs counter-clockwise about it (the sum of the cross products of successive ring
/// members, cyclically, has a positive w component); u is the direction of the first ring
/// member (in ring order) whose projection onto the plane is not negligible; v = w x u. Every
/// choice depends only on the neighbours' positions and order, so a rigid motion of the
/// neighbours moves the frame with them. Degenerate rings (one member, collinear members)
/// give a frame that is still deterministic but not motion-invariant in the undetermined axes.
struct DetailFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
};

/// The frame of `ring` (positions in ring order). Empty ring: origin 0, identity axes.
DetailFrame detailFrame(const std::vector<Eigen::Vector3d>& ring);

/// The base point p' of a detail vector (Section 5.2): the geometric operator at lambda = 1,
/// p' = sum gamma_i q_i, evaluated as origin + sum gamma_i (q_i - origin) with the frame's
/// origin, so that p' moves exactly with a rigid motion of the ring even though the stored
/// single-precision weights sum to 1 only up to float rounding. `gamma` has ring.size() entries.
Eigen::Vector3d detailBasePoint(const DetailFrame& frame, const std::vector<Eigen::Vector3d>& ring,
                                const float* gamma);

/// A point cloud as a coarse level plus detail records (Linsen 2001, Section 5.2). Records are
/// in deletion order: record 0 was deleted first (the finest detail); reinsertion runs backwards
/// from the last record. Record r of point `recordIds[r]` has the ring
/// `ringIds[ringOffsets[r] .. ringOffsets[r + 1])` (original indices of the points present when
/// it was deleted, in ring order), the weights `gammas` of the geometric operator over that ring
/// (lambda = 1, so p' = sum gamma_i q_i), and `details[r]` = F^T (p - p') in the DetailFrame F
/// of the ring. The record's attributes (normals, colours, scan ids, scalars) are in the
/// `records*` columns, present exactly when the coarse cloud has them.
struct MultiresolutionHierarchy {
  std::size_t totalPoints = 0;           ///< points of the original cloud
  PointCloud coarse;                     ///< the coarsest level, every attribute kept
  std::vector<std::uint32_t> coarseIds;  ///< original index of each coarse point (ascending)

  std::vector<std::uint32_t> recordIds;  ///< original index of each deleted point
  std::vector<std::uint8_t>
      recordClosed;  ///< 1 where the ring closed (the operator saw a full fan)
  std::vector<std::uint64_t> ringOffsets = {0};  ///< records + 1 entries
  std::vector<std::uint32_t> ringIds;            ///< original indices of ring members
  std::vector<float> gammas;                     ///< one weight per ring member; sum 1 per record
  std::vector<Eigen::Vector3d> details;          ///< detail vector in the local frame, model units

  std::vector<Eigen::Vector3f> recordNormals;      ///< per record, when coarse.hasNormals()
  std::vector<Eigen::Vector3f> recordColors;       ///< per record, when coarse.hasColors()
  std::vector<std::uint32_t> recordScanIds;        ///< per record, when coarse.hasScanIds()
  std::vector<std::vector<double>> recordScalars;  ///< [field][record], fields of coarse.scalars

  std::size_t records() const { return recordIds.size(); }
};

/// A level of a hierarchy rebuilt by reinsertion.
struct LevelCloud {
  /// The points present, in ascending original index, with their attributes; with every record
  /// reinserted into an unedited coarse level this equals the original cloud up to rounding.
  PointCloud cloud;
  std::vector<std::uint32_t> ids;  ///< original index of each point of `cloud`
};

/// Number of points of the level holding `fraction` (in [0, 1]) of the original points,
/// clamped to [coarse points, total points].
std::size_t levelPoints(const MultiresolutionHierarchy& hierarchy, double fraction);

/// Reinserts the last-deleted records first until `targetPoints` points are present
/// (clamped to [coarse, total]), each at p = p' + F d with p' = sum gamma_i q_i over its ring and
/// F = detailFrame(ring) computed from the current positions of the ring (Section 5.2). With
/// `coarsePositions` (one per coarse point, in `coarse` order) the coarse level is replaced by
/// those positions first (an edited coarse level): reinserted points follow its motion. Throws
/// InputError when `coarsePositions` has the wrong size or a ring refers to an absent point.
LevelCloud reinsert(const MultiresolutionHierarchy& hierarchy, std::size_t targetPoints,
                    const std::vector<Eigen::Vector3d>* coarsePositions = nullptr);

/// Writes `hierarchy` as a .pfh file (format above), atomically (AtomicFile). Throws InputError
/// when the folder cannot be written or a ring has more than 255 members.
void writeHierarchy(const std::filesystem::path& path, const MultiresolutionHierarchy& hierarchy);

/// What readHierarchy found.
struct HierarchyReadResult {
  MultiresolutionHierarchy hierarchy;  ///< the records read (deletion order, as in memory)
  std::size_t recordsInHeader = 0;     ///< records the header announced
  /// Records announced but not read (truncated file or a checksum mismatch): the hierarchy is
  /// then a valid coarser one, missing the finest levels.
  std::size_t recordsMissing = 0;
  std::string warning;  ///< why records are missing, empty when none are
};

/// Reads a .pfh file; `maxRecords` stops after that many records (progressive loading).
/// Throws InputError naming the file and what is wrong when it is missing, not a .pfh file, of an
/// unknown version, or its header or coarse block is truncated or damaged; a truncated or
/// damaged record ends the reading there (HierarchyReadResult::recordsMissing). Memory follows
/// the points the file holds, not the count its header announces (a file cut short may announce
/// up to 2^32 - 1 points); reinsert() likewise.
HierarchyReadResult readHierarchy(const std::filesystem::path& path,
                                  std::size_t maxRecords = SIZE_MAX);

}  // namespace pf::pointcloud
