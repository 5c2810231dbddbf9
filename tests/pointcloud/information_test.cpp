// pointcloud/information.h: the information-content terms of Section 5.1 on hand-built
// neighbourhoods, their invariances, and the --weights syntax.

#include "pointcloud/information.h"

#include "pointcloud/progress.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace pf::pointcloud {
namespace {

// Sums of a few squares of O(1) numbers: exact to a few ulps.
constexpr double kExact = 1e-12;

std::vector<Eigen::Vector3d> squareRing(double h) {
  return {{h, 0, 0}, {0, h, 0}, {-h, 0, 0}, {0, -h, 0}};
}

TEST(InformationTerms, PlanarRingHasOnlyTheDistanceTerm) {
  const double h = 0.5;
  const auto ring = squareRing(h);
  const std::vector<Eigen::Vector3d> normals(4, Eigen::Vector3d::UnitZ());
  const auto t = informationTerms(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), ring, normals);
  EXPECT_NEAR(t.d, 4 * h * h, kExact);  // M_d = sum |d_j|^2
  EXPECT_NEAR(t.p, 0, kExact);
  EXPECT_NEAR(t.c, 0, kExact);
  EXPECT_NEAR(t.u, 0, kExact);
  EXPECT_EQ(t.colour, 0);
}

TEST(InformationTerms, NonPlanarityIsTheSumOfSquaredHeights) {
  std::vector<Eigen::Vector3d> ring = {{1, 0, 0.1}, {0, 1, -0.2}, {-1, 0, 0.3}, {0, -1, 0}};
  const std::vector<Eigen::Vector3d> normals(4, Eigen::Vector3d::UnitZ());
  const auto t = informationTerms(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), ring, normals);
  EXPECT_NEAR(t.p, 0.01 + 0.04 + 0.09, kExact);
  EXPECT_NEAR(t.d, 4 + 0.14, kExact);
  // M_u = sum ((n + n_j) . d_j)^2 = sum (2 z_j)^2 when the normals agree.
  EXPECT_NEAR(t.u, 4 * 0.14, kExact);
}

TEST(InformationTerms, NormalChangeIsWeightedByTheMeanSquaredDistance) {
  const double theta = 0.3;
  const auto ring = squareRing(2.0);
  std::vector<Eigen::Vector3d> normals;
  for (int j = 0; j < 4; ++j)
    normals.push_back(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()) *
                      Eigen::Vector3d::UnitZ());
  const auto t = informationTerms(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), ring, normals);
  const double dbar = 4.0;  // every |d_j|^2 = 4
  EXPECT_NEAR(t.c, 4 * (2 - 2 * std::cos(theta)) * dbar, kExact);
}

TEST(InformationTerms, DoNotDependOnTheSignsOfPlaneNormals) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> ring, normals;
  for (int j = 0; j < 8; ++j) {
    ring.emplace_back(g(rng), g(rng), 0.3 * g(rng));
    normals.push_back(Eigen::Vector3d(0.2 * g(rng), 0.2 * g(rng), 1).normalized());
  }
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, -0.1, 1).normalized();
  const auto a = informationTerms(Eigen::Vector3d::Zero(), n, ring, normals);
  auto flipped = normals;
  for (std::size_t j = 0; j < flipped.size(); j += 2) flipped[j] = -flipped[j];
  const auto b = informationTerms(Eigen::Vector3d::Zero(), -n, ring, flipped);
  EXPECT_NEAR(a.c, b.c, kExact * a.c);
  EXPECT_NEAR(a.u, b.u, kExact * a.u);
  EXPECT_NEAR(a.p, b.p, kExact * a.p);
}

TEST(InformationTerms, ScaleUniformlyAndIgnoreRigidMotions) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  const Eigen::Vector3d p(0.1, 0.2, 0.3);
  std::vector<Eigen::Vector3d> ring, normals;
  std::vector<Eigen::Vector3f> colours;
  for (int j = 0; j < 8; ++j) {
    ring.push_back(p + Eigen::Vector3d(g(rng), g(rng), 0.3 * g(rng)));
    normals.push_back(Eigen::Vector3d(0.2 * g(rng), 0.2 * g(rng), 1).normalized());
    colours.emplace_back(float(j % 2), 0.5f, float(j) / 8.0f);
  }
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, -0.1, 1).normalized();
  const Eigen::Vector3f c(0.2f, 0.4f, 0.6f);
  const auto a = informationTerms(p, n, ring, normals, &c, &colours);
  const double s = 3.7;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(100, -50, 7);
  std::vector<Eigen::Vector3d> ring2, normals2;
  for (int j = 0; j < 8; ++j) {
    ring2.push_back(s * (R * ring[j]) + t);
    normals2.push_back(R * normals[j]);
  }
  const auto b = informationTerms(s * (R * p) + t, R * n, ring2, normals2, &c, &colours);
  // Coordinates near 100 carry 1e-14 relative rounding, squared terms a little more.
  constexpr double kRelative = 1e-10;
  EXPECT_NEAR(b.d, s * s * a.d, kRelative * b.d);
  EXPECT_NEAR(b.p, s * s * a.p, kRelative * b.d);
  EXPECT_NEAR(b.c, s * s * a.c, kRelative * b.d);
  EXPECT_NEAR(b.u, s * s * a.u, kRelative * b.d);
  EXPECT_NEAR(b.colour, s * s * a.colour, kRelative * b.d);
}

