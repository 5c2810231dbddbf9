// registration/pose_graph.h: the global solve on synthetic graphs, and all ten bunny scans
// recovered from perturbed poses.

#include "registration/pose_graph.h"

#include "registration/range_scan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <random>

namespace pf::registration {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix4d rigid(const Eigen::Vector3d& rotationVector, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const double a = rotationVector.norm();
  if (a > 0) m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(a, rotationVector / a).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

std::vector<Eigen::Matrix4d> randomPoses(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Matrix4d> poses;
  for (std::size_t i = 0; i < n; ++i)
    poses.push_back(rigid(Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.5,
                          Eigen::Vector3d(g(rng), g(rng), g(rng))));
  return poses;
}

PoseGraphEdge exactEdge(const std::vector<Eigen::Matrix4d>& poses, std::size_t s, std::size_t t) {
  PoseGraphEdge e;
  e.source = s;
  e.target = t;
  e.transform = poses[t].inverse() * poses[s];
  e.information = Matrix6d::Identity();
  return e;
}

double relativeError(const Eigen::Matrix4d& a0, const Eigen::Matrix4d& a, const Eigen::Matrix4d& b0,
                     const Eigen::Matrix4d& b, double& translation) {
  const Eigen::Matrix4d d = (a0.inverse() * a).inverse() * (b0.inverse() * b);
  translation = translationLength(d);
  return rotationAngle(d);
}

TEST(PoseGraph, ConsistentEdgesGiveTheTruePoses) {
  const auto truth = randomPoses(6, 3);
  std::vector<PoseGraphEdge> edges;
  for (std::size_t i = 0; i < 6; ++i)
    for (std::size_t j = i + 1; j < 6; ++j) edges.push_back(exactEdge(truth, i, j));
  // Start far off (except scan 0, which is fixed).
  auto start = truth;
  for (std::size_t i = 1; i < 6; ++i)
    start[i] = rigid(Eigen::Vector3d(0.1, -0.05, 0.08), Eigen::Vector3d(0.2, 0.1, -0.1)) * truth[i];
  const PoseGraphResult r = optimizePoseGraph(start, edges);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.poses[0], truth[0]);  // fixed, bit for bit
  // Exact measurements: the optimum is the truth, to the solver's convergence.
  constexpr double kTolerance = 1e-8;
  for (std::size_t i = 1; i < 6; ++i) EXPECT_LT((r.poses[i] - truth[i]).norm(), kTolerance) << i;
  EXPECT_LT(r.finalCost, 1e-12);
}

TEST(PoseGraph, AnInconsistentEdgeIsPruned) {
  const auto truth = randomPoses(5, 11);
  std::vector<PoseGraphEdge> edges;
  for (std::size_t i = 0; i + 1 < 5; ++i) edges.push_back(exactEdge(truth, i, i + 1));
  edges.push_back(exactEdge(truth, 0, 2));
  edges.push_back(exactEdge(truth, 1, 3));
  edges.push_back(exactEdge(truth, 2, 4));
  PoseGraphEdge wrong = exactEdge(truth, 0, 4);
  wrong.transform = rigid(Eigen::Vector3d(0, 0.5, 0), Eigen::Vector3d::Zero()) * wrong.transform;
  edges.push_back(wrong);
  const PoseGraphResult r = optimizePoseGraph(truth, edges);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_FALSE(r.edgeUsed.back());
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) EXPECT_TRUE(r.edgeUsed[k]) << k;
  for (std::size_t i = 1; i < 5; ++i) EXPECT_LT((r.poses[i] - truth[i]).norm(), 1e-8) << i;
}

TEST(PoseGraph, UnconnectedScanIsReported) {
  const auto truth = randomPoses(3, 5);
  const PoseGraphResult r = optimizePoseGraph(truth, {exactEdge(truth, 0, 1)});
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("scan 2"), std::string::npos) << r.reason;
}

TEST(PoseGraph, DegenerateInputs) {
  EXPECT_THROW(optimizePoseGraph({}, {}), InputError);
  const auto one = randomPoses(1, 1);
  const PoseGraphResult r = optimizePoseGraph(one, {});
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.poses[0], one[0]);
  PoseGraphEdge bad;
  bad.source = 0;
  bad.target = 3;
  EXPECT_THROW(optimizePoseGraph(one, {bad}), InputError);
}

// The acceptance case: the ten bunny scans, every pose but the first perturbed by 5-10
// degrees about a random axis through the scan's centre and 5-10 mm in a random direction,
// registered all together, end up within 0.5 degree and 1 mm of bun.conf relative to scan 0.
TEST(AllViews, TenBunnyScansFromPerturbedPoses) {
  PF_REQUIRE_DATA(conf, test::sharedData("stanford-bunny/data/bun.conf"));
  const auto scans = loadConfScans(conf);
  ASSERT_EQ(scans.size(), 10u);
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> u(-1.0, 1.0), mag(5.0, 10.0);
  auto unit = [&] {
    Eigen::Vector3d v;
    do v = Eigen::Vector3d(u(rng), u(rng), u(rng));
    while (v.norm() < 0.1 || v.norm() > 1.0);
    return v.normalized();
  };
  std::vector<pointcloud::PointCloud> clouds;
  std::vector<Eigen::Matrix4d> truth, start;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    clouds.push_back(scans[i].cloud);
    truth.push_back(scans[i].pose);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : scans[i].cloud.positions) c += p;
    c = scans[i].pose.topLeftCorner<3, 3>() * (c / double(scans[i].cloud.size())) +
        scans[i].pose.topRightCorner<3, 1>();
    Eigen::Matrix4d perturb = Eigen::Matrix4d::Identity();
    if (i > 0) {
      const Eigen::Matrix3d r = Eigen::AngleAxisd(mag(rng) * kDeg, unit()).toRotationMatrix();
      perturb.topLeftCorner<3, 3>() = r;
      perturb.topRightCorner<3, 1>() = c - r * c + unit() * mag(rng) * 1e-3;
    }
    start.push_back(perturb * scans[i].pose);
  }
  const MultiviewResult r = registerAllViews(clouds, start);
  ASSERT_TRUE(r.converged) << r.reason;
  constexpr double kMaxRotation = 0.5 * kDeg;  // the acceptance bound
  constexpr double kMaxTranslation = 1e-3;     // 1 mm
  for (std::size_t i = 1; i < scans.size(); ++i) {
    double translation = 0;
    const double rotation = relativeError(truth[0], truth[i], r.poses[0], r.poses[i], translation);
    EXPECT_LT(rotation, kMaxRotation) << scans[i].file;
    EXPECT_LT(translation, kMaxTranslation) << scans[i].file;
    EXPECT_GT(r.fitness[i], 0.2) << scans[i].file;
  }
}

}  // namespace
}  // namespace pf::registration
