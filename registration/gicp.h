#pragma once
// Internal: the generalized-ICP branch of registerIcp (PCL, in its own translation unit
// because PCL's registration templates take minutes to compile).

#include "registration/icp.h"

namespace pf::registration::detail {

/// registerIcp for IcpMethod::Generalized; `spacing` is the resolved target spacing.
RegistrationResult registerGeneralizedIcp(const pointcloud::PointCloud& source,
                                          const IcpTarget& target, const Eigen::Matrix4d& initial,
                                          const IcpOptions& options, double spacing);

}  // namespace pf::registration::detail
