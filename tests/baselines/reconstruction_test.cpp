// Tests of baselines/reconstruction.h: every method on analytic shapes (a sampled sphere, range
// images of a sphere), on the Stanford bunny against its reference mesh, and on inputs it must
// refuse.

#include "baselines/reconstruction.h"

#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <utility>

namespace pf::baselines {
namespace {

using pointcloud::PointCloud;
using pointcloud::TriangleMesh;

constexpr double kRadius = 1.0;
// Points on the sphere: small enough that every method runs in about a second, dense enough
// that the surface is well sampled (median spacing ~0.03 of the radius).
constexpr std::size_t kSpherePoints = 3000;
// Vertices that are input points lie on the sphere up to rounding.
constexpr double kRoundingTolerance = 1e-9;
// Vertices that methods compute (Poisson's mesher: within 0.25 spacing of its implicit
// surface, which itself smooths by about one spacing; Hoppe's marching cubes: within a
// 1.5-spacing voxel of the tangent planes): one spacing from the sphere.
constexpr double kComputedVertexSpacings = 1.0;
// A face centroid lies inside the sphere by its sag, edge^2 / (6 r) at most: with edges up to
// pcl-gp3's search radius, 4 spacings, that is ~0.003 r, about 0.1 spacing; one spacing also
// covers the computed vertices.
constexpr double kCentroidSpacings = 1.0;
// Of probe directions spread over the sphere, this share must find a mesh vertex within
// kCoverageSpacings: a method that covers only part of the sphere fails.
constexpr double kCoverageShare = 0.95;
constexpr double kCoverageSpacings = 3.0;
// Share of faces whose normal points away from the centre (outward orientation); a few faces
// may be slivers whose normal is meaningless.
constexpr double kOutwardShare = 0.97;

struct SphereError {
  double vertex = 0;    // max | |v| - r |
  double centroid = 0;  // max | |centroid| - r |
  double outward = 0;   // share of faces with normal . centroid > 0
};

SphereError sphereError(const TriangleMesh& mesh, double radius) {
  SphereError e;
  for (const auto& v : mesh.vertices.positions)
    e.vertex = std::max(e.vertex, std::abs(v.norm() - radius));
  std::size_t outward = 0;
  for (const auto& f : mesh.faces) {
    const auto& p = mesh.vertices.positions;
    const Eigen::Vector3d c = (p[f[0]] + p[f[1]] + p[f[2]]) / 3.0;
    e.centroid = std::max(e.centroid, std::abs(c.norm() - radius));
    if ((p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]).dot(c) > 0) ++outward;
  }
  e.outward = mesh.faces.empty() ? 0 : double(outward) / double(mesh.faces.size());
  return e;
}

// Every undirected edge used by exactly two faces, running opposite ways in them.
bool isClosedAndConsistent(const TriangleMesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& f : mesh.faces) {
    for (int j = 0; j < 3; ++j) ++directed[{f[j], f[(j + 1) % 3]}];
  }
  for (const auto& [edge, count] : directed) {
    if (count != 1) return false;
    const auto opposite = directed.find({edge.second, edge.first});
    if (opposite == directed.end() || opposite->second != 1) return false;
  }
  return !mesh.faces.empty();
}

double signedVolume(const TriangleMesh& mesh) {
  double v = 0;
  const auto& p = mesh.vertices.positions;
  for (const auto& f : mesh.faces) v += p[f[0]].dot(p[f[1]].cross(p[f[2]])) / 6.0;
  return v;
}

double coverage(const TriangleMesh& mesh, double radius, double distance) {
  const PointCloud probes = test::fibonacciSphere(500, radius);
  const pointcloud::KnnIndex index(mesh.vertices.positions);
  std::size_t hit = 0;
  for (const auto& q : probes.positions) {
    if (std::sqrt(index.nearest(q, 1).front().squaredDistance) <= distance) ++hit;
  }
  return double(hit) / double(probes.size());
}

