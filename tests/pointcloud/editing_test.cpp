// Tests of pointcloud/editing.h (Linsen 2001, Section 6.1): the edit map and its regions
// (analytic), identity and rigid edits through the hierarchy (the details ride along exactly),
// local edits leave far points alone, edits at a finer level, and the JSON edit files with
// their errors.

#include "pointcloud/editing.h"

#include "pointcloud/reduction.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace pf::pointcloud {
namespace {

// Reinsertion into an unedited level repeats the reduction's arithmetic: a few ulps.
constexpr double kRestoreTolerance = 1e-9;
// Under a rigid motion the detail frames are recomputed from rotated coordinates: eigenvectors
// agree to ~1e-13 per frame, compounded over the chain of levels (tens of reinsertions deep).
constexpr double kRigidTolerance = 1e-8;
// Normals are single precision.
constexpr double kNormalTolerance = 1e-5;
// Analytic edit maps evaluated in double precision.
constexpr double kMapTolerance = 1e-12;

Edit transformEdit(const Eigen::Matrix4d& m) {
  Edit e;
  e.kind = EditKind::Transform;
  e.transform = m;
  return e;
}

Eigen::Matrix4d rigidMotion() {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(0.3, -1.2, 2.5);
  return m;
}

std::string errorOf(const std::string& json, const std::string& source = "e.json") {
  try {
    parseEdit(json, source);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RegionWeight, SphereBoxAndSmoothFalloff) {
  EditRegion s;
  s.shape = RegionShape::Sphere;
  s.center = Eigen::Vector3d(1, 0, 0);
  s.radius = 2;
  s.falloff = 1;
  EXPECT_EQ(regionWeight(s, Eigen::Vector3d(1, 0, 0)), 1.0);
  EXPECT_EQ(regionWeight(s, Eigen::Vector3d(3, 0, 0)), 1.0);  // on the sphere
  EXPECT_EQ(regionWeight(s, Eigen::Vector3d(4, 0, 0)), 0.0);  // falloff's end
  EXPECT_EQ(regionWeight(s, Eigen::Vector3d(1, 5, 0)), 0.0);
  EXPECT_NEAR(regionWeight(s, Eigen::Vector3d(3.5, 0, 0)), 0.5, kMapTolerance);  // smoothstep(1/2)
  double last = 1.0;
  for (double x = 3.0; x <= 4.0; x += 0.01) {  // monotone across the transition
    const double w = regionWeight(s, Eigen::Vector3d(x, 0, 0));
    EXPECT_LE(w, last + kMapTolerance);
    last = w;
  }
  s.falloff = 0;  // a hard edge
  EXPECT_EQ(regionWeight(s, Eigen::Vector3d(3.001, 0, 0)), 0.0);

  EditRegion b;
  b.shape = RegionShape::Box;
  b.min = Eigen::Vector3d(0, 0, 0);
  b.max = Eigen::Vector3d(1, 2, 3);
  b.falloff = 2;
  EXPECT_EQ(regionWeight(b, Eigen::Vector3d(0.5, 1, 1)), 1.0);
  EXPECT_NEAR(regionWeight(b, Eigen::Vector3d(2, 1, 1)), 0.5, kMapTolerance);  // 1 outside in x
  EXPECT_EQ(regionWeight(b, Eigen::Vector3d(1, 2 + 2, 3)), 0.0);
  EXPECT_EQ(regionWeight(EditRegion{}, Eigen::Vector3d(1e9, 0, 0)), 1.0);  // everything
}

TEST(ApplyEdit, RotationEqualsItsMatrixAndBlendsTheAngle) {
  Edit r;
  r.kind = EditKind::Rotation;
  r.axis = Eigen::Vector3d(0, 0, 1);
  r.origin = Eigen::Vector3d(1, 1, 0);
  r.angle = M_PI / 2;
  EXPECT_LT((applyEdit(r, Eigen::Vector3d(2, 1, 5)) - Eigen::Vector3d(1, 2, 5)).norm(),
            kMapTolerance);
  // Same map as the affine matrix of the rotation about the axis through the origin point.
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(r.angle, r.axis).toRotationMatrix();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 1>() = r.origin - R * r.origin;
  const Edit t = transformEdit(m);
  for (const auto& p : test::sphere(50).positions)
    EXPECT_LT((applyEdit(r, p) - applyEdit(t, p)).norm(), kMapTolerance);
  // Half weight in the transition zone: half the angle, same distance from the axis.
  r.region.shape = RegionShape::Box;
  r.region.min = Eigen::Vector3d(-10, -10, -10);
  r.region.max = Eigen::Vector3d(10, 10, 0);
  r.region.falloff = 2;
  const Eigen::Vector3d p(2, 1, 1);  // 1 above the box: weight 1/2
  const Eigen::Vector3d q = applyEdit(r, p);
  EXPECT_NEAR((q - Eigen::Vector3d(1, 1, 1)).norm(), 1.0, kMapTolerance);
  EXPECT_NEAR(std::atan2(q.y() - 1, q.x() - 1), M_PI / 4, kMapTolerance);
}

TEST(ApplyEdit, HandlesMoveExactlyAtTheHandleAndNothingBeyondTheRadius) {
  Edit h;
  h.kind = EditKind::Handles;
  h.handles = {{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0.5), 1.0},
               {Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(1, 0, 0), 2.0}};
  EXPECT_LT((applyEdit(h, Eigen::Vector3d(0, 0, 0)) - Eigen::Vector3d(0, 0, 0.5)).norm(),
            kMapTolerance);
  EXPECT_LT((applyEdit(h, Eigen::Vector3d(5, 0, 0)) - Eigen::Vector3d(6, 0, 0)).norm(),
            kMapTolerance);
  EXPECT_EQ(applyEdit(h, Eigen::Vector3d(2.5, 0, 0)), Eigen::Vector3d(2.5, 0, 0));
  // (1 - t^2)^3 at t = 1/2.
  EXPECT_NEAR(applyEdit(h, Eigen::Vector3d(0.5, 0, 0)).z(), 0.5 * std::pow(0.75, 3), kMapTolerance);
}

TEST(EditPointCloud, IdentityEditRestoresTheOriginal) {
  const PointCloud cloud = test::sphere(3000, 1.0, Eigen::Vector3d(2, -1, 0.5), 11, true);
  Edit identity = transformEdit(Eigen::Matrix4d::Identity());
  identity.region.shape = RegionShape::Sphere;  // a region does not change the identity
  identity.region.center = Eigen::Vector3d(2, -1, 1.5);
  identity.region.radius = 0.5;
  identity.region.falloff = 0.3;
  for (const std::vector<Edit>& edits : {std::vector<Edit>{}, std::vector<Edit>{identity}}) {
    const EditResult r = editPointCloud(cloud, 0.05, edits);
    EXPECT_EQ(r.levelPoints, 150u);
    EXPECT_EQ(r.movedPoints, 0u);
    ASSERT_EQ(r.cloud.size(), cloud.size());
    ASSERT_TRUE(r.cloud.hasNormals());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      ASSERT_LT((r.cloud.positions[i] - cloud.positions[i]).norm(), kRestoreTolerance) << i;
      ASSERT_LT((r.cloud.normals[i] - cloud.normals[i]).norm(), kNormalTolerance) << i;
    }
  }
}

