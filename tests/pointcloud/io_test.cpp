// Tests of pointcloud/io.h: dispatch by extension, readPointCloud / readMesh, writeFile, the
// shared non-finite policy and FileBytes.

#include "pointcloud/io.h"

#include "tests/support/bad_files.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::errorOf;
using test::TempDir;

TriangleMesh square() {
  TriangleMesh m;
  m.vertices = test::planeGrid(2, 2, 0.5);
  m.vertices.normals.assign(4, Eigen::Vector3f(0, 0, 1));
  m.faces = {{0, 1, 3}, {0, 3, 2}};
  return m;
}

TEST(Io, WriteFileAndReadFileByExtensionAnyCase) {
  TempDir dir;
  const TriangleMesh m = square();
  for (const char* name : {"m.ply", "m.PLY", "m.off", "m.Off"}) {
    SCOPED_TRACE(name);
    writeFile(dir / name, m);
    const TriangleMesh back = readMesh(dir / name);
    EXPECT_EQ(back.vertices.positions, m.vertices.positions);
    EXPECT_EQ(back.vertices.normals, m.vertices.normals);
    EXPECT_EQ(back.faces, m.faces);
    EXPECT_EQ(readPointCloud(dir / name).positions, m.vertices.positions);  // a mesh's vertices
  }
  writeFile(dir / "m.xyz", m);
  EXPECT_EQ(readFile(dir / "m.xyz").mesh.vertices.normals, m.vertices.normals);
  EXPECT_TRUE(readFile(dir / "m.xyz").mesh.faces.empty());
}

TEST(Io, UnknownExtensions) {
  TempDir dir;
  std::ofstream(dir / "a.abc") << "1 2 3\n";
  EXPECT_EQ(errorOf([&] { readFile(dir / "a.abc"); }),
            (dir / "a.abc").string() + ": unknown format '.abc' (supported: .ply .off .xyz .pcd)");
  EXPECT_NE(errorOf([&] { writeFile(dir / "a.pcd", square()); }).find("cannot write format '.pcd'"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { writeFile(dir / "noext", square()); }).find("cannot write format"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "a.pcd"));
}

TEST(Io, FileBytesMapsWholeFilesAndNamesProblems) {
  TempDir dir;
  std::ofstream(dir / "f.bin", std::ios::binary) << std::string(100000, 'x');
  FileBytes b(dir / "f.bin");
  ASSERT_EQ(b.size(), 100000u);
  EXPECT_EQ(b.data()[99999], 'x');
  std::ofstream(dir / "empty.bin");
  EXPECT_EQ(FileBytes(dir / "empty.bin").size(), 0u);
  EXPECT_EQ(errorOf([&] { FileBytes x(dir / "none"); }),
            (dir / "none").string() + ": no such file");
  EXPECT_EQ(errorOf([&] { FileBytes x(dir.path()); }),
            dir.path().string() + ": is a directory, not a file");
}

TEST(Io, InvalidPolicyNamesTheFirstBadVertexOrDropsAll) {
  ReadResult r;
  r.mesh = square();
  r.mesh.vertices.positions[1].y() = -std::numeric_limits<double>::infinity();
  r.mesh.vertices.positions[2].z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(errorOf([&] { applyInvalidPolicy("f.ply", r, {}); }),
            "f.ply: vertex 1: coordinate is not finite (-inf)");
  ReadOptions drop;
  drop.dropInvalid = true;
  applyInvalidPolicy("f.ply", r, drop);
  EXPECT_EQ(r.dropped, 2u);
  EXPECT_EQ(r.droppedFaces, 2u);
  EXPECT_EQ(r.mesh.vertices.size(), 2u);
  EXPECT_EQ(r.mesh.vertices.normals.size(), 2u);
  // All finite: nothing changes.
  ReadResult fine;
  fine.mesh = square();
  applyInvalidPolicy("f.ply", fine, drop);
  EXPECT_EQ(fine.dropped, 0u);
  EXPECT_EQ(fine.mesh.faces.size(), 2u);
}

TEST(Io, SaturatingMultiplyNeverWraps) {
  EXPECT_EQ(saturatingMultiply(0, UINT64_MAX), 0u);
  EXPECT_EQ(saturatingMultiply(3, 4), 12u);
  EXPECT_EQ(saturatingMultiply(1ull << 40, 1ull << 40), UINT64_MAX);
  EXPECT_EQ(saturatingMultiply(1000000000000000ull, 12), 12000000000000000ull);
}

}  // namespace
}  // namespace pf::pointcloud