bool vertexIsInput(Method m) {
  return m == Method::CgalDelaunay || m == Method::CgalAlpha || m == Method::PclGp3 ||
         m == Method::Open3dBpa;
}

class SphereTest : public ::testing::TestWithParam<Method> {};

TEST_P(SphereTest, SurfaceLiesOnTheSphereCoversItAndFacesOutward) {
  const Method method = GetParam();
  const PointCloud cloud = test::sphere(kSpherePoints, kRadius, Eigen::Vector3d::Zero(), 7, true);
  const ReconstructionResult result = reconstruct(cloud, method);
  const double s = result.parameters.at("spacing");
  ASSERT_GT(s, 0);
  ASSERT_FALSE(result.mesh.faces.empty());
  EXPECT_EQ(result.points, kSpherePoints);
  const SphereError e = sphereError(result.mesh, kRadius);
  EXPECT_LE(e.vertex, vertexIsInput(method) ? kRoundingTolerance : kComputedVertexSpacings * s);
  EXPECT_LE(e.centroid, kCentroidSpacings * s);
  EXPECT_GE(coverage(result.mesh, kRadius, kCoverageSpacings * s), kCoverageShare);
  EXPECT_GE(e.outward, kOutwardShare) << methodName(method);
  if (method == Method::CgalDelaunay) {
    EXPECT_GT(result.seconds.count("delaunay"), 0u);
  }
}

TEST_P(SphereTest, ComputesNormalsWhenTheInputHasNone) {
  const Method method = GetParam();
  if (!methodNeedsNormals(method)) GTEST_SKIP() << methodName(method) << " does not use normals";
  const PointCloud cloud = test::sphere(kSpherePoints, kRadius, Eigen::Vector3d::Zero(), 7, false);
  const ReconstructionResult result = reconstruct(cloud, method);
  EXPECT_EQ(result.choices.at("normals"), "computed, oriented by MST");
  EXPECT_GT(result.seconds.count("normals"), 0u);
  const SphereError e = sphereError(result.mesh, kRadius);
  EXPECT_GE(e.outward, kOutwardShare) << methodName(method);
}