TEST(EditPointCloud, RigidEditOfTheWholeCoarseLevelMovesTheFineCloudRigidly) {
  const PointCloud cloud = test::torus(4000, 2.0, 0.6, 5, true);
  const Eigen::Matrix4d m = rigidMotion();
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = m.topRightCorner<3, 1>();
  // The same motion given as an affine matrix and as a rotation about an axis plus a
  // translation (two edits in sequence).
  Edit rotation;
  rotation.kind = EditKind::Rotation;
  const Eigen::AngleAxisd aa(R);
  rotation.axis = aa.axis();
  rotation.angle = aa.angle();
  Edit shift = transformEdit(Eigen::Matrix4d::Identity());
  shift.transform.topRightCorner<3, 1>() = t;
  for (const std::vector<Edit>& edits :
       {std::vector<Edit>{transformEdit(m)}, std::vector<Edit>{rotation, shift}}) {
    const EditResult r = editPointCloud(cloud, 0.1, edits);
    EXPECT_EQ(r.movedPoints, r.levelPoints);
    ASSERT_EQ(r.cloud.size(), cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      ASSERT_LT((r.cloud.positions[i] - (R * cloud.positions[i] + t)).norm(), kRigidTolerance) << i;
      ASSERT_LT((r.cloud.normals[i].cast<double>() - R * cloud.normals[i].cast<double>()).norm(),
                kNormalTolerance)
          << i;
    }
  }
}