TEST(InformationTerms, ColourTermCountsColourDifferences) {
  const auto ring = squareRing(1.0);
  const std::vector<Eigen::Vector3d> normals(4, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3f red(1, 0, 0), blue(0, 0, 1);
  const std::vector<Eigen::Vector3f> colours = {red, red, blue, blue};
  const auto t = informationTerms(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), ring, normals,
                                  &red, &colours);
  EXPECT_NEAR(t.colour, 2 * 2.0 * 1.0, 1e-6);  // two neighbours at |red - blue|^2 = 2, dbar = 1
}

TEST(InformationTerms, NoNeighboursGiveZero) {
  const auto t = informationTerms(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), {}, {});
  EXPECT_EQ(t.total(InformationWeights{}), 0);
}

TEST(InformationTerms, TotalIsTheWeightedSum) {
  InformationTerms t;
  t.d = 1, t.p = 2, t.c = 3, t.u = 4, t.colour = 5;
  InformationWeights w{1, 10, 100, 1000, 10000};
  EXPECT_EQ(t.total(w), 1 + 20 + 300 + 4000 + 50000);
}

TEST(ParseInformationWeights, GivenKeysOnlyAndDefaults) {
  const auto all = parseInformationWeights("");
  EXPECT_EQ(all.d, 1);
  EXPECT_EQ(all.colour, 1);
  const auto d = parseInformationWeights("d=1");
  EXPECT_EQ(d.d, 1);
  EXPECT_EQ(d.p, 0);
  EXPECT_EQ(d.c, 0);
  EXPECT_EQ(d.u, 0);
  EXPECT_EQ(d.colour, 0);
  const auto w = parseInformationWeights("d=1, p=2.5,c=0,u=3,color=4");
  EXPECT_EQ(w.p, 2.5);
  EXPECT_EQ(w.u, 3);
  EXPECT_EQ(w.colour, 4);
}

TEST(ParseInformationWeights, BadTextIsAnInputError) {
  EXPECT_THROW(parseInformationWeights("x=1"), InputError);
  EXPECT_THROW(parseInformationWeights("d=abc"), InputError);
  EXPECT_THROW(parseInformationWeights("d=-1"), InputError);
  EXPECT_THROW(parseInformationWeights("d"), InputError);
  EXPECT_THROW(parseInformationWeights("d=0,p=0"), InputError);
  EXPECT_THROW(parseInformationWeights("d=nan"), InputError);
}

TEST(LeastSquaresNormal, PlaneCollinearAndDegenerate) {
  const Eigen::Vector3d c(1e6, 2e6, 3);  // far from the origin: centred computation
  std::vector<Eigen::Vector3d> pts = {c + Eigen::Vector3d(1, 0, 0), c + Eigen::Vector3d(0, 1, 0),
                                      c + Eigen::Vector3d(-1, 0.5, 0),
                                      c + Eigen::Vector3d(0, -2, 0)};
  constexpr double kNormalTolerance = 1e-9;
  EXPECT_NEAR(std::abs(leastSquaresNormal(c, pts).z()), 1.0, kNormalTolerance);
  std::vector<Eigen::Vector3d> line = {c + Eigen::Vector3d(1, 1, 1), c + Eigen::Vector3d(2, 2, 2)};
  const Eigen::Vector3d nl = leastSquaresNormal(c, line);
  EXPECT_NEAR(nl.norm(), 1.0, kNormalTolerance);
  EXPECT_NEAR(nl.dot(Eigen::Vector3d(1, 1, 1).normalized()), 0.0, 1e-6);
  EXPECT_EQ(leastSquaresNormal(c, {}), Eigen::Vector3d::UnitZ());
  EXPECT_EQ(leastSquaresNormal(c, {c, c}), Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d n1 = leastSquaresNormal(c, {c + Eigen::Vector3d(0, 0, 1)});
  EXPECT_NEAR(n1.z(), 0.0, kNormalTolerance);
}

}  // namespace
}  // namespace pf::pointcloud
