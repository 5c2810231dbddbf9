// Tests of pointcloud/ply_io.h and writePly (ply_writer.h): round trips in every encoding, files
// written by hand (big endian, odd layouts, extra elements), every kind of bad header and body,
// the Stanford scans; and of the header, the vertex layout and byte ranges (ply_header.h,
// ply_vertices.h).

#include "pointcloud/ply_io.h"

#include "pointcloud/io.h"
#include "pointcloud/ply_header.h"
#include "pointcloud/ply_vertices.h"
#include "tests/support/bad_files.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::appendLittleEndian;
using test::errorOf;
using test::readBytes;
using test::TempDir;
using test::writeBytes;

template <typename T>
void appendBigEndian(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(b[sizeof(T) - 1 - i]);
}

/// A colour channel as the readers produce it from a uchar: exactly representable round trip.
float channel(int v) {
  return static_cast<float>(v / 255.0);
}

/// A mesh with every attribute the PLY writer knows, with values that are exact in their types.
TriangleMesh fullMesh(bool farFromOrigin) {
  TriangleMesh m;
  PointCloud& c = m.vertices;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<float> unitFloat(-1.0f, 1.0f);
  const int n = 50;
  ScalarField confidence{"confidence", "float", {}};
  ScalarField label{"label", "uchar", {}};
  ScalarField id{"id", "int", {}};
  ScalarField distance{"distance", "double", {}};
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p(unit(rng), unit(rng), unit(rng));
    if (farFromOrigin)
      p += Eigen::Vector3d(1e6, 2e6, -3e6);  // survey coordinates: need doubles
    else  // floats drawn as floats: GCC 12's SLP vectorizer drops a double->float->double rounding
      p = Eigen::Vector3d(unitFloat(rng), unitFloat(rng), unitFloat(rng));
    c.positions.push_back(p);
    c.normals.push_back(Eigen::Vector3f(unit(rng), unit(rng), unit(rng)).normalized());
    c.colors.emplace_back(channel(byte(rng)), channel(byte(rng)), channel(byte(rng)));
    confidence.values.push_back(static_cast<float>(unit(rng)));
    label.values.push_back(byte(rng));
    id.values.push_back(i * 1000 - 20000);
    distance.values.push_back(unit(rng) * 1e-9 + 1e3);
  }
  c.scalars = {confidence, label, id, distance};
  for (int i = 0; i + 2 < n; i += 3)
    m.faces.push_back({std::uint32_t(i), std::uint32_t(i + 1), std::uint32_t(i + 2)});
  RangeGrid grid;
  grid.cols = 10;
  grid.rows = 7;
  grid.pixelToPoint.assign(70, -1);
  for (int i = 0; i < n; ++i) grid.pixelToPoint[static_cast<std::size_t>(i * 7 % 70)] = i;
  c.rangeGrid = grid;
  return m;
}

void expectSameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    ASSERT_EQ(a.vertices.positions[i], b.vertices.positions[i]) << "vertex " << i;
  EXPECT_EQ(a.vertices.normals, b.vertices.normals);
  EXPECT_EQ(a.vertices.colors, b.vertices.colors);
  ASSERT_EQ(a.vertices.scalars.size(), b.vertices.scalars.size());
  for (std::size_t s = 0; s < a.vertices.scalars.size(); ++s) {
    EXPECT_EQ(a.vertices.scalars[s].name, b.vertices.scalars[s].name);
    EXPECT_EQ(a.vertices.scalars[s].plyType, b.vertices.scalars[s].plyType);
    EXPECT_EQ(a.vertices.scalars[s].values, b.vertices.scalars[s].values)
        << a.vertices.scalars[s].name;
  }
  EXPECT_EQ(a.faces, b.faces);
  ASSERT_EQ(a.vertices.rangeGrid.has_value(), b.vertices.rangeGrid.has_value());
  if (a.vertices.rangeGrid) {
    EXPECT_EQ(a.vertices.rangeGrid->rows, b.vertices.rangeGrid->rows);
    EXPECT_EQ(a.vertices.rangeGrid->cols, b.vertices.rangeGrid->cols);
    EXPECT_EQ(a.vertices.rangeGrid->pixelToPoint, b.vertices.rangeGrid->pixelToPoint);
  }
}

