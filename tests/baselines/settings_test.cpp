// Tests of the two settings of baselines/reconstruction.h (optionsFor): the libraries' defaults
// and the matched resolution, what each method does at them, and the accounts of its seconds
// (the library's own calls apart from conversion, spacing, normals and clean-up).

#include "baselines/reconstruction.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <string>

namespace pf::baselines {
namespace {

using pointcloud::PointCloud;

// As in reconstruction_test.cpp: every method runs on it in about a second.
constexpr std::size_t kSpherePoints = 3000;
// The matched alpha rule's share of points on the shape (cgal_alpha.cpp).
constexpr double kCoveredShare = 0.99;

// The accounts of ReconstructionResult::seconds that are not the method's own steps.
const std::set<std::string> kAccounts = {"library", "conversion", "spacing", "normals", "cleanup"};

PointCloud sphereCloud() {
  return test::sphere(kSpherePoints, 1.0, Eigen::Vector3d::Zero(), 7, true);
}

// Points on a sphere are cospherical: every Delaunay cell has the sphere's circumradius, so the
// alpha shape jumps from nothing to the hull. A torus has cells of every size, as scans do.
PointCloud torusCloud() {
  return test::torus(kSpherePoints, 1.0, 0.4, 7);
}

TEST(Settings, NamesRoundTripAndUnknownNamesAreRefused) {
  for (Settings s : {Settings::Defaults, Settings::Matched})
    EXPECT_EQ(parseSettings(settingsName(s)), s);
  EXPECT_THROW(parseSettings("default"), InputError);
  EXPECT_EQ(optionsFor(Settings::Defaults).settings, Settings::Defaults);
  EXPECT_EQ(optionsFor(Settings::Matched).settings, Settings::Matched);
}

// Every method's steps are library calls (summed into "library"); the conversions to and from
// the library's types are one account of their own; both are there at both settings.
TEST(Settings, TheLibraryIsChargedOnlyForItsOwnCalls) {
  const PointCloud cloud = sphereCloud();
  for (Method method : allMethods()) {
    if (method == Method::Open3dTsdf) continue;  // range images: Tsdf tests
    for (Settings settings : {Settings::Defaults, Settings::Matched}) {
      SCOPED_TRACE(methodName(method) + " " + settingsName(settings));
      const ReconstructionResult r = reconstruct(cloud, method, optionsFor(settings));
      EXPECT_EQ(r.choices.at("settings"), settingsName(settings));
      ASSERT_TRUE(r.seconds.count("library"));
      ASSERT_TRUE(r.seconds.count("conversion"));
      ASSERT_TRUE(r.seconds.count("cleanup"));
      ASSERT_TRUE(r.seconds.count("spacing"));
      double steps = 0;
      for (const auto& [step, seconds] : r.seconds)
        if (!kAccounts.count(step)) steps += seconds;
      EXPECT_GT(r.seconds.at("library"), 0);
      // The same additions in another order: equal up to rounding.
      EXPECT_NEAR(r.seconds.at("library"), steps, 1e-9 * (1 + steps));
    }
  }
}

TEST(Alpha, DefaultsAreCgalsOptimalAlphaWithOneSolidComponent) {
  const ReconstructionResult r =
      reconstruct(torusCloud(), Method::CgalAlpha, optionsFor(Settings::Defaults));
  EXPECT_EQ(r.parameters.at("alpha_solid_components"), 1.0);
  EXPECT_EQ(r.parameters.at("alpha_points_on_shape"), 1.0);
  EXPECT_NE(r.choices.at("alpha_source").find("find_optimal_alpha"), std::string::npos);
}

// The matched alpha is the smallest whole multiple of the spacing with 99 % of the points on
// the shape: it has them, and one multiple less has not.
TEST(Alpha, MatchedIsTheSmallestCoveringMultipleOfTheSpacing) {
  const PointCloud cloud = torusCloud();
  const ReconstructionResult r = reconstruct(cloud, Method::CgalAlpha);
  const double s = r.parameters.at("spacing");
  const double m = r.parameters.at("alpha_radius_spacings");
  EXPECT_NEAR(m, std::round(m), 1e-9);
  EXPECT_GE(r.parameters.at("alpha_points_on_shape"), kCoveredShare);
  if (std::round(m) > 1) {
    ReconstructionOptions less;
    less.alphaRadius = (std::round(m) - 1) * s;
    const ReconstructionResult smaller = reconstruct(cloud, Method::CgalAlpha, less);
    EXPECT_LT(smaller.parameters.at("alpha_points_on_shape"), kCoveredShare);
  }
}

// A few stray points far from the surface decide CGAL's find_alpha_solid (every point on the
// shape) but not the matched rule, which leaves out the 1 % least covered.
TEST(Alpha, MatchedIgnoresAFewStrayPoints) {
  PointCloud cloud = torusCloud();
  const double clean = reconstruct(cloud, Method::CgalAlpha).parameters.at("alpha_radius_spacings");
  std::mt19937 random(5);
  std::uniform_real_distribution<double> across(-1.4, 1.4);
  // 0.33 % of the points, 1.6 radii above or below the tube: a cell reaching one has a
  // circumradius of 0.8 at least, over twice the matched radius.
  constexpr int kStray = 10;
  for (int i = 0; i < kStray; ++i) {
    cloud.positions.emplace_back(across(random), across(random), i % 2 ? 2.0 : -2.0);
    if (cloud.hasNormals()) cloud.normals.emplace_back(0.0f, 0.0f, 1.0f);
  }
  const ReconstructionResult r = reconstruct(cloud, Method::CgalAlpha);
  EXPECT_EQ(r.parameters.at("alpha_radius_spacings"), clean);
  EXPECT_GT(r.parameters.at("alpha_solid_spacings"), 2 * clean);
}

TEST(Poisson, DefaultsMeasureCgalsCriteriaInItsAverageSpacingAndAreCoarser) {
  const PointCloud cloud = sphereCloud();
  const ReconstructionResult defaults =
      reconstruct(cloud, Method::CgalPoisson, optionsFor(Settings::Defaults));
  const ReconstructionResult matched = reconstruct(cloud, Method::CgalPoisson);
  EXPECT_EQ(defaults.parameters.at("poisson_criteria_unit"),
            defaults.parameters.at("poisson_average_spacing"));
  EXPECT_EQ(defaults.parameters.at("poisson_radius_spacings"), 30.0);
  EXPECT_EQ(defaults.parameters.at("poisson_distance_spacings"), 0.375);
  EXPECT_EQ(matched.parameters.at("poisson_criteria_unit"), matched.parameters.at("spacing"));
  EXPECT_LT(defaults.mesh.faces.size(), matched.mesh.faces.size());
}

TEST(Hoppe, DefaultsArePclsGridOfThirtyTwoNodes) {
  const ReconstructionResult r =
      reconstruct(sphereCloud(), Method::PclHoppe, optionsFor(Settings::Defaults));
  for (const char* axis : {"hoppe_grid_x", "hoppe_grid_y", "hoppe_grid_z"})
    EXPECT_EQ(r.parameters.at(axis), 32.0);
  EXPECT_EQ(r.parameters.at("hoppe_extend_grid"), 0.0);
  EXPECT_FALSE(r.mesh.faces.empty());
}

}  // namespace
}  // namespace pf::baselines
