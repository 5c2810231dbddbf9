// libFuzzer target: the edit JSON of `pointfan edit` (pointcloud/editing.h parseEdit, in
// memory), then the parsed edit applied to a few points, as the command applies it to the
// coarse level.

#include "pointcloud/editing.h"
#include "pointcloud/progress.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pf::pointcloud::Edit edit = pf::pointcloud::parseEdit(text, "edit.json");
    // Promised by parseEdit: an affine transform, a finite non-negative falloff and radii.
    if (edit.region.falloff < 0 || !std::isfinite(edit.region.falloff)) std::abort();
    if (edit.kind == pf::pointcloud::EditKind::Transform &&
        edit.transform.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      std::abort();
    for (const auto& handle : edit.handles)
      if (!(handle.radius >= 0) || !std::isfinite(handle.radius)) std::abort();
    for (const Eigen::Vector3d& p :
         {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, -2, 3), Eigen::Vector3d(1e6, 1e-6, -1e6)}) {
      const double w = pf::pointcloud::regionWeight(edit.region, p);
      if (!(w >= 0 && w <= 1)) std::abort();
      (void)pf::pointcloud::applyEdit(edit, p);
    }
  } catch (const pf::InputError& e) {
    if (std::string(e.what()).rfind("edit.json:", 0) != 0) std::abort();  // names the source
  }
  return 0;
}