class PlyRoundTrip : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(PlyRoundTrip, KeepsEveryAttributeExactly) {
  const auto [ascii, far] = GetParam();
  TempDir dir;
  const TriangleMesh mesh = fullMesh(far);
  WriteOptions wo;
  wo.ascii = ascii;
  wo.comments = {"made by a test", "obj_info is_mesh 0", "obj_info num_cols 999"};
  writePly(dir / "m.ply", mesh, wo);
  const ReadResult r = readPly(dir / "m.ply");
  EXPECT_EQ(r.format, ascii ? "ply-ascii" : "ply-binary-le");
  expectSameMesh(mesh, r.mesh);
  // Comments come back in order; the stale grid size is replaced by the grid's own.
  const std::vector<std::string> expected = {"comment made by a test", "obj_info is_mesh 0",
                                             "obj_info num_cols 10", "obj_info num_rows 7"};
  EXPECT_EQ(r.comments, expected);
  const std::string text = readBytes(dir / "m.ply");
  EXPECT_NE(text.find("element vertex 50\n"), std::string::npos) << text.substr(0, 600);
  EXPECT_NE(text.find(far ? "property double x" : "property float x"), std::string::npos)
      << text.substr(0, 400);
}

INSTANTIATE_TEST_SUITE_P(AsciiAndBinary, PlyRoundTrip,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()));

TEST(PlyRoundTrip, EmptyCloudOnePointAndDuplicates) {
  TempDir dir;
  for (bool ascii : {false, true}) {
    WriteOptions wo;
    wo.ascii = ascii;
    PointCloud empty;
    writePly(dir / "e.ply", empty, wo);
    EXPECT_TRUE(readPly(dir / "e.ply").mesh.vertices.empty());
    PointCloud dup;
    dup.positions = {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}, {0.1, 0.2, 0.3}};  // 0.1 needs a double
    writePly(dir / "d.ply", dup, wo);
    EXPECT_EQ(readPly(dir / "d.ply").mesh.vertices.positions, dup.positions);
    PointCloud one;
    one.positions = {{-0.0, 5e-300, 1e300}};
    writePly(dir / "o.ply", one, wo);
    const auto back = readPly(dir / "o.ply").mesh.vertices.positions;
    ASSERT_EQ(back.size(), 1u);
    EXPECT_EQ(back[0], one.positions[0]);
    EXPECT_TRUE(std::signbit(back[0].x()));
  }
}

TEST(PlyRead, BigEndianWrittenByHand) {
  TempDir dir;
  std::string f =
      "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty float y\n"
      "property int16 z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property ushort tag\nelement face 1\nproperty list int uint vertex_index\nend_header\n";
  for (int i = 0; i < 2; ++i) {
    appendBigEndian<double>(f, 1e6 + 0.125 * i);
    appendBigEndian<float>(f, -2.5f);
    appendBigEndian<std::int16_t>(f, static_cast<std::int16_t>(-300 + i));
    f.push_back(static_cast<char>(255));
    f.push_back(0);
    f.push_back(static_cast<char>(51));
    appendBigEndian<std::uint16_t>(f, static_cast<std::uint16_t>(60000 + i));
  }
  // A quad over 2 vertices would be out of range: use 0 1 0 1 only as indices in range.
  appendBigEndian<std::int32_t>(f, 4);
  for (std::uint32_t v : {0u, 1u, 0u, 1u}) appendBigEndian<std::uint32_t>(f, v);
  writeBytes(dir / "be.ply", f);
  const ReadResult r = readPly(dir / "be.ply");
  EXPECT_EQ(r.format, "ply-binary-be");
  const PointCloud& c = r.mesh.vertices;
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[1], Eigen::Vector3d(1e6 + 0.125, -2.5, -299));
  EXPECT_EQ(c.colors[0], Eigen::Vector3f(1.0f, 0.0f, channel(51)));
  ASSERT_NE(c.scalar("tag"), nullptr);
  EXPECT_EQ(c.scalar("tag")->plyType, "ushort");
  EXPECT_EQ(c.scalar("tag")->values, (std::vector<double>{60000, 60001}));
  // The quad is fanned into two triangles.
  ASSERT_EQ(r.mesh.faces.size(), 2u);
  EXPECT_EQ(r.mesh.faces[0], (Triangle{0, 1, 0}));
  EXPECT_EQ(r.mesh.faces[1], (Triangle{0, 0, 1}));
}

