#pragma once
// A point's ring of neighbours sorted by angle in its least-squares plane (Linsen 2001,
// Section 3), as the reduction (5.1), the refinement (5.3) and the fan distance use it.

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pf::pointcloud {

/// A point's neighbourhood as reduction and refinement use it: its k nearest present points,
/// sorted counter-clockwise by angle in the least-squares plane of the point and those
/// neighbours (angle measured from the first-nearest neighbour, so the order is unique), and
/// that plane's unit normal (sign arbitrary). `closed` is false when some angular gap between
/// successive neighbours exceeds the limit (a boundary point); the ring is then rotated so that
/// the largest gap lies between the last and the first member, as in Section 3.
struct LocalRing {
  std::vector<std::uint32_t> ids;                     ///< the ring, indices into the positions
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< least-squares plane normal, unit
  bool closed = true;                                 ///< no angular gap above the limit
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

/// The Section 3 ring of point `centre` chosen from `candidates` (`count` indices into
/// `positions`, the centre's k' nearest, nearest first; ties already ordered): the least-squares
/// plane of the centre and all candidates (PCA, as computeNeighbourhoods of neighbourhood.h),
/// then the same angle-criterion selection of `k` neighbours with no gap above `maxAngle`
/// (radians), so that on the same candidates the ring, its order and the boundary flag equal
/// computeNeighbourhoods'. The ring is counter-clockwise about `normal`, a boundary ring
/// (`closed` false) rotated so that its wide gap runs from the last member to the first; it may
/// hold more than k members (gap fillers) and at most `count`. Defined in neighbourhood.cpp,
/// beside the selection it shares. The reduction's angle rings (reduction.h, ReductionRings).
void selectAngleRingInto(const std::vector<Eigen::Vector3d>& positions, std::uint32_t centre,
                         const std::uint32_t* candidates, std::size_t count, int k, double maxAngle,
                         LocalRing& ring);

}  // namespace pf::pointcloud
