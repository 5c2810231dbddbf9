// Tests of pointcloud/pcd_io.h: PCD files written by hand in the three encodings (the
// compressed one with a literal-only and with a back-referencing LZF stream of our own, and with
// liblzf's), a compressed file written by Open3D, LZF decompression (liblzf behind
// lzfDecompress) against streams of both origins, and bad files.

#include "pointcloud/pcd_io.h"

#include "tests/support/bad_files.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <liblzf/lzf.h>

#include <cstring>
#include <fstream>
#include <random>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::appendLittleEndian;
using test::errorOf;
using test::TempDir;
using test::writeBytes;

/// The simplest valid LZF stream: literal runs of at most 32 bytes.
std::string lzfLiterals(const std::string& raw) {
  std::string out;
  for (std::size_t i = 0; i < raw.size(); i += 32) {
    const std::size_t len = std::min<std::size_t>(32, raw.size() - i);
    out.push_back(static_cast<char>(len - 1));
    out.append(raw, i, len);
  }
  return out;
}

/// A tiny LZF compressor (greedy, brute-force match search within the 8 KiB window): enough to
/// produce back references of every length class for the decompressor to follow.
std::string lzfCompress(const std::string& raw) {
  std::string out, literal;
  auto flush = [&] {
    for (std::size_t i = 0; i < literal.size(); i += 32) {
      const std::size_t len = std::min<std::size_t>(32, literal.size() - i);
      out.push_back(static_cast<char>(len - 1));
      out.append(literal, i, len);
    }
    literal.clear();
  };
  std::size_t i = 0;
  while (i < raw.size()) {
    std::size_t bestLen = 0, bestBack = 0;
    for (std::size_t back = 1; back <= std::min<std::size_t>(i, 8192); ++back) {
      std::size_t len = 0;
      while (i + len < raw.size() && len < 264 && raw[i + len] == raw[i - back + len]) ++len;
      if (len > bestLen) bestLen = len, bestBack = back;
    }
    if (bestLen < 3) {
      literal.push_back(raw[i++]);
      continue;
    }
    flush();
    const std::size_t len = bestLen - 2, off = bestBack - 1;
    if (len < 7) {
      out.push_back(static_cast<char>((len << 5) | (off >> 8)));
    } else {
      out.push_back(static_cast<char>((7 << 5) | (off >> 8)));
      out.push_back(static_cast<char>(len - 7));
    }
    out.push_back(static_cast<char>(off & 0xff));
    i += bestLen;
  }
  flush();
  return out;
}

TEST(Lzf, LiteralAndBackReferenceStreamsDecompressExactly) {
  std::string raw;
  for (int i = 0; i < 3000; ++i) raw.push_back(static_cast<char>((i * 7) % 13 + (i / 500)));
  raw += std::string(600, 'a');  // a long run: overlapping references
  for (const std::string& packed : {lzfLiterals(raw), lzfCompress(raw)}) {
    std::string back(raw.size(), '\0');
    ASSERT_TRUE(lzfDecompress(reinterpret_cast<const unsigned char*>(packed.data()), packed.size(),
                              reinterpret_cast<unsigned char*>(back.data()), back.size()));
    EXPECT_EQ(back, raw);
  }
  EXPECT_LT(lzfCompress(raw).size(), raw.size() / 2);  // it did use back references
}

/// liblzf's own compression of `raw` (the compressor PCL and Open3D bundle): its hash-table
/// matcher gives other streams than lzfCompress above.
std::string libraryCompress(const std::string& raw) {
  std::string out(raw.size() + raw.size() / 16 + 64, '\0');  // LZF's worst case: +1 per 32
  const unsigned n = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), out.data(),
                                  static_cast<unsigned>(out.size()));
  out.resize(n);
  return out;
}

