// pointcloud/conf.h: the Stanford .conf convention, reading, writing, errors, and the
// convention checked on the real bunny against its zipper reconstruction. The reader replaced
// two (registration/conf.cpp and baselines' readRangeScans); the cases where those two
// behaved differently are pinned here (marked "differed").

#include "pointcloud/conf.h"

#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <fstream>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;

// Products of a few rotations and unit quaternions in double precision.
constexpr double kExact = 1e-12;

void writeText(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

std::string errorOf(const fs::path& p) {
  try {
    readConf(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Conf, PoseIsTransposedRotationThenTranslation) {
  // A rotation by 90° about y: q = (0, sin 45°, 0, cos 45°), scalar last.
  const double s = std::sqrt(0.5);
  const Eigen::Matrix4d pose = poseFromConf(Eigen::Vector3d(1, 2, 3), Eigen::Vector4d(0, s, 0, s));
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  // p_common = R(q)^T p + t.
  const Eigen::Vector3d p(0.5, -1, 2);
  const Eigen::Vector3d expected = r.transpose() * p + Eigen::Vector3d(1, 2, 3);
  EXPECT_LT((pose.topLeftCorner<3, 3>() * p + pose.topRightCorner<3, 1>() - expected).norm(),
            kExact);
  EXPECT_EQ(pose.row(3), Eigen::RowVector4d(0, 0, 0, 1));
}

TEST(Conf, QuaternionIsNormalisedAndRoundTrips) {
  const Eigen::Vector4d q(0.1, -0.7, 0.2, 0.6);  // not unit length
  const Eigen::Matrix4d pose = poseFromConf(Eigen::Vector3d(-0.05, 0.01, 0.2), q);
  EXPECT_LT((pose.topLeftCorner<3, 3>() * pose.topLeftCorner<3, 3>().transpose() -
             Eigen::Matrix3d::Identity())
                .norm(),
            kExact);
  Eigen::Vector3d t;
  Eigen::Vector4d q2;
  confFromPose(pose, t, q2);
  EXPECT_LT((q2 - q.normalized()).norm(), kExact);  // w > 0 already
  EXPECT_LT((poseFromConf(t, q2) - pose).norm(), kExact);
}

TEST(Conf, ReadResolvesPathsAndIgnoresCameraAndMesh) {
  test::TempDir dir;
  const fs::path absolute = dir.path() / "elsewhere" / "s2.ply";
  writeText(dir / "a.conf",
            "camera 0 0 0 0 0 0 1\n# a comment\n\nmesh cyl.ply 0 0 0 0 0 0 1\n"
            "bmesh s0.ply 0 0 0 0 0 0 1\r\nbmesh sub/s1.ply 1 2 3 0 0 0 1\n"
            "  #indented comment\n\tbmesh\t" +
                absolute.string() +
                "\t0 0 0 0 0 0 1\n"
                "camera not even numbers\nmesh\n");
  const Conf conf = readConf(dir / "a.conf");
  ASSERT_EQ(conf.scans.size(), 3u);
  EXPECT_EQ(conf.scans[0].file, dir.path() / "s0.ply");
  EXPECT_EQ(conf.scans[1].file, dir.path() / "sub/s1.ply");
  EXPECT_EQ(conf.scans[2].file, absolute);  // absolute paths are kept
  EXPECT_EQ(Eigen::Vector3d(conf.scans[1].pose.topRightCorner<3, 1>()), Eigen::Vector3d(1, 2, 3));
}

// Differed: the scans are not opened by the reader (readRangeScans refused a missing one
// itself, with the .conf line; merge left it to the scan reader). Now both leave it to the
// scan reader, which names the missing file.
TEST(Conf, ScanFilesAreNotOpened) {
  test::TempDir dir;
  writeText(dir / "a.conf", "bmesh nowhere.ply 0 0 0 0 0 0 1\n");
  const Conf conf = readConf(dir / "a.conf");
  ASSERT_EQ(conf.scans.size(), 1u);
  EXPECT_EQ(conf.scans[0].file, dir.path() / "nowhere.ply");
  EXPECT_FALSE(fs::exists(conf.scans[0].file));
}

// Differed: readRangeScans took the quaternion's norm directly, so components of 1e200
// overflowed ("not finite") and 1e-200 underflowed ("zero"); they are valid rotations, read as
// the unit quaternion they point along.
TEST(Conf, QuaternionsOfAnyMagnitudeAreNormalised) {
  test::TempDir dir;
  const double s = std::sqrt(0.5);
  const Eigen::Matrix4d expected =
      poseFromConf(Eigen::Vector3d(0, 0, 0), Eigen::Vector4d(0, s, 0, s));
  writeText(dir / "a.conf",
            "bmesh big.ply 0 0 0 0 1e200 0 1e200\nbmesh small.ply 0 0 0 0 1e-200 0 1e-200\n");
  const Conf conf = readConf(dir / "a.conf");
  ASSERT_EQ(conf.scans.size(), 2u);
  for (const ConfScan& scan : conf.scans) {
    EXPECT_TRUE(scan.pose.allFinite()) << scan.file;
    EXPECT_LT((scan.pose - expected).norm(), kExact) << scan.file;
  }
}

// Differed: translations that are not finite or overflow a double were refused by both, but
// readRangeScans did not say which field; the one reader names it.
TEST(Conf, NonFiniteFieldsAreNamed) {
  test::TempDir dir;
  writeText(dir / "inf.conf", "bmesh a.ply inf 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(dir / "inf.conf").find("inf.conf:1: bmesh tx is not a finite number: 'inf'"),
            std::string::npos)
      << errorOf(dir / "inf.conf");
  writeText(dir / "huge.conf", "bmesh a.ply 0 0 1e400 0 0 0 1\n");
  EXPECT_NE(errorOf(dir / "huge.conf").find("huge.conf:1: bmesh tz is not a finite number"),
            std::string::npos)
      << errorOf(dir / "huge.conf");
  writeText(dir / "glued.conf", "bmesh a.ply 0 0 0 0 0 0 1x\n");
  EXPECT_NE(errorOf(dir / "glued.conf").find("glued.conf:1: bmesh qw is not a finite number: '1x'"),
            std::string::npos)
      << errorOf(dir / "glued.conf");
}

TEST(Conf, WriteReadRoundTrip) {
  test::TempDir dir;
  Conf conf;
  for (int i = 0; i < 3; ++i) {
    ConfScan s;
    s.file = dir / ("scan" + std::to_string(i) + ".ply");
    s.pose = poseFromConf(Eigen::Vector3d(0.1 * i, -0.02, 1e-5 * i),
                          Eigen::Vector4d(0.3 * i, 0.1, -0.2, 0.9));
    conf.scans.push_back(s);
  }
  writeConf(dir / "out.conf", conf);
  std::ifstream in(dir / "out.conf");
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("bmesh scan0.ply ", 0), 0u) << "relative path expected: " << first;
  const Conf back = readConf(dir / "out.conf");
  ASSERT_EQ(back.scans.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back.scans[i].file, conf.scans[i].file);
    EXPECT_LT((back.scans[i].pose - conf.scans[i].pose).norm(), kExact);
  }
}

TEST(Conf, BadLinesNameFileAndLine) {
  test::TempDir dir;
  writeText(dir / "missing.conf", "bmesh a.ply 0 0 0 0 0 0 1\nbmesh b.ply 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(dir / "missing.conf").find("missing.conf:2: bmesh b.ply: missing qw"),
            std::string::npos)
      << errorOf(dir / "missing.conf");
  writeText(dir / "nan.conf", "bmesh a.ply 0 x 0 0 0 0 1\n");
  EXPECT_NE(errorOf(dir / "nan.conf").find("nan.conf:1: bmesh ty is not a finite number: 'x'"),
            std::string::npos)
      << errorOf(dir / "nan.conf");
  writeText(dir / "inf.conf", "bmesh a.ply 0 0 0 0 0 0 nan\n");
  EXPECT_NE(errorOf(dir / "inf.conf").find("inf.conf:1:"), std::string::npos);
  writeText(dir / "zero.conf", "bmesh a.ply 0 0 0 0 0 0 0\n");
  EXPECT_NE(errorOf(dir / "zero.conf").find("zero quaternion"), std::string::npos);
  // Differed in form: readRangeScans wrote "FILE: line N:"; the one reader writes "FILE:N:".
  writeText(dir / "kw.conf", "bmesh a.ply 0 0 0 0 0 0 1\nbogus 1 2\n");
  EXPECT_NE(errorOf(dir / "kw.conf")
                .find("kw.conf:2: unknown keyword 'bogus' (expected bmesh, camera or mesh)"),
            std::string::npos)
      << errorOf(dir / "kw.conf");
  writeText(dir / "extra.conf", "bmesh a.ply 0 0 0 0 0 0 1 7\n");
  EXPECT_NE(errorOf(dir / "extra.conf").find("extra.conf:1:"), std::string::npos);
  writeText(dir / "empty.conf", "camera 0 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(dir / "empty.conf").find("no bmesh line"), std::string::npos);
  EXPECT_NE(errorOf(dir / "absent.conf").find("absent.conf: cannot open"), std::string::npos);
  fs::create_directory(dir / "folder.conf");
  EXPECT_NE(errorOf(dir / "folder.conf").find("folder.conf: is a directory"), std::string::npos)
      << errorOf(dir / "folder.conf");
}

// The convention on real data: every bunny scan, placed by bun.conf, lies on the zipper mesh
// (which is in the common frame). With the naive R(q) p + t most scans would miss it by
// centimetres.
TEST(Conf, BunnyScansLandOnTheZipperMesh) {
  PF_REQUIRE_DATA(conf, test::sharedData("stanford-bunny/data/bun.conf"));
  PF_REQUIRE_DATA(zipper, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  constexpr double kNear = 1e-3;      // 1 mm: the scans' noise and the zipper's resampling
  constexpr double kMinShare = 0.97;  // the share measured for this data (data/README.md)
  const auto reference = readPointCloud(zipper);
  const KnnIndex index(reference.positions);
  const Conf c = readConf(conf);
  ASSERT_EQ(c.scans.size(), 10u);
  for (const ConfScan& s : c.scans) {
    const auto scan = readPointCloud(s.file);
    ASSERT_FALSE(scan.empty()) << s.file;
    std::size_t near = 0;
    for (const auto& p : scan.positions) {
      const Eigen::Vector3d q = s.pose.topLeftCorner<3, 3>() * p + s.pose.topRightCorner<3, 1>();
      const auto nn = index.nearest(q, 1);
      if (!nn.empty() && std::sqrt(nn[0].squaredDistance) <= kNear) ++near;
    }
    EXPECT_GE(double(near) / double(scan.size()), kMinShare) << s.file;
  }
}

}  // namespace
}  // namespace pf::pointcloud