TEST(PlyRead, AnyPropertyOrderTypesAndSkippedElementsInEveryEncoding) {
  // Same content in the three encodings: an unknown element with a list before the vertices,
  // normals before positions, a list property inside the vertex element, float colours.
  const std::string header =
      "element material 2\nproperty list uchar float coeffs\nproperty int8 kind\n"
      "element vertex 3\nproperty float64 nz\nproperty float32 ny\nproperty float nx\n"
      "property list uint8 int32 neighbours\nproperty float z\nproperty float y\nproperty float x\n"
      "property float red\nproperty float green\nproperty float blue\nproperty float alpha\n"
      "property int8 tiny\n"
      "element face 2\nproperty uint8 flags\nproperty list uint16 int16 vertex_indices\n"
      "element trailer 1\nproperty uint32 magic\nend_header\n";
  const std::string asciiBody =
      "3 0.5 1.5 2.5 -1\n0 7\n"
      "1 0 0 2 1 2 3 2 1 0.25 0.5 1 1 -5\n"
      "0 1 0 0 6 5 4 0 0 0 0 0\n"
      "0 0 1 1 9 9 9 9 1 0.125 0 7 7\n"
      "1 3 0 1 2\n2 4 2 1 0 0\n"
      "42\n";
  TempDir dir;
  writeBytes(dir / "a.ply", "ply\nformat ascii 1.0\n" + header + asciiBody);
  for (bool big : {false, true}) {
    std::string f = std::string("ply\nformat ") +
                    (big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n" + header;
    auto put = [&](auto v) {
      if (big)
        appendBigEndian(f, v);
      else
        appendLittleEndian(f, v);
    };
    put(std::uint8_t{3}), put(0.5f), put(1.5f), put(2.5f), put(std::int8_t{-1});
    put(std::uint8_t{0}), put(std::int8_t{7});
    const double v[3][11] = {{1, 0, 0, 3, 2, 1, 0.25, 0.5, 1, 1, -5},
                             {0, 1, 0, 6, 5, 4, 0, 0, 0, 0, 0},
                             {0, 0, 1, 9, 9, 9, 1, 0.125, 0, 7, 0}};
    const int lists[3] = {2, 0, 1};
    for (int i = 0; i < 3; ++i) {
      put(double(v[i][0])), put(float(v[i][1])), put(float(v[i][2]));
      put(std::uint8_t(lists[i]));
      for (int k = 0; k < lists[i]; ++k) put(std::int32_t{9});
      for (int k = 3; k < 10; ++k) put(float(v[i][k]));
      put(std::int8_t(i == 0 ? -5 : i == 1 ? 0 : 7));
    }
    put(std::uint8_t{1}), put(std::uint16_t{3}), put(std::int16_t{0}), put(std::int16_t{1}),
        put(std::int16_t{2});
    put(std::uint8_t{2}), put(std::uint16_t{4}), put(std::int16_t{2}), put(std::int16_t{1}),
        put(std::int16_t{0}), put(std::int16_t{0});
    put(std::uint32_t{42});
    writeBytes(dir / (big ? "be.ply" : "le.ply"), f);
  }
  for (const char* name : {"a.ply", "le.ply", "be.ply"}) {
    SCOPED_TRACE(name);
    const ReadResult r = readPly(dir / name);
    const PointCloud& c = r.mesh.vertices;
    ASSERT_EQ(c.size(), 3u);
    EXPECT_EQ(c.positions[0], Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(c.positions[1], Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(c.positions[2], Eigen::Vector3d(9, 9, 9));
    EXPECT_EQ(c.normals[0], Eigen::Vector3f(0, 0, 1));  // nz came first in the file
    EXPECT_EQ(c.normals[2], Eigen::Vector3f(1, 0, 0));
    EXPECT_EQ(c.colors[0], Eigen::Vector3f(0.25f, 0.5f, 1.0f));  // float colours as they are
    ASSERT_EQ(c.scalars.size(), 1u);  // alpha and the neighbours list are not scalars
    EXPECT_EQ(c.scalars[0].name, "tiny");
    EXPECT_EQ(c.scalars[0].plyType, "int8");
    EXPECT_EQ(c.scalars[0].values, (std::vector<double>{-5, 0, 7}));
    EXPECT_EQ(r.mesh.faces,
              (std::vector<Triangle>{{0, 1, 2}, {2, 1, 0}, {2, 0, 0}}));  // quad fanned
  }
}

TEST(PlyRead, CrlfHeaderAndAsciiBody) {
  TempDir dir;
  writeBytes(dir / "crlf.ply",
             "ply\r\nformat ascii 1.0\r\ncomment hi\r\nelement vertex 2\r\nproperty float x\r\n"
             "property float y\r\nproperty float z\r\nend_header\r\n1 2 3\r\n4 5 6\r\n");
  const ReadResult r = readPly(dir / "crlf.ply");
  EXPECT_EQ(r.comments, std::vector<std::string>{"comment hi"});
  EXPECT_EQ(r.mesh.vertices.positions[1], Eigen::Vector3d(4, 5, 6));
  // A binary body after a CRLF header starts right after the LF.
  std::string f =
      "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 1\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nend_header\r\n";
  for (float v : {10.0f, 13.0f, 32.0f}) appendLittleEndian(f, v);  // bytes look like \n \r ' '
  writeBytes(dir / "crlfb.ply", f);
  EXPECT_EQ(readPly(dir / "crlfb.ply").mesh.vertices.positions[0], Eigen::Vector3d(10, 13, 32));
}

const char kXyzHeader[] =
    "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n";

TEST(PlyRead, BadInputsNameTheFileAndTheProblem) {
  std::string bigEndianTruncated =
      std::string("ply\nformat binary_little_endian 1.0\n") + kXyzHeader + "end_header\n";
  bigEndianTruncated += std::string(12, '\0');  // one vertex of two
  std::string faceHeader = std::string("ply\nformat ascii 1.0\n") + kXyzHeader +
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                           "0 0 0\n1 1 1\n";
  const std::vector<test::BadFile> cases = {
      {"empty", "", "empty file"},
      {"notply", "hello\nworld\n", "not a PLY file"},
      {"noend", std::string("ply\nformat ascii 1.0\n") + kXyzHeader, "truncated in header"},
      {"noformat", std::string("ply\n") + kXyzHeader + "end_header\n", "no format line"},
      {"badformat", "ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"},
      {"badtype", "ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n",
       "unknown property type 'flaot'"},
      {"listx",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\n"
       "property float z\nend_header\n1 0 0 0\n",
       "vertex property x is a list"},
      {"floatcount",
       std::string("ply\nformat ascii 1.0\n") + kXyzHeader +
           "element face 0\nproperty list float int vertex_indices\nend_header\n",
       "not an integer type"},
      {"floatindex",
       std::string("ply\nformat ascii 1.0\n") + kXyzHeader +
           "element face 0\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n0 0 0\n",
       "non-integer type"},
      {"noz",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 "
       "2\n",
       "no 'z' property"},
      {"mixed", "ply\r\nformat ascii 1.0\n" + std::string(kXyzHeader) + "end_header\n",
       "mixes CRLF and LF"},
      {"toomany",
       "ply\nformat ascii 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n1 2 3\n4 5 6\n",
       "header declares 1000000 vertices but the file holds at most 2"},
      {"huge",
       "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n" +
           std::string(24, '\0'),
       "header declares 1000000000000000 vertices but the file holds at most 2"},
      {"hugeelement",
       "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float "
       "y\n"
       "property float z\nelement junk 18446744073709551615\nproperty uchar a\nend_header\n",
       "header declares 18446744073709551615 'junk' elements but the file holds at most 0"},
      {"truncbody", bigEndianTruncated, "holds at most 1"},
      {"truncascii",
       std::string("ply\nformat ascii 1.0\n") + kXyzHeader + "end_header\n1.0 2.0 3.0\n4.0 5.0\n",
       "truncated in vertex 1"},
      {"notnumber",
       std::string("ply\nformat ascii 1.0\n") + kXyzHeader + "end_header\n1 2 3\n4 x 6\n",
       "vertex 1: 'x' is not a number"},
      {"nan", std::string("ply\nformat ascii 1.0\n") + kXyzHeader + "end_header\n1 2 3\n4 nan 6\n",
       "vertex 1: coordinate is not finite (nan)"},
      {"inf", std::string("ply\nformat ascii 1.0\n") + kXyzHeader + "end_header\n-inf 2 3\n4 5 6\n",
       "vertex 0: coordinate is not finite (-inf)"},
      {"faceindex", faceHeader + "3 0 1 99\n", "face 0: vertex index 99 out of range (2 vertices)"},
      {"negindex", faceHeader + "3 0 -1 1\n", "face 0: vertex index -1 out of range"},
      {"twoverts", faceHeader + "2 0 1\n", "face 0: has 2 vertices (at least 3 needed)"},
      {"listtrunc", faceHeader + "200 0 1\n", "truncated in face 0"},
      {"gridnosize",
       std::string("ply\nformat ascii 1.0\n") + kXyzHeader +
           "element range_grid 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0 0 "
           "0\n0\n",
       "without 'obj_info num_cols'"},
      {"gridtwo",
       std::string("ply\nformat ascii 1.0\nobj_info num_cols 1\nobj_info num_rows 1\n") +
           kXyzHeader +
           "element range_grid 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0 0 "
           "0\n2 0 1\n",
       "range_grid 0: 2 indices"},
      {"novertex", "ply\nformat ascii 1.0\nend_header\n", "no vertex element"},
      {"dupprop",
       "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float x\nend_header\n",
       "declared twice"},
  };
  TempDir dir;
  test::expectRefused(dir, ".ply", cases, [](const fs::path& p) { readPly(p); });
}

TEST(PlyRead, MissingFileAndDirectory) {
  TempDir dir;
  EXPECT_NE(errorOf([&] { readPly(dir / "nope.ply"); }).find("no such file"), std::string::npos);
  fs::create_directory(dir / "d.ply");
  EXPECT_NE(errorOf([&] { readPly(dir / "d.ply"); }).find("is a directory"), std::string::npos);
}

TEST(PlyRead, DropInvalidRemovesVerticesAndTheirFaces) {
  TempDir dir;
  for (bool ascii : {true, false}) {
    TriangleMesh m;
    m.vertices.positions = {{0, 0, 0},
                            {1, 0, 0},
                            {std::nan(""), 0, 0},
                            {0, 1, 0},
                            {0, std::numeric_limits<double>::infinity(), 0}};
    m.vertices.normals.assign(5, Eigen::Vector3f(0, 0, 1));
    m.vertices.normals[3] = Eigen::Vector3f(1, 0, 0);
    m.faces = {{0, 1, 3}, {0, 2, 3}, {1, 3, 4}};
    WriteOptions wo;
    wo.ascii = ascii;
    writePly(dir / "n.ply", m, wo);
    EXPECT_NE(
        errorOf([&] { readPly(dir / "n.ply"); }).find("vertex 2: coordinate is not finite (nan)"),
        std::string::npos);
    ReadOptions ro;
    ro.dropInvalid = true;
    const ReadResult r = readPly(dir / "n.ply", ro);
    EXPECT_EQ(r.dropped, 2u);
    EXPECT_EQ(r.droppedFaces, 2u);
    ASSERT_EQ(r.mesh.vertices.size(), 3u);
    EXPECT_EQ(r.mesh.vertices.positions[2], Eigen::Vector3d(0, 1, 0));
    EXPECT_EQ(r.mesh.vertices.normals[2], Eigen::Vector3f(1, 0, 0));
    EXPECT_EQ(r.mesh.faces, (std::vector<Triangle>{{0, 1, 2}}));
  }
}

TEST(PlyRead, ProgressIsReportedAndCancelStops) {
  TempDir dir;
  const PointCloud cloud = test::fibonacciSphere(5000);
  writePly(dir / "s.ply", cloud);
  int calls = 0;
  double last = -1.0;
  bool monotone = true;
  ReadOptions ro;
  ro.progress = [&](const std::string&, double f) {
    ++calls;
    monotone &= f >= last;
    last = f;
    return true;
  };
  readPly(dir / "s.ply", ro);
  EXPECT_GE(calls, 50);  // about one call per 1 % of the vertices
  EXPECT_TRUE(monotone);
  EXPECT_EQ(last, 1.0);
  ro.progress = [](const std::string&, double f) { return f < 0.3; };
  EXPECT_THROW(readPly(dir / "s.ply", ro), Cancelled);
}

TEST(PlyWrite, CancelledOrFailedWriteLeavesNothing) {
  TempDir dir;
  const PointCloud cloud = test::fibonacciSphere(5000);
  WriteOptions wo;
  wo.progress = [](const std::string&, double f) { return f < 0.5; };
  EXPECT_THROW(writePly(dir / "c.ply", cloud, wo), Cancelled);
  EXPECT_TRUE(fs::is_empty(dir.path()));
  EXPECT_THROW(writePly(dir / "missing" / "c.ply", cloud), InputError);
  fs::create_directory(dir / "isdir.ply");
  EXPECT_THROW(writePly(dir / "isdir.ply", cloud), InputError);
  PointCloud bad = cloud;
  bad.scalars.push_back({"w", "float128", std::vector<double>(cloud.size(), 0.0)});
  EXPECT_THROW(writePly(dir / "b.ply", bad), std::invalid_argument);
  bad.scalars.clear();
  bad.normals.resize(3);
  EXPECT_THROW(writePly(dir / "b.ply", bad), std::invalid_argument);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir.path())) left.push_back(e.path().filename());
  EXPECT_EQ(left, std::vector<std::string>{"isdir.ply"});
}

// ---- the Stanford scans ----

TEST(PlyStanford, AllTenBunnyScansWithTheirRangeGrids) {
  PF_REQUIRE_DATA(folder, test::sharedData("stanford-bunny/data"));
  // Vertex counts from stanford-bunny/PROVENANCE.md.
  const std::map<std::string, std::size_t> counts = {
      {"bun000.ply", 40256}, {"bun045.ply", 40097}, {"bun090.ply", 30379}, {"bun180.ply", 40251},
      {"bun270.ply", 31701}, {"bun315.ply", 35336}, {"chin.ply", 37738},   {"ear_back.ply", 32193},
      {"top2.ply", 38298},   {"top3.ply", 36023}};
  for (const auto& [name, count] : counts) {
    SCOPED_TRACE(name);
    const ReadResult r = readPly(folder / name);
    const PointCloud& c = r.mesh.vertices;
    EXPECT_EQ(c.size(), count);
    EXPECT_TRUE(r.mesh.faces.empty());
    // The grid size must be what the header's obj_info lines say.
    const std::string text = readBytes(folder / name);
    const std::string header = text.substr(0, text.find("end_header"));
    ASSERT_TRUE(c.rangeGrid.has_value());
    EXPECT_NE(header.find("obj_info num_cols " + std::to_string(c.rangeGrid->cols)),
              std::string::npos);
    EXPECT_NE(header.find("obj_info num_rows " + std::to_string(c.rangeGrid->rows)),
              std::string::npos);
    EXPECT_EQ(c.rangeGrid->cols, 512);
    EXPECT_EQ(c.rangeGrid->rows, 400);
    std::vector<int> seen(c.size(), 0);
    for (auto p : c.rangeGrid->pixelToPoint)
      if (p >= 0) ++seen[static_cast<std::size_t>(p)];
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<long>(c.size()))
        << "every vertex in exactly one pixel";
    for (const auto& p : c.positions) ASSERT_TRUE(p.allFinite());
    EXPECT_FALSE(r.comments.empty());
  }
}

