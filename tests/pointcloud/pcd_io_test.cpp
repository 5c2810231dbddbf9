// Tests of pointcloud/pcd_io.h: PCD files written by hand in the three encodings (the
// compressed one with a literal-only and with a back-referencing LZF stream), LZF itself, and
// bad files.

#include "pointcloud/pcd_io.h"

#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <typename T>
void append(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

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
    append(s, p.x), append(s, p.y), append(s, p.z);
    for (float v : p.n) append(s, v);
    append(s, p.rgb), append(s, p.label), append(s, p.hist[0]), append(s, p.hist[1]);
    s.push_back('\0');
  }
  return s;
}

std::string structureOfArrays() {
  std::string s;
  for (const auto& p : kPoints) append(s, p.x);
  for (const auto& p : kPoints) append(s, p.y);
  for (const auto& p : kPoints) append(s, p.z);
  for (int k = 0; k < 3; ++k)
    for (const auto& p : kPoints) append(s, p.n[k]);
  for (const auto& p : kPoints) append(s, p.rgb);
  for (const auto& p : kPoints) append(s, p.label);
  for (const auto& p : kPoints) append(s, p.hist[0]), append(s, p.hist[1]);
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
    append(f, static_cast<std::uint32_t>(packed.size()));
    append(f, static_cast<std::uint32_t>(raw.size()));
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
  append(compressedLie, std::uint32_t{3});
  append(compressedLie, std::uint32_t{24});
  compressedLie += std::string(
      "\x02"
      "abc",
      4);
  std::string compressedHuge = head + "POINTS 1000000000\nDATA binary_compressed\n";
  append(compressedHuge, std::uint32_t{4});
  append(compressedHuge, std::uint32_t{4000000000u});
  compressedHuge += "abcd";
  struct Case {
    const char* name;
    std::string bytes;
    const char* expected;
  };
  const std::vector<Case> cases = {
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
      {"garbage", std::string("\x89PNG\r\n\x1a\n", 8), "not a PCD file"},
  };
  TempDir dir;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path path = dir / (std::string(c.name) + ".pcd");
    writeBytes(path, c.bytes);
    const std::string message = errorOf([&] { readPcd(path); });
    EXPECT_EQ(message.rfind(path.string() + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(c.expected), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace pf::pointcloud
