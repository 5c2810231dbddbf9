// pointcloud/hierarchy.h: local detail frames, reinsertion and the .pfh file (Section 5.2),
// including truncated and damaged files.

#include "pointcloud/hierarchy.h"

#include "pointcloud/progress.h"
#include "pointcloud/reduction.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

namespace pf::pointcloud {
namespace {

// Reinsertion from the same doubles repeats the same arithmetic: a few ulps of the coordinates.
constexpr double kRestoreTolerance = 1e-9;
// Eigenvectors of rotated coordinates agree to about 1e-13 for well-separated eigenvalues.
constexpr double kFrameTolerance = 1e-10;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const std::filesystem::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out.write(s.data(), std::streamsize(s.size()));
}

PointCloud richCloud(std::size_t n) {
  PointCloud c = test::sphere(n, 1.5, Eigen::Vector3d(100, 200, -50), 6, true);
  ScalarField conf{"confidence", "float", {}}, view{"view", "int", {}};
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.colors.emplace_back(float(i % 7) / 7.0f, 0.5f, 1.0f);
    c.scanIds.push_back(std::uint32_t(i % 2));
    conf.values.push_back(0.25 * double(i));
    view.values.push_back(double(i % 11));
  }
  c.scalars = {conf, view};
  c.scanners = {Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(10, 0, 0)};
  return c;
}

ReductionResult reduced(const PointCloud& c, double keep) {
  ReductionOptions opt;
  opt.keepFraction = keep;
  return reducePointCloud(c, opt);
}

void expectMatchesOriginal(const LevelCloud& level, const PointCloud& original) {
  for (std::size_t i = 0; i < level.cloud.size(); ++i) {
    const std::uint32_t id = level.ids[i];
    ASSERT_LT(id, original.size());
    EXPECT_LT((level.cloud.positions[i] - original.positions[id]).norm(), kRestoreTolerance);
    if (original.hasNormals()) {
      EXPECT_EQ(level.cloud.normals[i], original.normals[id]);
    }
    if (original.hasColors()) {
      EXPECT_EQ(level.cloud.colors[i], original.colors[id]);
    }
  }
}