TEST(PlyStanford, ScanRoundTripsThroughBinaryAndAscii) {
  PF_REQUIRE_DATA(scan, test::sharedData("stanford-bunny/data/bun045.ply"));
  const ReadResult r = readPly(scan);
  TempDir dir;
  for (bool ascii : {false, true}) {
    WriteOptions wo;
    wo.ascii = ascii;
    wo.comments = r.comments;
    writePly(dir / "b.ply", r.mesh, wo);
    const ReadResult back = readPly(dir / "b.ply");
    expectSameMesh(r.mesh, back.mesh);
    EXPECT_EQ(back.comments, r.comments);
  }
}

TEST(PlyStanford, ZipperedBunnyMesh) {
  PF_REQUIRE_DATA(mesh, test::sharedData("stanford-bunny/reconstruction/bun_zipper.ply"));
  const ReadResult r = readPly(mesh);
  EXPECT_EQ(r.mesh.vertices.size(), 35947u);
  EXPECT_EQ(r.mesh.faces.size(), 69451u);
  // Its confidence and intensity properties are kept as scalars.
  EXPECT_NE(r.mesh.vertices.scalar("confidence"), nullptr);
  EXPECT_NE(r.mesh.vertices.scalar("intensity"), nullptr);
}

// ---- the header, the vertex layout and byte ranges (pointcloud/ply_header.h, ply_vertices.h)

