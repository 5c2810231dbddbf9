#include "eval/geometric_metrics.h"

#include "eval/closest_point.h"
#include "pointcloud/io.h"
#include "pointcloud/progress.h"
#include "tests/eval/shapes.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>

namespace pf::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Double-precision geometry on unit-sized shapes.
constexpr double kExact = 1e-12;

// Brute force: the closest of a dense set of points of the triangle (barycentric grid) is
// never closer than the exact answer, and at most the grid's spacing farther.
TEST(ClosestPoint, TriangleAgreesWithADenseGrid) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr int kSteps = 200;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng)), p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const Eigen::Vector3d q = closestPointOnTriangle(p, a, b, c);
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; i + j <= kSteps; ++j) {
        const Eigen::Vector3d x =
            a + (b - a) * (double(i) / kSteps) + (c - a) * (double(j) / kSteps);
        best = std::min(best, (x - p).norm());
      }
    }
    const double spacing = std::max({(b - a).norm(), (c - a).norm()}) / kSteps;
    EXPECT_LE((q - p).norm(), best + kExact);
    EXPECT_GE((q - p).norm(), best - spacing);
  }
}

TEST(ClosestPoint, AnalyticRegionsAndDegenerateTriangles) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_NEAR(
      (closestPointOnTriangle({0.2, 0.2, 5}, a, b, c) - Eigen::Vector3d(0.2, 0.2, 0)).norm(), 0,
      kExact);
  EXPECT_NEAR((closestPointOnTriangle({-1, -1, 0}, a, b, c) - a).norm(), 0, kExact);
  EXPECT_NEAR((closestPointOnTriangle({1, 1, 0}, a, b, c) - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 0,
              kExact);
  // Collinear vertices: the closest point of the segment.
  EXPECT_NEAR((closestPointOnTriangle({0.5, 1, 0}, a, b, Eigen::Vector3d(0.5, 0, 0)) -
               Eigen::Vector3d(0.5, 0, 0))
                  .norm(),
              0, kExact);
  // All three coincide.
  EXPECT_NEAR((closestPointOnTriangle({1, 1, 1}, a, a, a) - a).norm(), 0, kExact);
}

TEST(ClosestPoint, MeshIndexAgreesWithBruteForce) {
  const auto mesh = test::uvSphere(1.0, 10, 20);
  const ClosestPointIndex index(mesh);
  EXPECT_TRUE(index.overFaces());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    double best = std::numeric_limits<double>::infinity();
    const auto& v = mesh.vertices.positions;
    for (const auto& f : mesh.faces) {
      best = std::min(best, (closestPointOnTriangle(p, v[f[0]], v[f[1]], v[f[2]]) - p).norm());
    }
    const ClosestHit hit = index.closest(p);
    EXPECT_NEAR(hit.distance, best, kExact);
    EXPECT_NEAR((hit.point - p).norm(), hit.distance, kExact);
    EXPECT_NEAR(hit.normal.norm(), 1.0, kExact);
  }
}

TEST(ClosestPoint, PointIndexAgreesWithBruteForce) {
  const auto cloud = test::sphere(500, 1.0, Eigen::Vector3d::Zero(), 9, true);
  const ClosestPointIndex index(cloud);
  EXPECT_FALSE(index.overFaces());
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : cloud.positions) best = std::min(best, (q - p).norm());
    EXPECT_NEAR(index.closest(p).distance, best, kExact);
  }
  pointcloud::PointCloud one;
  one.positions = {{1, 2, 3}};
  EXPECT_TRUE(std::isinf(ClosestPointIndex(one).nearestOther(0)));
  EXPECT_THROW(ClosestPointIndex(pointcloud::PointCloud{}), InputError);
  EXPECT_THROW(ClosestPointIndex(pointcloud::TriangleMesh{}), InputError);
}

