#include "eval/range_scanner.h"

#include "eval/geometric_metrics.h"
#include "pointcloud/io.h"
#include "pointcloud/progress.h"
#include "pointcloud/range_image.h"
#include "tests/eval/shapes.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace pf::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Points reconstructed from single-precision depths at distance ~4 of a unit object, then
// written as PLY floats: a few 1e-6 relative.
constexpr double kNoiseFree = 2e-5;

struct ConfEntry {
  Eigen::Vector3d t;
  Eigen::Quaterniond q;  // Eigen's (w, x, y, z) constructor order
};

// The Stanford convention, written out independently of the code under test:
// p_common = R(q)^T p + t, quaternion scalar last in the file.
std::map<std::string, ConfEntry> readConf(const std::filesystem::path& path) {
  std::map<std::string, ConfEntry> entries;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string kind, file;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(s >> kind >> file >> tx >> ty >> tz >> qx >> qy >> qz >> qw) || kind != "bmesh") continue;
    entries[file] = {Eigen::Vector3d(tx, ty, tz), Eigen::Quaterniond(qw, qx, qy, qz)};
  }
  return entries;
}

Eigen::Vector3d toCommon(const ConfEntry& e, const Eigen::Vector3d& p) {
  return e.q.normalized().toRotationMatrix().transpose() * p + e.t;
}

ScanOptions smallScan() {
  ScanOptions o;
  o.views = 4;
  o.width = 96;
  o.height = 72;
  o.up = Eigen::Vector3d::UnitZ();
  return o;
}

TEST(RangeScanner, ScanPointsMappedWithTruthConfLieOnTheMesh) {
  test::TempDir dir;
  const auto mesh = test::uvSphere(1.0, 32, 64, Eigen::Vector3d(0.5, -1, 2));
  const ScanResult result = scanMesh(mesh, smallScan());
  ASSERT_EQ(result.views.size(), 4u);
  writeScanFolder(result, dir.path());
  const auto truth = readConf(dir / "truth.conf");
  ASSERT_EQ(truth.size(), 4u);
  std::size_t total = 0;
  for (const auto& [file, entry] : truth) {
    const auto read = pointcloud::readFile(dir / file);
    const auto& cloud = read.mesh.vertices;
    ASSERT_TRUE(cloud.rangeGrid) << file;
    EXPECT_EQ(cloud.rangeGrid->rows, 72);
    EXPECT_EQ(cloud.rangeGrid->cols, 96);
    // Scanner frame: every point in front of the scanner (z < 0).
    for (const auto& p : cloud.positions) EXPECT_LT(p.z(), 0.0);
    std::vector<Eigen::Vector3d> common;
    for (const auto& p : cloud.positions) common.push_back(toCommon(entry, p));
    const auto d = distancesToMesh(common, mesh);
    for (std::size_t i = 0; i < d.size(); ++i)
      ASSERT_LT(d[i], kNoiseFree) << file << " point " << i;
    // The intrinsics come back from the PLY comment.
    const auto k = pointcloud::findPinhole(read.comments, *cloud.rangeGrid);
    ASSERT_TRUE(k);
    EXPECT_EQ(k->fx, result.views[0].depth.intrinsics.fx);
    EXPECT_EQ(k->cy, result.views[0].depth.intrinsics.cy);
    total += cloud.size();
  }
  EXPECT_EQ(total, result.points);
  EXPECT_GT(total, 1000u);
}

TEST(RangeScanner, GrazingReturnsAreDropped) {
  const auto mesh = test::uvSphere(1.0, 32, 64);
  ScanOptions o = smallScan();
  o.grazingCos = 0.5;
  const ScanResult result = scanMesh(mesh, o);
  for (const auto& view : result.views) {
    const Eigen::Isometry3d pose = view.truePose;
    for (const auto& p : view.cloud.positions) {
      // On a sphere about the origin the normal is the position; the ray is from the scanner.
      const Eigen::Vector3d world = pose * p;
      const Eigen::Vector3d ray = (world - view.camera.position).normalized();
      // Face normals differ from the sphere's by at most half a face's angular size.
      constexpr double kFaceAngle = 0.06;
      EXPECT_GE(std::abs(ray.dot(world.normalized())), o.grazingCos - kFaceAngle);
    }
  }
  const ScanResult all = scanMesh(mesh, smallScan());
  EXPECT_LT(result.points, all.points);
}