TEST(PlyHeader, FormatParsesBackToTheSameHeaderAndIsWhatWritePlyWrites) {
  TempDir dir;
  const TriangleMesh mesh = fullMesh(true);
  WriteOptions options;
  options.comments = {"comment scanned", "obj_info num_cols 3", "hand written"};
  writePly(dir / "m.ply", mesh, options);
  const std::string bytes = readBytes(dir / "m.ply");
  const PlyHeader header = parsePlyHeader("m.ply", bytes.data(), bytes.size());
  const std::string text = formatPlyHeader(header);
  // writePly's header is the formatted header, byte for byte, and ends where the body starts.
  EXPECT_EQ(text, bytes.substr(0, header.bodyOffset));
  EXPECT_EQ(header.comments,
            (std::vector<std::string>{"comment scanned", "obj_info num_cols 10",
                                      "comment hand written", "obj_info num_rows 7"}));
  const PlyHeader again = parsePlyHeader("again", text.data(), text.size());
  ASSERT_EQ(again.elements.size(), header.elements.size());
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement &a = header.elements[e], &b = again.elements[e];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.count, b.count);
    ASSERT_EQ(a.properties.size(), b.properties.size());
    for (std::size_t k = 0; k < a.properties.size(); ++k) {
      EXPECT_EQ(a.properties[k].name, b.properties[k].name);
      EXPECT_EQ(a.properties[k].typeName, b.properties[k].typeName);
      EXPECT_EQ(a.properties[k].isList, b.properties[k].isList);
    }
  }
  EXPECT_EQ(header.find("face")->count, mesh.faces.size());
  EXPECT_EQ(header.find("range_grid")->count, 70u);
  EXPECT_EQ(header.find("nothing"), nullptr);
  // A property name with a blank or an unknown type is refused, not written.
  PlyHeader bad = header;
  bad.elements[0].properties[0].name = "two words";
  EXPECT_NE(errorOf([&] { formatPlyHeader(bad); }).find("not a PLY type and name"),
            std::string::npos);
  bad = header;
  bad.elements[0].properties[0].typeName = "float16";
  EXPECT_NE(errorOf([&] { formatPlyHeader(bad); }).find("float16"), std::string::npos);
}

