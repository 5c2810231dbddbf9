// Tests of pointcloud/angle.h: polarAngle against std::atan2.

#include "pointcloud/angle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pf::pointcloud {
namespace {

// Two units in the last place of pi, the largest magnitude the angle takes.
const double kTwoUlps = 2 * (std::nextafter(M_PI, 4.0) - M_PI);

TEST(PolarAngle, AgreesWithAtan2EverywhereWithinTwoUlps) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_real_distribution<double> e(-30, 30);
  double worst = 0;
  for (int i = 0; i < 2'000'000; ++i) {
    // Directions at all scales, and near the table's seams, the axes and the diagonals.
    const double s = std::pow(10.0, e(rng));
    double x = u(rng) * s, y = u(rng) * s;
    if (i % 4 == 1) y = x * (1 + 1e-9 * u(rng));
    if (i % 4 == 2) y = x * std::tan(M_PI / 24 * (1 + 2 * (i % 3))) * (1 + 1e-12 * u(rng));
    if (i % 4 == 3) y = x * 1e-13 * u(rng);
    if (x == 0 && y == 0) continue;
    const double d = std::abs(polarAngle(y, x) - std::atan2(y, x));
    worst = std::max(worst, d);
    ASSERT_LE(d, kTwoUlps) << "x = " << x << ", y = " << y;
  }
  RecordProperty("worst_ulps", std::to_string(worst / (kTwoUlps / 2)));
}

TEST(PolarAngle, IsExactOnTheAxesAndDiagonals) {
  for (const double s : {1e-300, 1e-8, 1.0, 3.5, 1e12, 1e300}) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        if (dx == 0 && dy == 0) continue;
        EXPECT_EQ(polarAngle(dy * s, dx * s), std::atan2(dy * s, dx * s)) << dx << " " << dy;
      }
  }
  EXPECT_EQ(polarAngle(0.0, -2.0), M_PI);
  EXPECT_EQ(polarAngle(-0.0, -2.0), M_PI);  // (-pi, pi]: the negative x axis is +pi
}

}  // namespace
}  // namespace pf::pointcloud
