#pragma once
// The polar angle of a direction in the plane, as std::atan2 gives it, at a third of its time.

#include <cmath>

namespace pf::pointcloud {

/// atan2(y, x) in (-pi, pi], within 2 ulps of std::atan2 (tests/pointcloud/angle_test.cpp) and
/// exactly its value on the axes and the diagonals (0, +-pi/4, +-pi/2, +-3pi/4, pi), for
/// finite (x, y) not both zero. y = -0 counts as 0 (angle pi, not -pi, on the negative x axis).
///
/// Why by hand: the neighbourhood rings take some 10 angles per point, and glibc's atan2 was 8 %
/// of the whole 10^6-point fan pipeline (perf). Here: fold into the first octant, t = min/max
/// in [0, 1]; move t to the nearest of the angles 0, pi/12, pi/6, pi/4 by the tangent
/// subtraction formula, which leaves |u| <= tan(pi/24) = 0.1317; then ten terms of the Taylor
/// series of atan(u) (the first term left out is below 1e-17 of u). No branch but the table.
inline double polarAngle(double y, double x) {
  // tan(j pi / 12) and j pi / 12, j = 0..3, to the nearest double.
  static constexpr double kTan[4] = {0.0, 0.26794919243112270647, 0.57735026918962576451, 1.0};
  static constexpr double kAngle[4] = {0.0, 0.26179938779914943654, 0.52359877559829887308,
                                       0.78539816339744830962};
  constexpr double kHalfPi = 1.5707963267948966192, kPi = 3.1415926535897932385;
  const double ax = std::abs(x), ay = std::abs(y);
  const bool steep = ay > ax;
  const double t = steep ? ax / ay : ay / ax;
  // The nearest table angle: boundaries at tan(pi/24), tan(pi/8), tan(5 pi/24).
  const int j =
      (t > 0.13165249758739585347) + (t > 0.41421356237309504880) + (t > 0.76732698797895818263);
  const double c = kTan[j];
  const double u = j == 0 ? t : (t - c) / (1.0 + t * c);
  const double z = u * u;
  // atan(u) = u (1 - z/3 + z^2/5 - ... - z^9/19), Horner from the smallest term.
  double p = -1.0 / 19;
  p = p * z + 1.0 / 17;
  p = p * z - 1.0 / 15;
  p = p * z + 1.0 / 13;
  p = p * z - 1.0 / 11;
  p = p * z + 1.0 / 9;
  p = p * z - 1.0 / 7;
  p = p * z + 1.0 / 5;
  p = p * z - 1.0 / 3;
  double a = kAngle[j] + (u + u * (p * z));
  if (steep) a = kHalfPi - a;
  if (x < 0) a = kPi - a;
  return y < 0 ? -a : a;
}

}  // namespace pf::pointcloud