TEST(PlyHeader, VertexLayoutGivesEveryRecordsByteRange) {
  TempDir dir;
  // A fixed-size element before the vertices, big endian, colours as ushort, a scalar.
  std::string f =
      "ply\r\nformat binary_big_endian 1.0\r\nelement camera 2\r\nproperty float fov\r\n"
      "property uchar id\r\nelement vertex 3\r\nproperty float x\r\nproperty double y\r\n"
      "property short z\r\nproperty ushort red\r\nproperty ushort green\r\nproperty ushort blue\r\n"
      "property uchar tag\r\nelement face 4\r\nproperty list uchar int vertex_indices\r\n"
      "end_header\r\n";
  const std::size_t headerBytes = f.size();
  for (int c = 0; c < 2; ++c) {
    appendBigEndian<float>(f, 45.0f);
    f.push_back(static_cast<char>(c));
  }
  for (int i = 0; i < 3; ++i) {
    appendBigEndian<float>(f, 0.5f * float(i));
    appendBigEndian<double>(f, -1e6 - i);
    appendBigEndian<std::int16_t>(f, static_cast<std::int16_t>(-7 * i));
    for (int k = 0; k < 3; ++k)
      appendBigEndian<std::uint16_t>(f, std::uint16_t(65535 * (i + k) % 7));
    f.push_back(static_cast<char>(i));
  }
  const std::string vertexBytes = f.substr(headerBytes + 10);
  writeBytes(dir / "be.ply", f);  // the faces are left out: the layout reads the vertices only

  const auto layout = readPlyVertexLayout(dir / "be.ply");
  ASSERT_TRUE(layout);
  EXPECT_EQ(layout->encoding, PlyEncoding::BinaryBigEndian);
  EXPECT_EQ(layout->count, 3u);
  EXPECT_EQ(layout->recordBytes, 4u + 8 + 2 + 3 * 2 + 1);
  EXPECT_EQ(layout->dataOffset, headerBytes + 2 * 5);
  ASSERT_EQ(layout->fields.size(), 7u);
  EXPECT_EQ(layout->fields[2].name, "z");
  EXPECT_EQ(layout->fields[2].type, PlyType::Int16);
  EXPECT_EQ(layout->fields[2].offset, 12u);
  EXPECT_EQ(layout->fields[6].offset, 20u);
  EXPECT_TRUE(layout->hasFaces);
  EXPECT_EQ(layout->faces, 4u);
  EXPECT_TRUE(layout->hasColors);
  EXPECT_FALSE(layout->hasNormals);

  // Any range reads as readPly reads the same vertices (the whole file holds no faces here).
  std::string whole = f;
  whole.replace(whole.find("element face 4"), 14, "element face 0");
  writeBytes(dir / "whole.ply", whole);
  const PointCloud all = readPly(dir / "whole.ply").mesh.vertices;
  for (std::uint64_t start = 0; start <= 3; ++start)
    for (std::uint64_t count = 0; start + count <= 3; ++count) {
      const PointCloud part = readPlyVertexRange(*layout, start, count);
      ASSERT_EQ(part.size(), count);
      EXPECT_TRUE(part.normals.empty());
      EXPECT_TRUE(part.scalars.empty());  // only positions, normals and colours
      for (std::size_t i = 0; i < count; ++i) {
        EXPECT_EQ(part.positions[i], all.positions[start + i]);
        EXPECT_EQ(part.colors[i], all.colors[start + i]);
      }
      const std::vector<char> raw = readPlyVertexRecords(*layout, start, count);
      EXPECT_EQ(std::string(raw.begin(), raw.end()),
                vertexBytes.substr(start * layout->recordBytes, count * layout->recordBytes));
    }
  EXPECT_NE(errorOf([&] { readPlyVertexRange(*layout, 2, 2); }).find("beyond the 3 vertices"),
            std::string::npos);

  // The same file cut inside vertex 2: the layout refuses it, a stale layout reads up to it.
  writeBytes(dir / "be.ply", f.substr(0, headerBytes + 10 + 2 * layout->recordBytes + 5));
  EXPECT_NE(
      errorOf([&] { readPlyVertexLayout(dir / "be.ply"); }).find("truncated: 3 vertices need"),
      std::string::npos);
  EXPECT_EQ(readPlyVertexRange(*layout, 0, 2).size(), 2u);
  EXPECT_NE(
      errorOf([&] { readPlyVertexRange(*layout, 1, 2); }).find("be.ply: truncated at vertex 2"),
      std::string::npos);
}