TEST(RangeScanner, NoiseIsAlongTheRayWithTheGivenSigma) {
  const auto mesh = test::uvSphere(1.0, 64, 128);
  ScanOptions o = smallScan();
  o.noiseSigma = 0.01;
  const ScanResult noisy = scanMesh(mesh, o);
  const ScanResult clean = scanMesh(mesh, smallScan());
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t v = 0; v < noisy.views.size(); ++v) {
    const auto& a = noisy.views[v].cloud;
    const auto& b = clean.views[v].cloud;
    ASSERT_EQ(a.rangeGrid->pixelToPoint.size(), b.rangeGrid->pixelToPoint.size());
    for (std::size_t px = 0; px < a.rangeGrid->pixelToPoint.size(); ++px) {
      const auto i = a.rangeGrid->pixelToPoint[px], j = b.rangeGrid->pixelToPoint[px];
      if (i < 0 || j < 0) continue;
      const Eigen::Vector3d d = a.positions[i] - b.positions[j];
      // Along the ray: parallel to the clean point's direction from the scanner.
      EXPECT_LT(d.cross(b.positions[j].normalized()).norm(), 1e-4 * (1.0 + d.norm()));
      sum += d.squaredNorm();
      ++n;
    }
  }
  ASSERT_GT(n, 1000u);
  // RMS over n samples: relative standard error sqrt(1 / (2 n)) < 2 %; 5 of them.
  EXPECT_NEAR(std::sqrt(sum / n), o.noiseSigma, 5.0 * std::sqrt(0.5 / n) * o.noiseSigma + 1e-5);
}

TEST(RangeScanner, PerturbedPosesAreOffByTheStatedError) {
  const auto mesh = test::uvSphere(1.0, 16, 32, Eigen::Vector3d(3, 4, 5));
  ScanOptions o = smallScan();
  o.poseErrorDeg = 2.0;
  o.poseErrorMm = 5.0;
  o.unitsPerMm = 0.001;
  const ScanResult result = scanMesh(mesh, o);
  const Eigen::Vector3d centre(3, 4, 5);
  for (const auto& view : result.views) {
    const Eigen::Isometry3d delta = view.perturbedPose * view.truePose.inverse();
    EXPECT_NEAR(Eigen::AngleAxisd(delta.linear()).angle(), 2.0 * kPi / 180.0, 1e-9);
    EXPECT_NEAR((delta * centre - centre).norm(), 0.005, 1e-9);
  }
  // Same seed, same poses; another seed, other poses.
  const ScanResult again = scanMesh(mesh, o);
  EXPECT_TRUE(again.views[1].perturbedPose.isApprox(result.views[1].perturbedPose, 0.0));
  o.seed = 2;
  const ScanResult other = scanMesh(mesh, o);
  EXPECT_FALSE(other.views[1].perturbedPose.isApprox(result.views[1].perturbedPose, 1e-6));
}