TEST(EditPointCloud, LocalEditMovesTheRegionAndLeavesFarPointsAlone) {
  const PointCloud cloud = test::fibonacciSphere(4000);
  Edit lift = transformEdit(Eigen::Matrix4d::Identity());
  lift.transform(2, 3) = 0.3;  // up by 0.3
  lift.region.shape = RegionShape::Sphere;
  lift.region.center = Eigen::Vector3d(0, 0, 1);
  lift.region.radius = 0.6;
  lift.region.falloff = 0.2;
  const EditResult r = editPointCloud(cloud, 0.1, {lift});
  EXPECT_GT(r.movedPoints, 0u);
  EXPECT_LT(r.movedPoints, r.levelPoints);
  // A point is placed from its ring, which at the coarse level of 400 points on the unit sphere
  // spans about one spacing of ~0.18. Points reinserted late sit on rings of points reinserted
  // earlier, so a motion reaches beyond the transition zone along such chains, a fraction of it
  // for each further ring span (measured: ~10x less per 0.1). Three spans beyond the falloff
  // that fraction is below 1 % of the lift, and two spans further no chain reaches: unmoved.
  constexpr double kLift = 0.3, kSpacing = 0.18;
  const double reach = 0.6 + 0.2 + 3 * kSpacing;
  const double unreached = reach + 2 * kSpacing;
  constexpr double kChainFraction = 0.01;
  // Deep inside the region (0.3 from its edge) the rings moved rigidly, up to members reinserted
  // from partly lifted rings, whose tilted frames turn the details: a few % of the lift.
  constexpr double kInnerFraction = 0.05;
  std::size_t far = 0, inner = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double d = (cloud.positions[i] - lift.region.center).norm();
    const Eigen::Vector3d move = r.cloud.positions[i] - cloud.positions[i];
    if (d > unreached) {
      ++far;
      ASSERT_LT(move.norm(), kRestoreTolerance) << i;
    } else if (d > reach) {
      ASSERT_LT(move.norm(), kChainFraction * kLift) << i;
    } else if (d < 0.3) {
      ++inner;
      ASSERT_LT((move - Eigen::Vector3d(0, 0, kLift)).norm(), kInnerFraction * kLift) << i;
    }
  }
  EXPECT_GT(far, cloud.size() / 20);
  EXPECT_GT(inner, 0u);
}

TEST(EditHierarchy, FinerLevelsAndTheCoarseLevel) {
  const PointCloud cloud = test::sphere(2000, 1.0, Eigen::Vector3d::Zero(), 4);
  ReductionOptions o;
  o.keepFraction = 0.1;
  const ReductionResult red = reducePointCloud(cloud, o);
  const Eigen::Matrix4d m = rigidMotion();
  for (double level : {0.0, 0.1, 0.35, 1.0}) {
    const EditResult id = editHierarchy(red.hierarchy, level, {});
    EXPECT_EQ(id.levelPoints, levelPoints(red.hierarchy, level));
    ASSERT_EQ(id.cloud.size(), cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      ASSERT_LT((id.cloud.positions[i] - cloud.positions[i]).norm(), kRestoreTolerance);
    const EditResult moved = editHierarchy(red.hierarchy, level, {transformEdit(m)});
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3d want =
          m.topLeftCorner<3, 3>() * cloud.positions[i] + m.topRightCorner<3, 1>();
      ASSERT_LT((moved.cloud.positions[i] - want).norm(), kRigidTolerance) << level << " " << i;
    }
  }
}