TEST(PlyHeader, NoLayoutWhereTheVerticesAreNotFixedRecords) {
  TempDir dir;
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  writeBytes(dir / "ascii.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "end_header\n1 2 3\n");
  writeBytes(dir / "list.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\n" + xyz +
                                   "property list uchar int ring\nend_header\n");
  writeBytes(dir / "before.ply",
             "ply\nformat binary_little_endian 1.0\nelement face 0\n"
             "property list uchar int vertex_indices\nelement vertex 0\n" +
                 xyz + "end_header\n");
  writeBytes(dir / "mesh.off", "OFF\n0 0 0\n");
  for (const char* name : {"ascii.ply", "list.ply", "before.ply", "mesh.off"})
    EXPECT_FALSE(readPlyVertexLayout(dir / name)) << name;
  // A face element after the vertices does not matter.
  writeBytes(dir / "after.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\n" + xyz +
                                    "element face 0\nproperty list uchar int vertex_indices\n"
                                    "end_header\n");
  const auto after = readPlyVertexLayout(dir / "after.ply");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->recordBytes, 12u);
  EXPECT_TRUE(after->hasFaces);
  EXPECT_EQ(after->faces, 0u);
  // Errors as readPly's.
  writeBytes(dir / "noz.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
             "property float x\nproperty float y\nend_header\n");
  EXPECT_EQ(errorOf([&] { readPlyVertexLayout(dir / "noz.ply"); }),
            errorOf([&] { readPly(dir / "noz.ply"); }));
  writeBytes(dir / "novertex.ply", "ply\nformat binary_little_endian 1.0\nend_header\n");
  EXPECT_EQ(errorOf([&] { readPlyVertexLayout(dir / "novertex.ply"); }),
            errorOf([&] { readPly(dir / "novertex.ply"); }));
  EXPECT_EQ(errorOf([&] { readPlyVertexLayout(dir / "missing.ply"); }),
            (dir / "missing.ply").string() + ": no such file");
}