TEST(RangeScanner, DepthPngAndSidecarDescribeTheScan) {
  test::TempDir dir;
  const auto mesh = test::uvSphere(1.0, 16, 32);
  const ScanResult result = scanMesh(mesh, smallScan());
  writeScanFolder(result, dir.path());
  std::ifstream in(dir / "scan_001.json");
  const auto sidecar = nlohmann::json::parse(in);
  const double scale = sidecar["depth_scale"];
  EXPECT_EQ(scale, result.depthUnitsPerStep);
  EXPECT_EQ(sidecar["intrinsics"]["width"], 96);
  const cv::Mat png = cv::imread((dir / "scan_001-depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.type(), CV_16UC1);
  const auto& depth = result.views[1].depth;
  for (int v = 0; v < png.rows; ++v) {
    for (int u = 0; u < png.cols; ++u) {
      const float d = depth.at(u, v);
      if (d > 0.0f) {
        EXPECT_NEAR(png.at<std::uint16_t>(v, u) * scale, d, 0.5 * scale);
      } else {
        EXPECT_EQ(png.at<std::uint16_t>(v, u), 0);
      }
    }
  }
  // The pose in the sidecar maps scanner points into the mesh frame.
  Eigen::Matrix4d pose;
  for (int i = 0; i < 16; ++i) pose(i / 4, i % 4) = sidecar["pose"][i];
  EXPECT_TRUE(pose.isApprox(result.views[1].truePose.matrix(), 1e-12));
  // The OpenCV extrinsic maps the mesh frame to a camera looking along +z.
  Eigen::Matrix4d extrinsic;
  for (int i = 0; i < 16; ++i) extrinsic(i / 4, i % 4) = sidecar["extrinsic_opencv"][i];
  const Eigen::Vector4d centre = extrinsic * Eigen::Vector4d(0, 0, 0, 1);
  EXPECT_GT(centre.z(), 0.0);
}

TEST(RangeScanner, RejectsBadInput) {
  const auto mesh = test::uvSphere(1.0, 8, 16);
  ScanOptions o = smallScan();
  o.views = 0;
  EXPECT_THROW(scanMesh(mesh, o), InputError);
  o = smallScan();
  o.noiseSigma = -1.0;
  EXPECT_THROW(scanMesh(mesh, o), InputError);
  o = smallScan();
  o.grazingCos = 1.0;
  EXPECT_THROW(scanMesh(mesh, o), InputError);
  pointcloud::TriangleMesh noFaces;
  noFaces.vertices.positions = {{0, 0, 0}};
  EXPECT_THROW(scanMesh(noFaces, smallScan()), InputError);
}

TEST(RangeScanner, ConfLineFollowsTheStanfordConvention) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  test::TempDir dir;
  std::ofstream(dir / "a.conf") << confLine("a.ply", pose) << "\n";
  const auto entry = readConf(dir / "a.conf").at("a.ply");
  const Eigen::Vector3d p(0.3, 0.5, -0.7);
  EXPECT_NEAR((toCommon(entry, p) - pose * p).norm(), 0.0, 1e-12);
}

TEST(RangeScanner, BunnyScanLiesOnTheBunny) {
  PF_REQUIRE_DATA(bunny, test::defaultData("meshes/bunny00.off"));
  const auto mesh = pointcloud::readMesh(bunny);
  ScanOptions o = smallScan();
  o.up = Eigen::Vector3d::UnitY();
  o.views = 3;
  const ScanResult result = scanMesh(mesh, o);
  for (const auto& view : result.views) {
    std::vector<Eigen::Vector3d> common;
    for (const auto& p : view.cloud.positions) common.push_back(view.truePose * p);
    for (double d : distancesToMesh(common, mesh)) ASSERT_LT(d, kNoiseFree);
  }
  EXPECT_GT(result.points, 2000u);
}

// Which pixels of a view returned a depth.
std::size_t returnsOf(const ScanView& v) {
  return std::size_t(
      std::count_if(v.depth.depth.begin(), v.depth.depth.end(), [](float d) { return d > 0.0f; }));
}

TEST(RangeScannerArtifacts, OutliersAreTheStatedShareAndLieOffTheSurfaceInTheFrustum) {
  const auto mesh = test::uvSphere(1.0, 32, 64);
  const ScanResult clean = scanMesh(mesh, smallScan());
  ScanOptions o = smallScan();
  o.outlierFraction = 0.1;
  const ScanResult noisy = scanMesh(mesh, o);
  for (std::size_t i = 0; i < noisy.views.size(); ++i) {
    const auto& view = noisy.views[i];
    const std::size_t expected = std::size_t(std::llround(0.1 * double(returnsOf(clean.views[i]))));
    EXPECT_EQ(view.outliers, expected);
    std::vector<Eigen::Vector3d> world;
    for (const auto& p : view.cloud.positions) world.push_back(view.truePose * p);
    std::size_t off = 0;
    for (double d : distancesToMesh(world, mesh)) off += d > kNoiseFree;
    // Every point off the sphere is an outlier; an outlier lands on it only by a rare chance.
    EXPECT_LE(off, view.outliers);
    EXPECT_GE(double(off), 0.9 * double(view.outliers));
    // In the frustum around the object: depths between the nearest and farthest its bounding
    // sphere (half the box diagonal, sqrt 3 for the unit sphere's box) can have.
    const double distance = view.camera.position.norm(), radius = std::sqrt(3.0);
    constexpr double kFloatDepth = 1e-5;  // depths are floats
    for (float d : view.depth.depth) {
      if (d > 0.0f) {
        EXPECT_GE(d, distance - radius - kFloatDepth);
        EXPECT_LE(d, distance + radius + kFloatDepth);
      }
    }
  }
}

TEST(RangeScannerArtifacts, DropoutRemovesTheStatedShareInPatchesAndTouchesNothingElse) {
  const auto mesh = test::uvSphere(1.0, 32, 64);
  const ScanResult clean = scanMesh(mesh, smallScan());
  ScanOptions o = smallScan();
  o.dropoutFraction = 0.2;
  const ScanResult holed = scanMesh(mesh, o);
  for (std::size_t i = 0; i < holed.views.size(); ++i) {
    const auto& a = clean.views[i].depth.depth;
    const auto& b = holed.views[i].depth.depth;
    std::vector<char> removed(a.size(), 0);
    std::size_t count = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
      if (b[p] > 0.0f) {
        EXPECT_EQ(b[p], a[p]) << "a kept return is unchanged";
      }
      removed[p] = a[p] > 0.0f && !(b[p] > 0.0f);
      count += removed[p];
    }
    EXPECT_EQ(count, holed.views[i].droppedInPatches);
    EXPECT_GE(double(count), 0.2 * double(returnsOf(clean.views[i])));
    // In patches: few 4-connected pieces, each of many pixels (a patch of radius 0.04 of a
    // 96-pixel width covers about 46 pixels; single-pixel dropouts would give ~count pieces).
    const int w = o.width, h = o.height;
    std::vector<char> seen(a.size(), 0);
    std::size_t pieces = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
      if (!removed[p] || seen[p]) continue;
      ++pieces;
      std::vector<std::size_t> stack{p};
      seen[p] = 1;
      while (!stack.empty()) {
        const std::size_t q = stack.back();
        stack.pop_back();
        const int v = int(q / w), u = int(q % w);
        const int dv[] = {1, -1, 0, 0}, du[] = {0, 0, 1, -1};
        for (int k = 0; k < 4; ++k) {
          const int vv = v + dv[k], uu = u + du[k];
          if (vv < 0 || vv >= h || uu < 0 || uu >= w) continue;
          const std::size_t r = std::size_t(vv) * w + uu;
          if (removed[r] && !seen[r]) {
            seen[r] = 1;
            stack.push_back(r);
          }
        }
      }
    }
    EXPECT_LT(pieces * 10, count) << "view " << i;
  }
}