TEST(Lzf, StreamsOfTheLibraryDecompressExactly) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 255);
  std::string noise, runs, mixed;
  for (int i = 0; i < 70000; ++i) noise.push_back(static_cast<char>(byte(rng)));
  for (int i = 0; i < 70000; ++i) runs.push_back(static_cast<char>(i / 1000));
  for (int i = 0; i < 70000; ++i)
    mixed.push_back(static_cast<char>(i % 3 == 0 ? byte(rng) : (i * 7) % 13));
  for (const std::string* raw : {&noise, &runs, &mixed}) {
    const std::string packed = libraryCompress(*raw);
    ASSERT_GT(packed.size(), 0u);
    std::string back(raw->size(), '\0');
    ASSERT_TRUE(lzfDecompress(reinterpret_cast<const unsigned char*>(packed.data()), packed.size(),
                              reinterpret_cast<unsigned char*>(back.data()), back.size()));
    EXPECT_EQ(back, *raw);
    // One byte too few or too many in the output is refused.
    EXPECT_FALSE(lzfDecompress(reinterpret_cast<const unsigned char*>(packed.data()), packed.size(),
                               reinterpret_cast<unsigned char*>(back.data()), back.size() - 1));
    std::string larger(raw->size() + 1, '\0');
    EXPECT_FALSE(lzfDecompress(reinterpret_cast<const unsigned char*>(packed.data()), packed.size(),
                               reinterpret_cast<unsigned char*>(larger.data()), larger.size()));
  }
  EXPECT_LT(libraryCompress(runs).size(), runs.size() / 20);
}

TEST(Lzf, EmptyStreams) {
  unsigned char in[1] = {0}, out[1];
  EXPECT_TRUE(lzfDecompress(in, 0, out, 0));
  EXPECT_FALSE(lzfDecompress(in, 0, out, 1));
  const unsigned char literal[] = {0x00, 'a'};
  EXPECT_FALSE(lzfDecompress(literal, sizeof literal, out, 0));
}

TEST(Lzf, CorruptStreamsAreRefused) {
  unsigned char out[16];
  const unsigned char refBeforeStart[] = {0x20, 0x05};  // copies from before the output
  EXPECT_FALSE(lzfDecompress(refBeforeStart, sizeof refBeforeStart, out, sizeof out));
  const unsigned char literalTooLong[] = {0x1f, 'a'};  // 32 literal bytes promised, 1 given
  EXPECT_FALSE(lzfDecompress(literalTooLong, sizeof literalTooLong, out, sizeof out));
  const unsigned char tooShort[] = {0x00, 'a'};  // 1 byte where 16 are expected
  EXPECT_FALSE(lzfDecompress(tooShort, sizeof tooShort, out, sizeof out));
  const unsigned char overflow[] = {0x00, 'a', 0xe0, 0xff, 0x00};  // longer than the output
  EXPECT_FALSE(lzfDecompress(overflow, sizeof overflow, out, sizeof out));
}

// Three points with normals, a packed colour, an 8-byte integer label, a COUNT 2 field and a
// padding field; the same content in the three encodings.
const char kHeader[] =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
    "FIELDS x y z normal_x normal_y normal_z rgb label hist _\n"
    "SIZE 4 4 8 4 4 4 4 8 2 1\nTYPE F F F F F F F I U U\nCOUNT 1 1 1 1 1 1 1 1 2 1\n"
    "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n";

struct Point {
  float x, y;
  double z;
  float n[3];
  std::uint32_t rgb;
  std::int64_t label;
  std::uint16_t hist[2];
};
const Point kPoints[3] = {{1.5f, -2.0f, 1e6 + 0.25, {0, 0, 1}, 0x00ff8000u, -7, {1, 2}},
                          {0.0f, 0.0f, 0.0, {1, 0, 0}, 0x00000000u, 0, {3, 4}},
                          {-1.0f, 3.25f, -0.5, {0, 1, 0}, 0x000a0b0cu, 1ll << 40, {65535, 0}}};

std::string binaryRecords() {
  std::string s;
  for (const auto& p : kPoints) {
    appendLittleEndian(s, p.x), appendLittleEndian(s, p.y), appendLittleEndian(s, p.z);
    for (float v : p.n) appendLittleEndian(s, v);
    appendLittleEndian(s, p.rgb), appendLittleEndian(s, p.label), appendLittleEndian(s, p.hist[0]),
        appendLittleEndian(s, p.hist[1]);
    s.push_back('\0');
  }
  return s;
}

std::string structureOfArrays() {
  std::string s;
  for (const auto& p : kPoints) appendLittleEndian(s, p.x);
  for (const auto& p : kPoints) appendLittleEndian(s, p.y);
  for (const auto& p : kPoints) appendLittleEndian(s, p.z);
  for (int k = 0; k < 3; ++k)
    for (const auto& p : kPoints) appendLittleEndian(s, p.n[k]);
  for (const auto& p : kPoints) appendLittleEndian(s, p.rgb);
  for (const auto& p : kPoints) appendLittleEndian(s, p.label);
  for (const auto& p : kPoints) appendLittleEndian(s, p.hist[0]), appendLittleEndian(s, p.hist[1]);
  s += std::string(3, '\0');
  return s;
}