TEST(PlyHeader, RangesOfAWrittenCloudReadAsTheWholeFile) {
  // The little-endian fast path (float x y z, float normals) and the general one (colours).
  TempDir dir;
  for (bool colours : {false, true}) {
    TriangleMesh mesh = fullMesh(false);
    mesh.faces.clear();
    mesh.vertices.rangeGrid.reset();
    if (!colours) mesh.vertices.colors.clear();
    writePly(dir / "c.ply", mesh);
    const PointCloud all = readPly(dir / "c.ply").mesh.vertices;
    const auto layout = readPlyVertexLayout(dir / "c.ply");
    ASSERT_TRUE(layout);
    EXPECT_EQ(layout->hasColors, colours);
    EXPECT_TRUE(layout->hasNormals);
    const PointCloud part = readPlyVertexRange(*layout, 7, 30);
    for (std::size_t i = 0; i < 30; ++i) {
      EXPECT_EQ(part.positions[i], all.positions[7 + i]);
      EXPECT_EQ(part.normals[i], all.normals[7 + i]);
      if (colours) {
        EXPECT_EQ(part.colors[i], all.colors[7 + i]);
      }
    }
    // Into a cloud that held more (colours, a scalar, scan ids): the same points, every other
    // field gone, and the positions' storage kept.
    PointCloud reused = all;
    reused.colors.assign(all.size(), Eigen::Vector3f::Ones());
    reused.scalars.push_back({"intensity", "float", std::vector<double>(all.size(), 1.0)});
    reused.scanIds.assign(all.size(), 3);
    const Eigen::Vector3d* storage = reused.positions.data();
    readPlyVertexRangeInto(*layout, 7, 30, reused);
    EXPECT_EQ(reused.positions.data(), storage);
    EXPECT_EQ(reused.positions, part.positions);
    EXPECT_EQ(reused.normals, part.normals);
    EXPECT_EQ(reused.colors, part.colors);
    EXPECT_TRUE(reused.scalars.empty());
    EXPECT_TRUE(reused.scanIds.empty());
  }
}

TEST(PlyHeader, ARangeOfManyReadBlocksReadsAsTheWholeFile) {
  // A range is read in blocks of about 1 MiB: 200,000 points with normals (36-byte records,
  // 7 MB) cross several block boundaries, none of them on a record's boundary by chance.
  TempDir dir;
  PointCloud cloud;
  std::mt19937 rng(5);
  std::normal_distribution<float> g;
  for (int i = 0; i < 200000; ++i) {
    cloud.positions.emplace_back(0.5 * i, std::sin(double(i)), 1e-3 * i);
    cloud.normals.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
  }
  writePly(dir / "big.ply", cloud);
  const PointCloud all = readPly(dir / "big.ply").mesh.vertices;
  const auto layout = readPlyVertexLayout(dir / "big.ply");
  ASSERT_TRUE(layout);
  const std::uint64_t start = 3, count = 199990;
  const PointCloud part = readPlyVertexRange(*layout, start, count);
  ASSERT_EQ(part.size(), count);
  EXPECT_TRUE(
      std::equal(part.positions.begin(), part.positions.end(), all.positions.begin() + start));
  EXPECT_TRUE(std::equal(part.normals.begin(), part.normals.end(), all.normals.begin() + start));
  const std::vector<char> raw = readPlyVertexRecords(*layout, start, count);
  const std::string file = readBytes(dir / "big.ply");
  ASSERT_EQ(raw.size(), count * layout->recordBytes);
  EXPECT_EQ(std::string(raw.begin(), raw.end()),
            file.substr(layout->dataOffset + start * layout->recordBytes, raw.size()));
}

}  // namespace
}  // namespace pf::pointcloud