TEST(RangeScannerArtifacts, DensityFalloffThinsGrazingReturnsMost) {
  const auto mesh = test::uvSphere(1.0, 32, 64);
  ScanOptions o = smallScan();
  o.width = 192;
  o.height = 144;
  const ScanResult clean = scanMesh(mesh, o);
  o.densityFalloff = 0.0;
  EXPECT_EQ(scanMesh(mesh, o).points, clean.points) << "0 is off";
  o.densityFalloff = 1.0;
  const ScanResult thin = scanMesh(mesh, o);
  EXPECT_LT(thin.points, clean.points);
  auto meanCos = [](const ScanResult& r) {
    double sum = 0.0;
    std::size_t n = 0;
    for (const auto& view : r.views) {
      for (const auto& p : view.cloud.positions) {
        const Eigen::Vector3d world = view.truePose * p;
        sum += std::abs((world - view.camera.position).normalized().dot(world.normalized()));
        ++n;
      }
    }
    return sum / double(n);
  };
  // Kept with probability ~ cos(incidence): the survivors face the scanner more squarely.
  EXPECT_GT(meanCos(thin), meanCos(clean) + 0.03);
}

TEST(RangeScannerArtifacts, EachArtifactLeavesTheOthersDrawsAlone) {
  const auto mesh = test::uvSphere(1.0, 32, 64);
  ScanOptions o = smallScan();
  o.noiseSigma = 0.002;
  const ScanResult noise = scanMesh(mesh, o);
  o.outlierFraction = 0.05;
  const ScanResult both = scanMesh(mesh, o);
  for (std::size_t i = 0; i < noise.views.size(); ++i) {
    const auto& a = noise.views[i].depth.depth;
    const auto& b = both.views[i].depth.depth;
    std::size_t changed = 0;
    for (std::size_t p = 0; p < a.size(); ++p) changed += a[p] != b[p];
    // Only the outlier pixels differ (two outliers may fall on one pixel).
    EXPECT_LE(changed, both.views[i].outliers);
  }
}

TEST(RangeScannerArtifacts, SettingsAreWrittenBesideTheConf) {
  test::TempDir dir;
  ScanOptions o = smallScan();
  o.outlierFraction = 0.01;
  o.dropoutFraction = 0.05;
  o.densityFalloff = 0.5;
  writeScanFolder(scanMesh(test::uvSphere(1.0, 16, 32), o), dir.path());
  std::ifstream in(dir / "scans.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("artifacts").at("outliers"), 0.01);
  EXPECT_EQ(j.at("artifacts").at("dropout"), 0.05);
  EXPECT_EQ(j.at("artifacts").at("density_falloff"), 0.5);
  EXPECT_EQ(j.at("per_view").size(), 4u);
  EXPECT_GT(j.at("per_view")[0].at("dropped_in_patches").get<int>(), 0);
}

TEST(RangeScannerArtifacts, RejectsFractionsOutOfRange) {
  const auto mesh = test::uvSphere(1.0, 8, 16);
  for (double bad : std::array<double, 3>{-0.1, 1.0, NAN}) {
    ScanOptions o = smallScan();
    o.outlierFraction = bad;
    EXPECT_THROW(scanMesh(mesh, o), InputError) << bad;
    o = smallScan();
    o.dropoutFraction = bad;
    EXPECT_THROW(scanMesh(mesh, o), InputError) << bad;
  }
  ScanOptions o = smallScan();
  o.densityFalloff = 1.5;
  EXPECT_THROW(scanMesh(mesh, o), InputError);
}

}  // namespace
}  // namespace pf::eval