void expectPoints(const ReadResult& r) {
  const PointCloud& c = r.mesh.vertices;
  EXPECT_EQ(r.format, "pcd");
  ASSERT_EQ(c.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const Point& p = kPoints[i];
    EXPECT_EQ(c.positions[i], Eigen::Vector3d(p.x, p.y, p.z)) << i;
    EXPECT_EQ(c.normals[i], Eigen::Vector3f(p.n[0], p.n[1], p.n[2])) << i;
    EXPECT_EQ(c.colors[i], Eigen::Vector3f(static_cast<float>(((p.rgb >> 16) & 255) / 255.0),
                                           static_cast<float>(((p.rgb >> 8) & 255) / 255.0),
                                           static_cast<float>((p.rgb & 255) / 255.0)))
        << i;
    ASSERT_NE(c.scalar("label"), nullptr);
    EXPECT_EQ(c.scalar("label")->values[i], static_cast<double>(p.label));
    EXPECT_EQ(c.scalar("hist_1")->values[i], p.hist[1]);
  }
  EXPECT_EQ(c.scalar("label")->plyType, "double");
  EXPECT_EQ(c.scalar("hist_0")->plyType, "ushort");
  EXPECT_EQ(c.scalars.size(), 3u);  // label, hist_0, hist_1; the padding is skipped
}

TEST(PcdRead, BinaryAsciiAndCompressedWrittenByHand) {
  TempDir dir;
  writeBytes(dir / "b.pcd", std::string(kHeader) + "DATA binary\n" + binaryRecords());
  expectPoints(readPcd(dir / "b.pcd"));
  for (bool literalsOnly : {true, false}) {
    const std::string raw = structureOfArrays();
    const std::string packed = literalsOnly ? lzfLiterals(raw) : lzfCompress(raw);
    std::string f = std::string(kHeader) + "DATA binary_compressed\n";
    appendLittleEndian(f, static_cast<std::uint32_t>(packed.size()));
    appendLittleEndian(f, static_cast<std::uint32_t>(raw.size()));
    writeBytes(dir / "c.pcd", f + packed);
    expectPoints(readPcd(dir / "c.pcd"));
  }
  // ascii: the packed colour as the integer (its TYPE is U here) and as PCL's float bits.
  std::string ascii = std::string(kHeader) + "DATA ascii\n";
  ascii += "1.5 -2 1000000.25 0 0 1 16744448 -7 1 2 0\n0 0 0 1 0 0 0 0 3 4 0\n";
  ascii += "-1 3.25 -0.5 0 1 0 658188 1099511627776 65535 0 0\n";
  std::string asciiU = ascii;
  const auto at = asciiU.find("TYPE F F F F F F F I U U");
  asciiU.replace(at, 24, "TYPE F F F F F F U I U U");
  writeBytes(dir / "a.pcd", asciiU);
  expectPoints(readPcd(dir / "a.pcd"));
}

TEST(PcdRead, CompressedWithTheLibraryReadsAsBinary) {
  TempDir dir;
  const std::string raw = structureOfArrays();
  const std::string packed = libraryCompress(raw);
  std::string f = std::string(kHeader) + "DATA binary_compressed\n";
  appendLittleEndian(f, static_cast<std::uint32_t>(packed.size()));
  appendLittleEndian(f, static_cast<std::uint32_t>(raw.size()));
  writeBytes(dir / "c.pcd", f + packed);
  expectPoints(readPcd(dir / "c.pcd"));
}