TEST(Sampling, AreaUniform) {
  // Two triangles of areas 1 and 3: a quarter of the samples on the first.
  pointcloud::TriangleMesh mesh;
  mesh.vertices.positions = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {10, 0, 0}, {16, 0, 0}, {10, 1, 0}};
  mesh.faces = {{0, 1, 2}, {3, 4, 5}};
  const std::size_t n = 40000;
  const auto samples = sampleSurface(mesh, n, 11);
  ASSERT_EQ(samples.size(), n);
  std::size_t first = 0;
  for (const auto& p : samples.positions) first += p.x() < 5.0;
  // Binomial standard deviation sqrt(n p (1 - p)); 5 of them.
  const double sd = std::sqrt(n * 0.25 * 0.75);
  EXPECT_NEAR(double(first), 0.25 * n, 5.0 * sd);
  // Inside the triangles, with their normal; repeatable.
  for (const auto& p : samples.positions) EXPECT_NEAR(p.z(), 0.0, kExact);
  EXPECT_EQ(sampleSurface(mesh, 10, 11).positions, sampleSurface(mesh, 10, 11).positions);
  pointcloud::TriangleMesh flat;
  flat.vertices.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  EXPECT_THROW(sampleSurface(flat, 10), InputError);
}

// The UV sphere used as "the sphere": fine enough that its faces are within
// uvSphereChordError (about 5e-5 here) of the true sphere.
constexpr int kRings = 180, kSegments = 360;

TEST(GeometricMetrics, ChamferOfAnOffsetSphereIsTheOffset) {
  const auto reference = test::uvSphere(1.0, kRings, kSegments);
  const auto candidate = test::uvSphere(1.02, kRings, kSegments);
  const double chord = test::uvSphereChordError(1.02, kRings, kSegments);
  GeometricOptions o;
  o.samples = 50000;
  const auto m = compareGeometry(reference, candidate, o);
  EXPECT_NEAR(m.chamfer, 0.02, 2.0 * chord);
  EXPECT_NEAR(m.hausdorff, 0.02, 2.0 * chord);
  // The offset is 0.02 / (2 sqrt 3) = 0.58 % of the diagonal: beyond the 0.5 % threshold.
  EXPECT_EQ(m.fscore, 0.0);
  ASSERT_TRUE(m.normalConsistency);
  EXPECT_GT(*m.normalConsistency, 0.999);
}

TEST(GeometricMetrics, ChamferOfASphereSamplingMatchesTheAnalyticValue) {
  // n points uniform on the unit sphere against the sphere. Candidate to reference: 0 (up to
  // the mesh's chord error). Reference to candidate: the mean distance from a surface point to
  // the nearest of n uniform points; for a Poisson process of density lambda = n / (4 pi) it
  // is 1 / (2 sqrt(lambda)) (the mean of a Rayleigh distance). Chamfer = half of that.
  const std::size_t n = 20000;
  const auto cloud = test::sphere(n, 1.0, Eigen::Vector3d::Zero(), 17, false);
  pointcloud::TriangleMesh candidate;
  candidate.vertices = cloud;
  const auto reference = test::uvSphere(1.0, kRings, kSegments);
  GeometricOptions o;
  o.samples = 100000;
  const auto m = compareGeometry(reference, candidate, o);
  const double lambda = n / (4.0 * kPi);
  const double expected = 0.5 * (1.0 / (2.0 * std::sqrt(lambda)));
  // A fixed sampling of n points deviates from the process mean by O(1 / sqrt(n)) relative
  // (0.7 %); the binomial vs Poisson and curvature effects are far smaller.
  constexpr double kStatistical = 0.03;
  EXPECT_NEAR(m.chamfer, expected, kStatistical * expected);
  EXPECT_LT(m.candidateToReferenceMean, test::uvSphereChordError(1.0, kRings, kSegments));
  EXPECT_FALSE(m.normalConsistency);  // the cloud has no normals
  ASSERT_EQ(m.vertexDistances.size(), n);
}

