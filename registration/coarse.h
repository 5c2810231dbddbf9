#pragma once
// Coarse alignment of two scans with no usable pose: FPFH features (Rusu et al. 2009) on
// voxel-downsampled points, matched by PCL's SampleConsensusPrerejective (Buch et al. 2013),
// then refined by ICP.

#include "registration/icp.h"

#include <cstdint>
#include <string>

namespace pf::registration {

/// Options of alignCoarse. Sizes are in voxels of the downsampling grid.
struct CoarseOptions {
  double voxelSize = 0.0;        ///< downsampling voxel edge, model units; 0 = target bbox diagonal / 60
  double normalRadius = 2.5;     ///< radius of the normals for FPFH, voxels
  double featureRadius = 6.0;    ///< radius of the FPFH histograms, voxels
  int iterations = 20000;        ///< RANSAC hypotheses
  int samples = 3;               ///< correspondences per hypothesis
  int correspondenceRandomness = 3;  ///< a sample's partner is drawn from its k nearest features
  double similarityThreshold = 0.9;  ///< polygon edge-length similarity for pre-rejection, (0, 1)
  double inlierDistance = 1.5;   ///< inlier threshold of a hypothesis, voxels
  double inlierFraction = 0.2;   ///< a hypothesis needs this share of inliers
  std::uint64_t seed = 1;        ///< the sampling is repeatable for a given seed
  int threads = 0;               ///< feature computation threads, 0 = all; results do not depend on it
  IcpOptions icp;                ///< the refinement after the coarse pose
};

/// What alignCoarse found.
struct CoarseResult {
  Eigen::Matrix4d coarseTransform = Eigen::Matrix4d::Identity();  ///< source → target, before ICP
  double coarseInlierFraction = 0.0;  ///< inliers of the best hypothesis / downsampled source points
  std::size_t sourceFeatures = 0;     ///< downsampled source points with features
  std::size_t targetFeatures = 0;
  bool found = false;                 ///< a hypothesis passed pre-rejection and the inlier share
  RegistrationResult refined;         ///< ICP from coarseTransform; its transform is the answer
};

/// Aligns `source` onto `target` from no initial pose: voxel-grid downsampling (centroid per
/// voxel, in a fixed order), normals and FPFH features on the downsampled points,
/// SampleConsensusPrerejective, then registerIcp from its result. The sampling draws from the
/// C library's rand(), which PCL uses; it is re-seeded from `seed` at the start of the search
/// under a lock held for the search, so a given seed gives the same transform whatever the
/// thread count. When no hypothesis is found, refined.converged is false with the reason.
/// Throws InputError for an empty cloud.
CoarseResult alignCoarse(const pointcloud::PointCloud& source, const pointcloud::PointCloud& target,
                         const CoarseOptions& options = {});

}  // namespace pf::registration