TEST(DetailFrame, OrthonormalRightHandedAndMovesWithTheRing) {
  std::mt19937 rng(2);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> ring;
  for (int j = 0; j < 8; ++j) {
    const double a = 2 * M_PI * j / 8 + 0.1 * g(rng);
    ring.emplace_back(std::cos(a), std::sin(a), 0.1 * g(rng));
  }
  const DetailFrame f = detailFrame(ring);
  EXPECT_LT((f.axes.transpose() * f.axes - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(f.axes.determinant(), 1.0, 1e-14);
  EXPECT_GT(f.axes.col(2).z(), 0.9);  // counter-clockwise about +z
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -1, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(1e3, -2e3, 5);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& q : ring) moved.push_back(R * q + t);
  const DetailFrame m = detailFrame(moved);
  EXPECT_LT((m.origin - (R * f.origin + t)).norm(), kFrameTolerance * 1e3);
  EXPECT_LT((m.axes - R * f.axes).norm(), kFrameTolerance);
  // Reversing the ring order turns w over and keeps the frame right-handed.
  std::vector<Eigen::Vector3d> reversed(ring.rbegin(), ring.rend());
  const DetailFrame r = detailFrame(reversed);
  EXPECT_LT(r.axes.col(2).z(), -0.9);
  EXPECT_NEAR(r.axes.determinant(), 1.0, 1e-14);
}

TEST(DetailFrame, DegenerateRingsGiveFiniteFrames) {
  EXPECT_EQ(detailFrame({}).axes, Eigen::Matrix3d::Identity());
  const DetailFrame one = detailFrame({Eigen::Vector3d(1, 2, 3)});
  EXPECT_EQ(one.origin, Eigen::Vector3d(1, 2, 3));
  const DetailFrame line = detailFrame({{0, 0, 0}, {1, 1, 0}, {2, 2, 0}});
  EXPECT_TRUE(line.axes.allFinite());
  EXPECT_NEAR(line.axes.determinant(), 1.0, 1e-12);
  const DetailFrame same = detailFrame({{1, 1, 1}, {1, 1, 1}});
  EXPECT_TRUE(same.axes.allFinite());
}

TEST(Pfh, RoundTripKeepsEverything) {
  const PointCloud c = richCloud(1200);
  const auto r = reduced(c, 0.2);
  test::TempDir dir;
  const auto path = dir / "bunny.pfh";
  writeHierarchy(path, r.hierarchy);
  const auto read = readHierarchy(path);
  EXPECT_EQ(read.recordsMissing, 0u);
  EXPECT_TRUE(read.warning.empty());
  const auto& a = r.hierarchy;
  const auto& b = read.hierarchy;
  EXPECT_EQ(b.totalPoints, a.totalPoints);
  EXPECT_EQ(b.coarseIds, a.coarseIds);
  EXPECT_EQ(b.coarse.positions, a.coarse.positions);
  EXPECT_EQ(b.coarse.normals, a.coarse.normals);
  EXPECT_EQ(b.coarse.colors, a.coarse.colors);
  EXPECT_EQ(b.coarse.scanIds, a.coarse.scanIds);
  EXPECT_EQ(b.coarse.scanners, a.coarse.scanners);
  ASSERT_EQ(b.coarse.scalars.size(), 2u);
  EXPECT_EQ(b.coarse.scalars[1].name, "view");
  EXPECT_EQ(b.coarse.scalars[1].plyType, "int");
  EXPECT_EQ(b.coarse.scalars[0].values, a.coarse.scalars[0].values);
  EXPECT_EQ(b.recordIds, a.recordIds);
  EXPECT_EQ(b.recordClosed, a.recordClosed);
  EXPECT_EQ(b.ringOffsets, a.ringOffsets);
  EXPECT_EQ(b.ringIds, a.ringIds);
  EXPECT_EQ(b.gammas, a.gammas);
  EXPECT_EQ(b.details, a.details);
  EXPECT_EQ(b.recordNormals, a.recordNormals);
  EXPECT_EQ(b.recordColors, a.recordColors);
  EXPECT_EQ(b.recordScanIds, a.recordScanIds);
  EXPECT_EQ(b.recordScalars, a.recordScalars);
  const LevelCloud full = reinsert(b, c.size());
  ASSERT_EQ(full.cloud.size(), c.size());
  expectMatchesOriginal(full, c);
  EXPECT_EQ(full.cloud.scalars[0].values, c.scalars[0].values);
  EXPECT_EQ(full.cloud.scanIds, c.scanIds);
}

// Angle rings (Section 3) are stored like any ring: their records may hold more than k members
// (gap fillers), and the file restores every point from them.
TEST(Pfh, RoundTripWithAngleRings) {
  PointCloud c = test::bumpySurface(2000, 4);
  for (int j = 0; j < 40; ++j) c.positions.emplace_back(0.2 + 0.005 * j, 0.5, 0.0);  // a dense row
  ReductionOptions opt;
  opt.rings = ReductionRings::Angle;
  opt.k = 6;
  opt.keepFraction = 0.1;
  const auto r = reducePointCloud(c, opt);
  std::size_t longest = 0;
  for (std::size_t i = 0; i < r.hierarchy.records(); ++i)
    longest =
        std::max<std::size_t>(longest, r.hierarchy.ringOffsets[i + 1] - r.hierarchy.ringOffsets[i]);
  EXPECT_GT(longest, std::size_t(opt.k)) << "some ring needed gap fillers";
  test::TempDir dir;
  const auto path = dir / "angle.pfh";
  writeHierarchy(path, r.hierarchy);
  const auto read = readHierarchy(path);
  EXPECT_EQ(read.recordsMissing, 0u);
  const auto& b = read.hierarchy;
  EXPECT_EQ(b.recordIds, r.hierarchy.recordIds);
  EXPECT_EQ(b.recordClosed, r.hierarchy.recordClosed);
  EXPECT_EQ(b.ringOffsets, r.hierarchy.ringOffsets);
  EXPECT_EQ(b.ringIds, r.hierarchy.ringIds);
  EXPECT_EQ(b.gammas, r.hierarchy.gammas);
  EXPECT_EQ(b.details, r.hierarchy.details);
  const LevelCloud full = reinsert(b, c.size());
  ASSERT_EQ(full.cloud.size(), c.size());
  expectMatchesOriginal(full, c);
}

TEST(Pfh, EveryTruncationGivesAValidCoarserCloudOrAnInputError) {
  const PointCloud c = richCloud(300);
  const auto r = reduced(c, 0.3);
  test::TempDir dir;
  const auto path = dir / "h.pfh";
  writeHierarchy(path, r.hierarchy);
  const std::string bytes = slurp(path);
  const auto cut = dir / "cut.pfh";
  std::size_t valid = 0, errors = 0;
  std::size_t lastRecords = 0;
  for (std::size_t len = 0; len < bytes.size(); len += (len < 200 ? 1 : 29)) {
    spit(cut, bytes.substr(0, len));
    try {
      const auto read = readHierarchy(cut);
      ++valid;
      EXPECT_GT(read.recordsMissing, 0u) << len;
      EXPECT_FALSE(read.warning.empty()) << len;
      EXPECT_EQ(read.hierarchy.coarse.size(), r.cloud.size());
      EXPECT_GE(read.hierarchy.records(), lastRecords);  // longer prefixes never read less
      lastRecords = read.hierarchy.records();
      const LevelCloud level = reinsert(read.hierarchy, SIZE_MAX);
      EXPECT_EQ(level.cloud.size(), r.cloud.size() + read.hierarchy.records());
      expectMatchesOriginal(level, c);
    } catch (const InputError& e) {
      ++errors;
      EXPECT_EQ(valid, 0u) << "an error after a valid prefix, at " << len << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("cut.pfh"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(valid, 0u);
  EXPECT_GT(errors, 0u);
}

// CRC-32 (IEEE, as in zlib and the .pfh format), to forge a header that passes its checksum.
std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t crc = ~0u;
  for (unsigned char b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

std::size_t peakRssBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stoul(line.substr(6)) * 1024;
  return 0;
}

TEST(Pfh, MemoryFollowsThePointsPresentNotTheAnnouncedCount) {
  // A file cut short may legally announce up to 2^32 - 1 points; reading it and rebuilding its
  // finest level must not allocate per announced point.
  const PointCloud c = test::sphere(300, 1.0, Eigen::Vector3d::Zero(), 3, true);
  const auto r = reduced(c, 0.5);
  test::TempDir dir;
  const auto path = dir / "h.pfh";
  writeHierarchy(path, r.hierarchy);
  std::string bytes = slurp(path);
  // Header without scalar fields or scanners: 44 bytes, then its CRC.
  const std::uint64_t total = 4'000'000'000ull, coarse = r.cloud.size(), records = total - coarse;
  std::memcpy(&bytes[8], &total, 8);
  std::memcpy(&bytes[24], &records, 8);
  const std::uint32_t crc = crc32(bytes.substr(0, 44));
  std::memcpy(&bytes[44], &crc, 4);
  spit(path, bytes);

  const std::size_t before = peakRssBytes();
  const auto read = readHierarchy(path);
  EXPECT_EQ(read.recordsInHeader, records);
  EXPECT_EQ(read.hierarchy.records(), r.hierarchy.records());
  EXPECT_EQ(read.recordsMissing, records - r.hierarchy.records());
  EXPECT_NE(read.warning.find("file ends"), std::string::npos) << read.warning;
  const LevelCloud level = reinsert(read.hierarchy, SIZE_MAX);
  EXPECT_EQ(level.cloud.size(), c.size());
  expectMatchesOriginal(level, c);
  // 4e9 announced points at one byte each would be 4 GB.
  EXPECT_LT(peakRssBytes(), before + (std::size_t(256) << 20));
}

TEST(Pfh, DamagedRecordEndsTheReadingThere) {
  const PointCloud c = richCloud(300);
  const auto r = reduced(c, 0.3);
  test::TempDir dir;
  const auto path = dir / "h.pfh";
  writeHierarchy(path, r.hierarchy);
  std::string bytes = slurp(path);
  // Flip one byte three quarters into the file (inside the records).
  bytes[bytes.size() * 3 / 4] ^= 0x5a;
  spit(path, bytes);
  const auto read = readHierarchy(path);
  EXPECT_GT(read.recordsMissing, 0u);
  EXPECT_NE(read.warning.find("checksum"), std::string::npos) << read.warning;
  expectMatchesOriginal(reinsert(read.hierarchy, SIZE_MAX), c);
  // A damaged byte in the coarse block is an error.
  bytes = slurp(path);
  std::string coarse = bytes;
  coarse[120] ^= 0x01;
  spit(path, coarse);
  EXPECT_THROW(readHierarchy(path), InputError);
}

TEST(Pfh, ProgressiveReadingStopsEarly) {
  const PointCloud c = richCloud(500);
  const auto r = reduced(c, 0.1);
  test::TempDir dir;
  const auto path = dir / "h.pfh";
  writeHierarchy(path, r.hierarchy);
  const auto read = readHierarchy(path, 40);
  EXPECT_EQ(read.hierarchy.records(), 40u);
  const LevelCloud level = reinsert(read.hierarchy, SIZE_MAX);
  EXPECT_EQ(level.cloud.size(), r.cloud.size() + 40);
  expectMatchesOriginal(level, c);
  // The 40 records read are the last 40 deleted.
  const std::vector<std::uint32_t> last(r.deletionOrder.end() - 40, r.deletionOrder.end());
  EXPECT_EQ(read.hierarchy.recordIds, last);
}

TEST(Pfh, NotAPfhFile) {
  test::TempDir dir;
  EXPECT_THROW(readHierarchy(dir / "missing.pfh"), InputError);
  spit(dir / "empty.pfh", "");
  EXPECT_THROW(readHierarchy(dir / "empty.pfh"), InputError);
  spit(dir / "ply.pfh", "ply\nformat ascii 1.0\nend_header\n");
  EXPECT_THROW(readHierarchy(dir / "ply.pfh"), InputError);
  const auto r = reduced(richCloud(100), 0.5);
  writeHierarchy(dir / "v.pfh", r.hierarchy);
  std::string bytes = slurp(dir / "v.pfh");
  bytes[4] = 2;  // version 2
  spit(dir / "v.pfh", bytes);
  try {
    readHierarchy(dir / "v.pfh");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2"), std::string::npos) << e.what();
  }
}

TEST(Hierarchy, LevelsAndEmptyHierarchies) {
  const PointCloud c = richCloud(400);
  const auto r = reduced(c, 0.25);
  EXPECT_EQ(levelPoints(r.hierarchy, 0.0), 100u);
  EXPECT_EQ(levelPoints(r.hierarchy, 0.5), 200u);
  EXPECT_EQ(levelPoints(r.hierarchy, 2.0), 400u);
  EXPECT_EQ(reinsert(r.hierarchy, 0).cloud.size(), 100u);
  std::vector<Eigen::Vector3d> wrong(3);
  EXPECT_THROW(reinsert(r.hierarchy, 400, &wrong), InputError);
  // The empty cloud round-trips as an empty hierarchy.
  const auto e = reducePointCloud(PointCloud{});
  test::TempDir dir;
  writeHierarchy(dir / "e.pfh", e.hierarchy);
  const auto read = readHierarchy(dir / "e.pfh");
  EXPECT_EQ(read.hierarchy.totalPoints, 0u);
  EXPECT_TRUE(reinsert(read.hierarchy, SIZE_MAX).cloud.empty());
}

}  // namespace
}  // namespace pf::pointcloud