TEST(EditPointCloud, EmptyOnePointAndBadInput) {
  const Edit shift = [] {
    Edit e = transformEdit(Eigen::Matrix4d::Identity());
    e.transform(0, 3) = 1;
    return e;
  }();
  EXPECT_TRUE(editPointCloud(PointCloud{}, 0.5, {shift}).cloud.empty());
  PointCloud one;
  one.positions = {Eigen::Vector3d(1, 2, 3)};
  const EditResult r = editPointCloud(one, 1.0, {shift});
  ASSERT_EQ(r.cloud.size(), 1u);
  EXPECT_EQ(r.cloud.positions[0], Eigen::Vector3d(2, 2, 3));
  // Duplicates: every copy comes back.
  PointCloud dup = test::sphere(300);
  dup.positions.insert(dup.positions.end(), dup.positions.begin(), dup.positions.begin() + 50);
  const EditResult d = editPointCloud(dup, 0.2, {});
  ASSERT_EQ(d.cloud.size(), dup.size());
  for (std::size_t i = 0; i < dup.size(); ++i)
    EXPECT_LT((d.cloud.positions[i] - dup.positions[i]).norm(), kRestoreTolerance);
  EXPECT_THROW(editPointCloud(dup, 0.0, {}), InputError);
  EXPECT_THROW(editPointCloud(dup, 1.5, {}), InputError);
  PointCloud bad = test::sphere(100);
  bad.positions[7].x() = std::nan("");
  EXPECT_THROW(editPointCloud(bad, 0.5, {}), InputError);
}

TEST(ParseEdit, TheKindsOfCliMd) {
  const Edit t = parseEdit(R"({"transform": [1,0,0,0.5, 0,1,0,0, 0,0,1,-2, 0,0,0,1],
                              "region": {"center": [1, 2, 3], "radius": 0.25}, "falloff": 0.1})");
  EXPECT_EQ(t.kind, EditKind::Transform);
  EXPECT_EQ(t.transform(0, 3), 0.5);
  EXPECT_EQ(t.transform(2, 3), -2.0);
  EXPECT_EQ(t.region.shape, RegionShape::Sphere);
  EXPECT_EQ(t.region.center, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(t.region.radius, 0.25);
  EXPECT_EQ(t.region.falloff, 0.1);

  const Edit whole = parseEdit(R"({"transform": [2,0,0,0,0,2,0,0,0,0,2,0,0,0,0,1]})");
  EXPECT_EQ(whole.region.shape, RegionShape::Everything);
  EXPECT_EQ(whole.region.falloff, 0.0);

  const Edit r = parseEdit(R"({"rotation": {"axis": [0, 0, 2], "origin": [1, 0, 0],
                              "angle_deg": 45}, "region": {"min": [0, 0, 0], "max": [1, 1, 1e0]}})");
  EXPECT_EQ(r.kind, EditKind::Rotation);
  EXPECT_LT((r.axis - Eigen::Vector3d(0, 0, 1)).norm(), kMapTolerance);
  EXPECT_NEAR(r.angle, M_PI / 4, kMapTolerance);
  EXPECT_EQ(r.region.shape, RegionShape::Box);
  EXPECT_EQ(r.region.max, Eigen::Vector3d(1, 1, 1));
  EXPECT_NEAR(parseEdit(R"({"rotation": {"axis": [1,0,0], "angle": -0.785}})").angle, -0.785,
              kMapTolerance);

  const Edit h = parseEdit(
      "{\"handles\": [{\"point\": [0,0,0], \"displacement\": [0,0,1], \"radius\": 2},\n"
      "              {\"point\": [1,1,1], \"displacement\": [-1e-2,0,0], \"radius\": 0.5}]}");
  EXPECT_EQ(h.kind, EditKind::Handles);
  ASSERT_EQ(h.handles.size(), 2u);
  EXPECT_EQ(h.handles[1].displacement, Eigen::Vector3d(-0.01, 0, 0));
  EXPECT_EQ(h.handles[1].radius, 0.5);
}

