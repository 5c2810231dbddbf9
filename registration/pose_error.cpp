#include "registration/pose_error.h"

#include "registration/icp.h"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>

namespace pf::registration {

PoseError poseError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix4d d = a.inverse() * b;
  PoseError e;
  e.rotationDeg = rotationAngle(d) * 180.0 / M_PI;
  e.translation = translationLength(d);
  return e;
}

std::vector<PoseError> poseErrorsRelativeToFirst(const std::vector<Eigen::Matrix4d>& truth,
                                                 const std::vector<Eigen::Matrix4d>& found) {
  std::vector<PoseError> errors;
  const std::size_t n = std::min(truth.size(), found.size());
  for (std::size_t i = 0; i < n; ++i)
    errors.push_back(poseError(truth[0].inverse() * truth[i], found[0].inverse() * found[i]));
  return errors;
}

}  // namespace pf::registration