TEST(GeometricMetrics, AMeshAgainstItselfIsPerfectAndAMovedCopyIsWorse) {
  const auto reference = test::uvSphere(1.0, 40, 80);
  GeometricOptions o;
  o.samples = 20000;
  const auto self = compareGeometry(reference, reference, o);
  // Samples lie on the faces they were drawn from: distance zero up to rounding.
  constexpr double kOnSurface = 1e-12;
  EXPECT_LT(self.chamfer, kOnSurface);
  EXPECT_LT(self.hausdorff, kOnSurface);
  EXPECT_EQ(self.fscore, 1.0);
  for (double d : self.vertexDistances) EXPECT_LT(d, kOnSurface);
  const double diagonal = pointcloud::boundingBox(reference.vertices.positions).diagonal().norm();
  const auto moved = compareGeometry(
      reference, test::translated(reference, Eigen::Vector3d(0.01 * diagonal, 0, 0)), o);
  EXPECT_GT(moved.chamfer, 100 * kOnSurface);
  EXPECT_GT(moved.hausdorff, 0.5 * 0.01 * diagonal);
  EXPECT_LT(moved.fscore, 1.0);
}

TEST(GeometricMetrics, RejectsBadInput) {
  const auto reference = test::uvSphere(1.0, 8, 16);
  pointcloud::TriangleMesh empty;
  EXPECT_THROW(compareGeometry(reference, empty), InputError);
  pointcloud::TriangleMesh cloudOnly;
  cloudOnly.vertices.positions = {{0, 0, 0}};
  EXPECT_THROW(compareGeometry(cloudOnly, reference), InputError);
  pointcloud::TriangleMesh nan;
  nan.vertices.positions = {{std::numeric_limits<double>::quiet_NaN(), 0, 0}};
  EXPECT_THROW(compareGeometry(reference, nan), InputError);
  // One point is a valid candidate.
  const auto one = compareGeometry(reference, cloudOnly, [] {
    GeometricOptions o;
    o.samples = 1000;
    return o;
  }());
  // The centre is at most the chord error nearer to the coarse faces than to the sphere.
  EXPECT_NEAR(one.vertexDistances[0], 1.0, test::uvSphereChordError(1.0, 8, 16));
}

TEST(GeometricMetrics, DistancesOfPointsOffAPlaneAreTheirHeights) {
  const auto plane = test::square(10.0);
  std::vector<Eigen::Vector3d> points = {{0, 0, 0.5}, {1, 2, -0.25}, {0, 0, 0}, {0, 0, 0}};
  const auto d = distancesToMesh(points, plane);
  EXPECT_NEAR(d[0], 0.5, kExact);
  EXPECT_NEAR(d[1], 0.25, kExact);
  EXPECT_NEAR(d[2], 0.0, kExact);
  EXPECT_NEAR(d[3], 0.0, kExact);  // duplicates
}

TEST(GeometricMetrics, DistanceCloudRoundTripsThroughPly) {
  test::TempDir dir;
  auto cloud = test::sphere(100, 1.0, Eigen::Vector3d::Zero(), 3, false);
  std::vector<double> distances(cloud.size());
  for (std::size_t i = 0; i < distances.size(); ++i) distances[i] = 0.001 * i;
  pointcloud::writePly(dir / "d.ply", distanceCloud(cloud, distances));
  const auto back = pointcloud::readPointCloud(dir / "d.ply");
  const auto* field = back.scalar("distance");
  ASSERT_NE(field, nullptr);
  EXPECT_EQ(field->plyType, "float");
  ASSERT_EQ(field->values.size(), distances.size());
  for (std::size_t i = 0; i < distances.size(); ++i) {
    EXPECT_NEAR(field->values[i], distances[i], 1e-7 * (1 + distances[i]));  // float
  }
  EXPECT_TRUE(back.hasColors());
  EXPECT_THROW(distanceCloud(cloud, {1.0}), InputError);
  const cv::Mat histogram = distanceHistogram(distances);
  EXPECT_EQ(histogram.type(), CV_8UC3);
}