TEST(ParseEdit, BadFilesNameTheFileAndTheKey) {
  struct Case {
    std::string json, mustContain;
  };
  const std::vector<Case> cases = {
      {"", "not valid JSON at line 1"},
      {"{\"transform\": [1,0,0,0,\n 0,1,0,0, 0,0,1,0, 0,0,0,1", "line 2"},
      {"{\"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],}", "expected a key"},
      {"[1, 2]", "must be a JSON object"},
      {"{}", "exactly one of"},
      {R"({"transform": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], "rotation": {"axis": [0,0,1], "angle": 1}})",
       "exactly one of"},
      {R"({"transform": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0]})",
       "\"transform\": must be an array of 16"},
      {R"({"transform": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1]})", "must be affine"},
      {R"({"transform": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,"1"]})",
       "\"transform[15]\": must be a number"},
      {R"({"transfrom": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]})", "\"transfrom\": unknown key"},
      {R"({"rotation": {"axis": [0,0,0], "angle": 1}})", "\"rotation.axis\": must not be the zero"},
      {R"({"rotation": {"axis": [0,0,1]}})", "\"rotation.angle\""},
      {R"({"rotation": {"angle": 1}})", "\"rotation.axis\": missing"},
      {R"({"handles": []})", "\"handles\": must be a non-empty array"},
      {R"({"handles": [{"point": [0,0,0], "displacement": [0,0,1]}]})",
       "\"handles[0].radius\": missing"},
      {R"({"handles": [{"point": [0,0,0], "displacement": [0,0,1], "radius": -1}]})",
       "\"handles[0].radius\": must be > 0"},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1}, "region": {"center": [0,0,0]}})",
       "\"region.radius\": missing"},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1}, "region": {"center": [0,0,0], "radius": 0}})",
       "\"region.radius\": must be > 0"},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1}, "region": {"min": [0,0,0], "max": [1,-1,1]}})",
       "\"region.max\""},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1}, "falloff": -0.5})",
       "\"falloff\": must be >= 0"},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1e999}})", "number out of range"},
      {R"({"rotation": {"axis": [0,0,1], "angle": 1, "angle": 2}})", "appears twice"},
      {R"({"rotation": {"axis": [0,0,1], "angle": NaN}})", "unexpected character"},
  };
  for (const Case& c : cases) {
    const std::string e = errorOf(c.json);
    EXPECT_EQ(e.rfind("e.json: ", 0), 0u) << c.json << " -> " << e;
    EXPECT_NE(e.find(c.mustContain), std::string::npos) << c.json << " -> " << e;
  }
}

TEST(ReadEdit, FilesOnDisk) {
  test::TempDir dir;
  {
    std::ofstream(dir / "ok.json") << R"({"rotation": {"axis": [0,1,0], "angle_deg": 90}})";
    std::ofstream(dir / "bad.json") << R"({"rotation": {"axis": [0,1,0], "angle_deg": "90"}})";
  }
  EXPECT_NEAR(readEdit(dir / "ok.json").angle, M_PI / 2, kMapTolerance);
  for (const std::string name : {"bad.json", "missing.json"}) {
    try {
      readEdit(dir / name);
      ADD_FAILURE() << name;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find((dir / name).string()), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(readEdit(dir.path()), InputError);
}

}  // namespace
}  // namespace pf::pointcloud