INSTANTIATE_TEST_SUITE_P(AllPointMethods, SphereTest,
                         ::testing::Values(Method::CgalDelaunay, Method::CgalAlpha,
                                           Method::CgalPoisson, Method::PclGp3, Method::PclHoppe,
                                           Method::Open3dBpa),
                         [](const auto& info) {
                           std::string name = methodName(info.param);
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(Poisson, SphereIsClosedOutwardAndEnclosesItsVolume) {
  const PointCloud cloud = test::sphere(kSpherePoints, kRadius, Eigen::Vector3d::Zero(), 3, true);
  const ReconstructionResult result = reconstruct(cloud, Method::CgalPoisson);
  EXPECT_TRUE(isClosedAndConsistent(result.mesh));
  // The inscribed polyhedron loses the sag of its faces (~0.1 spacing of 1 radius): the volume
  // is 4/3 pi r^3 within a few percent.
  constexpr double kVolumeTolerance = 0.05;
  EXPECT_NEAR(signedVolume(result.mesh) / (4.0 / 3.0 * M_PI), 1.0, kVolumeTolerance);
}

TEST(Parameters, DerivedFromTheSpacingAndOverridable) {
  const PointCloud cloud = test::sphere(kSpherePoints, kRadius, Eigen::Vector3d::Zero(), 7, true);
  const auto derived = reconstruct(cloud, Method::PclGp3);
  const double s = derived.parameters.at("spacing");
  EXPECT_NEAR(derived.parameters.at("gp3_search_radius"),
              ReconstructionOptions{}.gp3RadiusSpacings * s, 1e-12);
  // The median nearest-neighbour distance of uniform random points on a sphere of area A is
  // about 0.47 sqrt(A / n) (Poisson process: sqrt(ln 2 / (pi n / A))); within 20 %.
  const double expected =
      std::sqrt(std::log(2.0) / (M_PI * kSpherePoints / (4 * M_PI * kRadius * kRadius)));
  EXPECT_NEAR(s / expected, 1.0, 0.2);

  ReconstructionOptions options;
  options.spacing = 0.05;
  options.gp3SearchRadius = 0.3;
  const auto given = reconstruct(cloud, Method::PclGp3, options);
  EXPECT_EQ(given.parameters.at("spacing"), 0.05);
  EXPECT_EQ(given.parameters.at("gp3_search_radius"), 0.3);
  EXPECT_EQ(given.choices.at("spacing"), "given");
}

// ---- open3d-tsdf on analytic range images of a sphere ----

// A camera at `center` looking at the origin, in pointfan's scanner frame (x right, y up,
// looking along -z): the scan -> world pose.
Eigen::Matrix4d lookAtOrigin(const Eigen::Vector3d& center) {
  const Eigen::Vector3d back = center.normalized();  // the camera's +z points away from the target
  const Eigen::Vector3d helper =
      std::abs(back.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d right = helper.cross(back).normalized();
  const Eigen::Vector3d up = back.cross(right);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.block<3, 1>(0, 0) = right;
  pose.block<3, 1>(0, 1) = up;
  pose.block<3, 1>(0, 2) = back;
  pose.block<3, 1>(0, 3) = center;
  return pose;
}

// The range image of the sphere of `radius` about the origin seen from `pose`: each pixel's
// ray (u, v) -> ((u - cx) / fx, -(v - cy) / fy, -1) intersected with the sphere exactly.
RangeScan sphereScan(const Eigen::Matrix4d& pose, double radius, int size, double focal) {
  RangeScan scan;
  pointcloud::PinholeIntrinsics k;
  k.width = k.height = size;
  k.fx = k.fy = focal;
  k.cx = k.cy = (size - 1) / 2.0;
  scan.intrinsics = k;
  scan.pose = pose;
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d centerInScanner = r.transpose() * (-pose.topRightCorner<3, 1>());
  pointcloud::RangeGrid grid;
  grid.rows = size;
  grid.cols = size;
  grid.pixelToPoint.assign(std::size_t(size) * size, -1);
  for (int row = 0; row < size; ++row) {
    const int v = size - 1 - row;  // grid row 0 is the image's bottom row
    for (int u = 0; u < size; ++u) {
      const Eigen::Vector3d d =
          Eigen::Vector3d((u - k.cx) / k.fx, -(v - k.cy) / k.fy, -1.0).normalized();
      const double b = d.dot(centerInScanner);
      const double disc = b * b - (centerInScanner.squaredNorm() - radius * radius);
      if (disc < 0) continue;
      const double t = b - std::sqrt(disc);
      grid.pixelToPoint[std::size_t(row) * size + u] = std::int64_t(scan.cloud.positions.size());
      scan.cloud.positions.push_back(t * d);
    }
  }
  scan.cloud.rangeGrid = grid;
  scan.name = "sphere";
  return scan;
}

std::vector<RangeScan> sphereScans() {
  // Fourteen views: along the axes and the diagonals. With the six axis views alone every point
  // is seen, but points near the diagonals only at 55 degrees from three views; the voxels
  // behind them then lie beyond the truncation along every ray and stay unobserved, which
  // leaves small holes there (as real scanning would).
  constexpr double kDistance = 3.0;
  constexpr int kSize = 72;
  constexpr double kFocal = 70.0;
  std::vector<RangeScan> scans;
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      c[axis] = sign * kDistance;
      scans.push_back(sphereScan(lookAtOrigin(c), kRadius, kSize, kFocal));
    }
  }
  for (double a : {1.0, -1.0}) {
    for (double b : {1.0, -1.0}) {
      for (double c : {1.0, -1.0}) {
        scans.push_back(sphereScan(lookAtOrigin(kDistance * Eigen::Vector3d(a, b, c).normalized()),
                                   kRadius, kSize, kFocal));
      }
    }
  }
  return scans;
}

TEST(Tsdf, RangeImagesOfASphereGiveAClosedSurfaceNearIt) {
  const auto scans = sphereScans();
  const ReconstructionResult result = reconstructFromRangeImages(scans);
  const double voxel = result.parameters.at("tsdf_voxel");
  EXPECT_TRUE(isClosedAndConsistent(result.mesh));
  const SphereError e = sphereError(result.mesh, kRadius);
  // Marching cubes on a truncated signed distance sampled at voxel corners: vertices within one
  // voxel of the surface (trilinear interpolation of a distance that is exact at the samples).
  EXPECT_LE(e.vertex, voxel);
  EXPECT_GE(e.outward, kOutwardShare);
  EXPECT_NEAR(signedVolume(result.mesh) / (4.0 / 3.0 * M_PI), 1.0, 0.05);
}

TEST(Tsdf, ScannerLookingAlongPlusZGivesTheSameSurface) {
  // The same scans in Open3D's frame (x right, y down, looking along +z).
  auto scans = sphereScans();
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(1, 1) = flip(2, 2) = -1;
  for (auto& scan : scans) {
    for (auto& p : scan.cloud.positions) p = Eigen::Vector3d(p.x(), -p.y(), -p.z());
    scan.pose = scan.pose * flip;
  }
  const ReconstructionResult result = reconstructFromRangeImages(scans);
  EXPECT_TRUE(isClosedAndConsistent(result.mesh));
  EXPECT_LE(sphereError(result.mesh, kRadius).vertex, result.parameters.at("tsdf_voxel"));
}

TEST(Tsdf, RefusesScansWithoutIntrinsics) {
  auto scans = sphereScans();
  scans[2].intrinsics.reset();
  EXPECT_THROW(reconstructFromRangeImages(scans), InputError);
  EXPECT_THROW(reconstructFromRangeImages({}), InputError);
  EXPECT_THROW(reconstruct(test::sphere(100), Method::Open3dTsdf), InputError);
}

TEST(RangeScans, ConfPosesFollowTheStanfordConvention) {
  test::TempDir dir;
  const auto scans = sphereScans();
  // A pose as the .conf writes it: translation and the scalar-last quaternion of R with
  // p_world = R^T p + t.
  const Eigen::Matrix3d r = scans[1].pose.topLeftCorner<3, 3>().transpose();
  const Eigen::Quaterniond q(r);
  const Eigen::Vector3d t = scans[1].pose.topRightCorner<3, 1>();
  pointcloud::WriteOptions write;
  write.comments.push_back(pointcloud::formatPinholeComment(*scans[1].intrinsics));
  pointcloud::writePly(dir / "a.ply", scans[1].cloud, write);
  {
    std::ofstream conf(dir / "scans.conf");
    conf.precision(17);
    conf << "camera 0 0 0 0 0 0 1\n";
    conf << "bmesh a.ply " << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " " << q.y()
         << " " << q.z() << " " << q.w() << "\n";
  }
  const auto read = readRangeScans(dir / "scans.conf");
  ASSERT_EQ(read.size(), 1u);
  constexpr double kPoseTolerance = 1e-12;  // a round trip through 17 digits and a quaternion
  EXPECT_TRUE(read[0].pose.isApprox(scans[1].pose, kPoseTolerance)) << read[0].pose;
  ASSERT_TRUE(read[0].intrinsics.has_value());
  EXPECT_EQ(read[0].intrinsics->width, scans[1].intrinsics->width);
  EXPECT_DOUBLE_EQ(read[0].intrinsics->fx, scans[1].intrinsics->fx);
  const PointCloud merged = mergeRangeScans(read);
  ASSERT_EQ(merged.size(), scans[1].cloud.size());
  // Points were written as float: world points on the sphere to float precision.
  constexpr double kFloatTolerance = 1e-6;
  for (const auto& p : merged.positions) EXPECT_NEAR(p.norm(), kRadius, kFloatTolerance);
}

// The .conf is read by pointcloud::readConf (tests/pointcloud/conf_test.cpp covers its
// cases); here, that readRangeScans reports its errors and a missing scan by name.
TEST(RangeScans, MalformedConfIsRefused) {
  test::TempDir dir;
  auto errorOf = [](const std::filesystem::path& conf) -> std::string {
    try {
      readRangeScans(conf);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  {
    std::ofstream conf(dir / "bad.conf");
    conf << "bmesh missing.ply 0 0 0 0 0 0 1\n";
  }
  const std::string missing = (dir.path() / "missing.ply").string() + ": no such file";
  EXPECT_NE(errorOf(dir / "bad.conf").find(missing), std::string::npos)
      << errorOf(dir / "bad.conf");
  {
    std::ofstream conf(dir / "short.conf");
    conf << "bmesh a.ply 0 0 0 0 0 1\n";
  }
  EXPECT_NE(errorOf(dir / "short.conf").find("short.conf:1: bmesh a.ply: missing qw"),
            std::string::npos)
      << errorOf(dir / "short.conf");
  {
    std::ofstream conf(dir / "empty.conf");
    conf << "camera 0 0 0 0 0 0 1\n";
  }
  EXPECT_THROW(readRangeScans(dir / "empty.conf"), InputError);
  EXPECT_THROW(readRangeScans(dir / "absent.conf"), InputError);
}

TEST(RangeScans, StanfordScansHaveNoIntrinsicsForTsdf) {
  PF_REQUIRE_DATA(conf, test::sharedData("stanford-bunny/data/bun.conf"));
  const auto scans = readRangeScans(conf);
  ASSERT_EQ(scans.size(), 10u);
  for (const auto& scan : scans) EXPECT_FALSE(scan.intrinsics.has_value());
  EXPECT_THROW(reconstructFromRangeImages(scans), InputError);
}

// ---- real data: the Stanford bunny ----

TEST(Bunny, EveryMethodStaysNearTheReferenceMesh) {
  PF_REQUIRE_DATA(path, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  const TriangleMesh reference = pointcloud::readMesh(path);
  // Every 4th reference vertex (~9,000 points) keeps each method at a second or two.
  constexpr std::size_t kStride = 4;
  PointCloud input;
  for (std::size_t i = 0; i < reference.vertices.size(); i += kStride) {
    input.positions.push_back(reference.vertices.positions[i]);
  }
  const pointcloud::KnnIndex index(reference.vertices.positions);
  for (Method method : allMethods()) {
    if (method == Method::Open3dTsdf)
      continue;  // needs range images, which the bunny's scans are not
    SCOPED_TRACE(methodName(method));
    const ReconstructionResult result = reconstruct(input, method);
    const double s = result.parameters.at("spacing");
    // Distance from each face centroid to the nearest reference vertex (not to the reference
    // surface: an upper bound of that). The reference vertices are ~s / 2 apart (every 4th was
    // kept: spacing x sqrt(4)), so a face on the surface has its centroid within about 0.3 s of
    // one; half a spacing bounds the median. Poisson and Hoppe also close the holes in the
    // bunny's bottom (Poisson: ~8 % of its faces lie over them), so the 90th percentile, not
    // the maximum, is bounded, at 1.5 spacings.
    std::vector<double> d;
    const auto& p = result.mesh.vertices.positions;
    for (const auto& f : result.mesh.faces) {
      const Eigen::Vector3d c = (p[f[0]] + p[f[1]] + p[f[2]]) / 3.0;
      d.push_back(std::sqrt(index.nearest(c, 1).front().squaredDistance));
    }
    std::sort(d.begin(), d.end());
    constexpr double kMedianSpacings = 0.5;
    constexpr double kQuantile90Spacings = 1.5;
    EXPECT_LE(d[d.size() / 2], kMedianSpacings * s);
    EXPECT_LE(d[std::size_t(0.9 * (d.size() - 1))], kQuantile90Spacings * s);
    EXPECT_GT(result.mesh.faces.size(), input.size() / 2);  // a surface, not a few scraps
  }
}

// ---- inputs that are refused or handled ----

TEST(Degenerate, EmptyFewAndNonFiniteAreRefused) {
  for (Method method :
       {Method::CgalDelaunay, Method::CgalPoisson, Method::PclGp3, Method::Open3dBpa}) {
    EXPECT_THROW(reconstruct(PointCloud{}, method), InputError);
    PointCloud three;
    three.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    EXPECT_THROW(reconstruct(three, method), InputError);
    PointCloud withNan = test::sphere(200);
    withNan.positions[17].y() = std::nan("");
    try {
      reconstruct(withNan, method);
      ADD_FAILURE() << "NaN accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("vertex 17"), std::string::npos) << e.what();
    }
  }
}

TEST(Degenerate, CoplanarPointsRefusedByVolumetricMethodsMeshedBySurfaceMethods) {
  PointCloud plane = test::planeGrid(20, 20, 0.1);
  plane.normals.assign(plane.size(), Eigen::Vector3f::UnitZ());
  for (Method method :
       {Method::CgalDelaunay, Method::CgalAlpha, Method::CgalPoisson, Method::PclHoppe}) {
    EXPECT_THROW(reconstruct(plane, method), InputError) << methodName(method);
  }
  for (Method method : {Method::PclGp3, Method::Open3dBpa}) {
    SCOPED_TRACE(methodName(method));
    const auto result = reconstruct(plane, method);
    ASSERT_FALSE(result.mesh.faces.empty());
    // Faces turn to the +z the normals give.
    for (const auto& f : result.mesh.faces) {
      const auto& p = result.mesh.vertices.positions;
      EXPECT_GT((p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]).z(), 0);
    }
  }
}

TEST(Degenerate, CollinearPointsAreRefused) {
  PointCloud line;
  for (int i = 0; i < 50; ++i) line.positions.emplace_back(0.1 * i, 0.2 * i, -0.05 * i);
  line.normals.assign(line.size(), Eigen::Vector3f::UnitZ());
  for (Method method : {Method::PclGp3, Method::CgalDelaunay})
    EXPECT_THROW(reconstruct(line, method), InputError);
}

TEST(Degenerate, DuplicatesAreMergedBeforeMeshing) {
  const PointCloud once = test::sphere(1000, kRadius, Eigen::Vector3d::Zero(), 11, true);
  PointCloud twice = once;
  twice.positions.insert(twice.positions.end(), once.positions.begin(), once.positions.end());
  twice.normals.insert(twice.normals.end(), once.normals.begin(), once.normals.end());
  const auto a = reconstruct(once, Method::CgalDelaunay);
  const auto b = reconstruct(twice, Method::CgalDelaunay);
  EXPECT_EQ(b.points, once.size());
  EXPECT_EQ(b.duplicatesRemoved, once.size());
  EXPECT_EQ(a.mesh.faces.size(), b.mesh.faces.size());
}

TEST(Methods, NamesRoundTripAndUnknownNamesAreRefused) {
  for (Method m : allMethods()) EXPECT_EQ(parseMethod(methodName(m)), m);
  EXPECT_EQ(allMethods().size(), 7u);
  EXPECT_THROW(parseMethod("marching-squares"), InputError);
}

TEST(Progress, CancellingStopsTheRun) {
  ReconstructionOptions options;
  options.progress = [](const std::string&, double) { return false; };
  EXPECT_THROW(reconstruct(test::sphere(500), Method::CgalDelaunay, options), Cancelled);
}

TEST(Spacing, MedianNearestDistanceOfAGrid) {
  // Every point of a regular grid has its nearest neighbour one step away.
  EXPECT_DOUBLE_EQ(medianSpacing(test::planeGrid(10, 10, 0.25).positions), 0.25);
  EXPECT_EQ(medianSpacing({}), 0.0);
  EXPECT_EQ(medianSpacing({Eigen::Vector3d(1, 2, 3)}), 0.0);
}

}  // namespace
}  // namespace pf::baselines