// CloudCompare as an oracle: its cloud-to-mesh distances on the same files.
TEST(GeometricMetrics, DistancesAgreeWithCloudCompare) {
  if (std::system("command -v CloudCompare > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "CloudCompare is not on PATH";
  }
  test::TempDir dir;
  const auto mesh = test::uvSphere(1.0, 30, 60);
  auto points = test::sphere(2000, 1.0, Eigen::Vector3d::Zero(), 21, false);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> scale(0.8, 1.2);
  for (auto& p : points.positions) p *= scale(rng);
  pointcloud::writePly(dir / "mesh.ply", mesh);
  const auto ours = distancesToMesh(points.positions, mesh);
  pointcloud::writePly(dir / "cloud.ply", distanceCloud(points, ours));
  const std::string command =
      "cd '" + dir.path().string() +
      "' && QT_QPA_PLATFORM=offscreen CloudCompare -SILENT "
      "-AUTO_SAVE OFF -O cloud.ply -O mesh.ply -C2M_DIST -C_EXPORT_FMT PLY -SAVE_CLOUDS FILE "
      "c2m.ply > cc.log 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "CloudCompare failed, see cc.log";
  const auto theirs = pointcloud::readPointCloud(dir / "c2m.ply");
  const auto* field = theirs.scalar("scalar_C2M_signed_distances");
  ASSERT_NE(field, nullptr);
  ASSERT_EQ(field->values.size(), ours.size());
  // The PLY stores positions as float: distances agree to float precision of unit values.
  constexpr double kFloat = 1e-5;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    EXPECT_NEAR(std::abs(field->values[i]), ours[i], kFloat) << "point " << i;
  }
  // Our distance file opens in CloudCompare with the distances as a scalar field.
  const std::string reload =
      "cd '" + dir.path().string() +
      "' && QT_QPA_PLATFORM=offscreen CloudCompare -SILENT -AUTO_SAVE OFF "
      "-O cloud.ply -C_EXPORT_FMT PLY -SAVE_CLOUDS FILE reloaded.ply > cc2.log 2>&1";
  ASSERT_EQ(std::system(reload.c_str()), 0);
  const auto reloaded = pointcloud::readPointCloud(dir / "reloaded.ply");
  const pointcloud::ScalarField* sf = nullptr;
  for (const auto& s : reloaded.scalars) {
    if (s.name.find("distance") != std::string::npos) sf = &s;
  }
  ASSERT_NE(sf, nullptr) << "CloudCompare did not keep a distance scalar field";
  for (std::size_t i = 0; i < ours.size(); ++i) EXPECT_NEAR(sf->values[i], ours[i], kFloat);
}

TEST(GeometricMetrics, NormalAnglesOfATiltedSquareAreItsTilt) {
  const auto reference = test::square(4.0);
  auto tilted = test::square(2.0, 0.5);
  constexpr double kTiltDeg = 10.0;
  const Eigen::AngleAxisd turn(kTiltDeg * kPi / 180.0, Eigen::Vector3d::UnitX());
  for (auto& p : tilted.vertices.positions) p = turn * p;
  GeometricOptions o;
  o.samples = 2000;
  // Sample normals are stored as floats: a few 1e-8 rad, i.e. some 1e-6 degrees.
  constexpr double kFloatNormalDeg = 1e-5;
  const auto m = compareGeometry(reference, tilted, o);
  ASSERT_TRUE(m.normalAngleMeanDeg.has_value());
  // Every sample of the tilted face has the reference plane's normal at its closest point.
  EXPECT_NEAR(*m.normalAngleMeanDeg, kTiltDeg, kFloatNormalDeg);
  EXPECT_NEAR(*m.normalAngleP95Deg, kTiltDeg, kFloatNormalDeg);
  // Without orientation: the same faces wound the other way are as good.
  for (auto& f : tilted.faces) std::swap(f[1], f[2]);
  EXPECT_NEAR(*compareGeometry(reference, tilted, o).normalAngleMeanDeg, kTiltDeg, kFloatNormalDeg);
}

TEST(GeometricMetrics, NormalAnglesAreLeftOutForPointsWithoutNormals) {
  const auto reference = test::square(4.0);
  pointcloud::TriangleMesh points;
  points.vertices.positions = {{0, 0, 0.1}, {0.5, 0.5, 0.2}};
  const auto m = compareGeometry(reference, points);
  EXPECT_FALSE(m.normalAngleMeanDeg.has_value());
  EXPECT_FALSE(m.normalAngleP95Deg.has_value());
}

}  // namespace
}  // namespace pf::eval
