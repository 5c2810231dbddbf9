// libFuzzer target: the project's one Stanford .conf reader (pointcloud/conf.h readConf), as
// `pointfan merge --conf` and `pointfan reconstruct --method open3d-tsdf` read it.

#include "fuzz/fuzz_input.h"
#include "pointcloud/conf.h"
#include "pointcloud/progress.h"

#include <Eigen/LU>

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = pf::fuzz::writeInput("input.conf", data, size);
  try {
    const pf::pointcloud::Conf conf = pf::pointcloud::readConf(path);
    if (conf.scans.empty()) std::abort();  // promised: no bmesh line is an error
    for (const auto& scan : conf.scans) {
      // Every pose is rigid: finite, orthonormal rotation with determinant 1, last row 0 0 0 1.
      // Tolerance: a normalised double quaternion gives R^T R = I to a few ulps.
      constexpr double kRigidTolerance = 1e-9;
      const Eigen::Matrix4d& p = scan.pose;
      const Eigen::Matrix3d r = p.topLeftCorner<3, 3>();
      if (!p.allFinite() || scan.file.empty()) std::abort();
      if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
              kRigidTolerance ||
          std::abs(r.determinant() - 1.0) > kRigidTolerance)
        std::abort();
      if (p.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) std::abort();
    }
  } catch (const pf::InputError& e) {
    if (std::string(e.what()).rfind(path.string() + ":", 0) != 0) std::abort();
  }
  return 0;
}