/// The compressed block of a PCD file written by Open3D 0.16.1 (WritePointCloud with
/// Compressed, Debian's libopen3d-dev): 40 points, x = 0.25 i, y = 1.5 - 0.125 (i mod 7),
/// z = 0.5 (i mod 3), normal (0, 0, 1), colour ((i mod 5) / 4, (i mod 3) / 2, 1).
const unsigned char kOpen3dBlock[] = {
    0x13, 0x01, 0x00, 0x00, 0x60, 0x04, 0x00, 0x00, 0x01, 0x00, 0x00, 0x40, 0x00, 0x01, 0x80, 0x3e,
    0x20, 0x05, 0x03, 0x3f, 0x00, 0x00, 0x40, 0x20, 0x03, 0x00, 0x80, 0x20, 0x03, 0x00, 0xa0, 0x20,
    0x03, 0x00, 0xc0, 0x20, 0x03, 0x00, 0xe0, 0x20, 0x03, 0x04, 0x00, 0x40, 0x00, 0x00, 0x10, 0x20,
    0x03, 0x00, 0x20, 0x20, 0x03, 0x00, 0x30, 0x20, 0x03, 0x00, 0x40, 0x20, 0x03, 0x00, 0x50, 0x20,
    0x03, 0x00, 0x60, 0x20, 0x03, 0x00, 0x70, 0x20, 0x03, 0x00, 0x80, 0x20, 0x03, 0x00, 0x88, 0x20,
    0x03, 0x00, 0x90, 0x20, 0x03, 0x00, 0x98, 0x20, 0x03, 0x00, 0xa0, 0x20, 0x03, 0x00, 0xa8, 0x20,
    0x03, 0x00, 0xb0, 0x20, 0x03, 0x00, 0xb8, 0x20, 0x03, 0x00, 0xc0, 0x20, 0x03, 0x00, 0xc8, 0x20,
    0x03, 0x00, 0xd0, 0x20, 0x03, 0x00, 0xd8, 0x20, 0x03, 0x00, 0xe0, 0x20, 0x03, 0x00, 0xe8, 0x20,
    0x03, 0x00, 0xf0, 0x20, 0x03, 0x00, 0xf8, 0x20, 0x03, 0x04, 0x00, 0x41, 0x00, 0x00, 0x04, 0x20,
    0x03, 0x00, 0x08, 0x20, 0x03, 0x00, 0x0c, 0x20, 0x03, 0x00, 0x10, 0x20, 0x03, 0x00, 0x14, 0x20,
    0x03, 0x00, 0x18, 0x20, 0x03, 0x00, 0x1c, 0x20, 0x03, 0x40, 0x87, 0x00, 0xb0, 0x20, 0x87, 0x40,
    0x93, 0x00, 0x90, 0x20, 0x07, 0x40, 0x9f, 0x00, 0x60, 0x20, 0x07, 0x40, 0xab, 0xe0, 0x7b, 0x1b,
    0x60, 0x00, 0x20, 0x8f, 0x40, 0x97, 0x60, 0x00, 0xe0, 0x87, 0x0b, 0xe0, 0xff, 0x00, 0xe0, 0x2e,
    0x00, 0x41, 0xd7, 0xe0, 0x91, 0x03, 0x00, 0xff, 0x20, 0xd5, 0x00, 0xff, 0x23, 0x82, 0x06, 0xff,
    0xff, 0x80, 0x00, 0xff, 0x00, 0xbf, 0x20, 0x0b, 0x00, 0xff, 0x20, 0x0b, 0x20, 0x13, 0x23, 0xb6,
    0x01, 0xff, 0x80, 0x20, 0x13, 0x00, 0xff, 0x20, 0x13, 0x40, 0x01, 0x00, 0x80, 0x20, 0x13, 0x00,
    0xff, 0x20, 0x13, 0x00, 0x00, 0x20, 0x13, 0x00, 0x80, 0x20, 0x13, 0x20, 0x24, 0x20, 0x26, 0x20,
    0x0b, 0x20, 0x13, 0x20, 0x1c, 0xe0, 0x4d, 0x3b, 0x01, 0xff, 0x00,
};

TEST(PcdRead, CompressedFileWrittenByOpen3D) {
  // Open3D stores colours as 8-bit channels: within one step of the colour it was given.
  constexpr float kEightBitStep = 1.0f / 255.0f;
  TempDir dir;
  const std::string header =
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z normal_x normal_y "
      "normal_z rgb\nSIZE 4 4 4 4 4 4 4\nTYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH 40\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 40\nDATA binary_compressed\n";
  writeBytes(dir / "o3d.pcd", header + std::string(reinterpret_cast<const char*>(kOpen3dBlock),
                                                   sizeof kOpen3dBlock));
  const ReadResult r = readPcd(dir / "o3d.pcd");
  const PointCloud& c = r.mesh.vertices;
  ASSERT_EQ(c.size(), 40u);
  ASSERT_TRUE(c.hasNormals());
  ASSERT_TRUE(c.hasColors());
  for (int i = 0; i < 40; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(c.positions[std::size_t(i)],
              Eigen::Vector3d(0.25 * i, 1.5 - 0.125 * (i % 7), 0.5 * (i % 3)));
    EXPECT_EQ(c.normals[std::size_t(i)], Eigen::Vector3f(0, 0, 1));
    const Eigen::Vector3f colour((i % 5) / 4.0f, (i % 3) / 2.0f, 1.0f);
    EXPECT_LE((c.colors[std::size_t(i)] - colour).cwiseAbs().maxCoeff(), kEightBitStep);
  }
}

