#pragma once
// How far registered poses are from the true ones: the rotation and translation between two
// poses, and per scan against the truth, relative to the first scan.

#include <Eigen/Core>

#include <vector>

namespace pf::registration {

/// The rigid motion between two poses, as an angle and a length.
struct PoseError {
  double rotationDeg = 0;  ///< rotation angle of a^-1 b, degrees in [0, 180]
  double translation = 0;  ///< length of the translation of a^-1 b, model units
};

/// The error of pose `b` against pose `a` (both rigid, scan → common frame): the angle and the
/// translation length of a^-1 b, the motion that takes b's frame to a's. Zero (to rounding)
/// for b = a; the same for any common motion applied to both from the left (g a, g b).
PoseError poseError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);

/// Per scan i, the error of `found` against `truth` relative to the first scan:
/// poseError(truth_0^-1 truth_i, found_0^-1 found_i). Registration fixes the frame of scan 0
/// (the merge is in its frame), so a common motion of all found poses is no error. One entry
/// per scan of the shorter list; empty when either is empty.
std::vector<PoseError> poseErrorsRelativeToFirst(const std::vector<Eigen::Matrix4d>& truth,
                                                 const std::vector<Eigen::Matrix4d>& found);

}  // namespace pf::registration
