// The options of the reduction (reduction.h): their check and the names of the ring kinds.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/progress.h"
#include "pointcloud/reduction.h"

#include <sstream>
#include <string>

namespace pf::pointcloud {

void validate(const ReductionOptions& options) {
  // The words of the command line (--k, --keep) and the Python module (k, keep, max_angle_deg).
  if (options.k < 1 || options.k > kMaxReductionNeighbours)
    throw InputError("k = " + std::to_string(options.k) + ": must be 1 to " +
                     std::to_string(kMaxReductionNeighbours));
  if (options.targetPoints == 0 && !(options.keepFraction > 0 && options.keepFraction <= 1)) {
    std::ostringstream keep;  // 6 significant digits: 1.5, not 1.500000
    keep << options.keepFraction;
    throw InputError("keep = " + keep.str() + ": must be in (0, 1]");
  }
  if (options.rings == ReductionRings::Angle &&
      (options.k < kMinNeighbours || options.k > kMaxAngleRingNeighbours))
    throw InputError("k = " + std::to_string(options.k) + ": must be " +
                     std::to_string(kMinNeighbours) + " to " +
                     std::to_string(kMaxAngleRingNeighbours) + " with angle rings");
  validateMaxAngle(options.maxAngle);  // the rule of the Section 3 rings (neighbourhood.h)
}

const char* ringsName(ReductionRings rings) {
  return rings == ReductionRings::Angle ? "angle" : "nearest";
}

ReductionRings parseReductionRings(const std::string& name) {
  if (name == "angle") return ReductionRings::Angle;
  if (name == "nearest") return ReductionRings::Nearest;
  throw InputError("rings = " + name + ": must be angle or nearest");
}

}  // namespace pf::pointcloud