TEST(PcdRead, AsciiFloatPackedColourAndOrganisedNaNs) {
  TempDir dir;
  float packed;
  const std::uint32_t rgb = 0x00ff8000u;
  std::memcpy(&packed, &rgb, 4);
  char text[64];
  std::snprintf(text, sizeof text, "%.9g", packed);
  writeBytes(dir / "f.pcd", std::string("VERSION .7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                        "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 ") +
                                text + "\nnan nan nan 0\n");
  EXPECT_NE(
      errorOf([&] { readPcd(dir / "f.pcd"); }).find("vertex 1: coordinate is not finite (nan)"),
      std::string::npos);
  ReadOptions drop;
  drop.dropInvalid = true;
  const ReadResult r = readPcd(dir / "f.pcd", drop);
  EXPECT_EQ(r.dropped, 1u);
  ASSERT_EQ(r.mesh.vertices.size(), 1u);
  EXPECT_EQ(r.mesh.vertices.colors[0],
            Eigen::Vector3f(1.0f, static_cast<float>(128 / 255.0), 0.0f));
}

TEST(PcdRead, BadFiles) {
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\n";
  std::string compressedLie = head + "POINTS 2\nDATA binary_compressed\n";
  appendLittleEndian(compressedLie, std::uint32_t{3});
  appendLittleEndian(compressedLie, std::uint32_t{24});
  compressedLie += std::string(
      "\x02"
      "abc",
      4);
  // No points but a non-empty stream: liblzf was once handed a null output (fuzz_pcd).
  std::string compressedEmpty = head + "POINTS 0\nDATA binary_compressed\n";
  appendLittleEndian(compressedEmpty, std::uint32_t{3});
  appendLittleEndian(compressedEmpty, std::uint32_t{0});
  compressedEmpty += std::string(
      "\x01"
      "AB",
      3);
  std::string compressedHuge = head + "POINTS 1000000000\nDATA binary_compressed\n";
  appendLittleEndian(compressedHuge, std::uint32_t{4});
  appendLittleEndian(compressedHuge, std::uint32_t{4000000000u});
  compressedHuge += "abcd";
  const std::vector<test::BadFile> cases = {
      {"empty", "", "empty file"},
      {"nodata", head, "no DATA line"},
      {"sizes", "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 0\nDATA ascii\n",
       "3 FIELDS but 2 SIZE"},
      {"type", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nPOINTS 0\nDATA ascii\n", "unknown TYPE 'Q'"},
      {"sizetype", "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nPOINTS 0\nDATA ascii\n",
       "SIZE 2 does not fit TYPE F"},
      {"noz", "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 0\nDATA ascii\n", "no field 'z'"},
      {"encoding", head + "POINTS 2\nDATA zip\n", "unknown DATA 'zip'"},
      {"toomany", head + "POINTS 1000000000000000\nDATA binary\n" + std::string(24, '\0'),
       "header declares 1000000000000000 points but the file holds at most 2"},
      {"asciitoomany", head + "POINTS 1000\nDATA ascii\n1 2 3\n", "holds at most"},
      {"truncated", head + "POINTS 2\nDATA ascii\n1 2 3\n4 5      \n", "truncated in point 1"},
      {"word", head + "POINTS 2\nDATA ascii\n1 2 3\n4 five 6\n", "point 1: 'five' is not a number"},
      {"lie", compressedLie, "the compressed block is corrupt"},
      {"huge", compressedHuge, "holds"},
      {"emptystream", compressedEmpty, "the compressed block is corrupt"},
      {"garbage", std::string("\x89PNG\r\n\x1a\n", 8), "not a PCD file"},
  };
  TempDir dir;
  test::expectRefused(dir, ".pcd", cases, [](const fs::path& p) { readPcd(p); });
}

}  // namespace
}  // namespace pf::pointcloud
