#include "pointcloud/ply_writer.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/ply_header.h"
#include "pointcloud/progress.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

/// Appends `v` as `type` (little endian) to `out`.
void putBinary(std::vector<char>& out, PlyType type, double v) {
  char b[8];
  std::size_t n = plyTypeSize(type);
  auto integer = [&](auto tag, double lo, double hi) {
    using T = decltype(tag);
    const T x = static_cast<T>(std::llround(std::clamp(v, lo, hi)));
    std::memcpy(b, &x, sizeof x);
  };
  switch (type) {
    case PlyType::Int8:
      integer(std::int8_t{}, -128, 127);
      break;
    case PlyType::UInt8:
      integer(std::uint8_t{}, 0, 255);
      break;
    case PlyType::Int16:
      integer(std::int16_t{}, -32768, 32767);
      break;
    case PlyType::UInt16:
      integer(std::uint16_t{}, 0, 65535);
      break;
    case PlyType::Int32:
      integer(std::int32_t{}, -2147483648.0, 2147483647.0);
      break;
    case PlyType::UInt32:
      integer(std::uint32_t{}, 0, 4294967295.0);
      break;
    case PlyType::Float32: {
      const float f = static_cast<float>(v);
      std::memcpy(b, &f, 4);
      break;
    }
    case PlyType::Float64:
      std::memcpy(b, &v, 8);
      break;
  }
  if (!kPlyHostLittleEndian) std::reverse(b, b + n);
  out.insert(out.end(), b, b + n);
}

/// Appends `v` as ascii text of `type` (shortest form that reads back to the same value).
void putAscii(std::vector<char>& out, PlyType type, double v) {
  char b[64];
  std::to_chars_result r;
  if (plyTypeIsInteger(type)) {
    double lo = 0, hi = 0;
    switch (type) {
      case PlyType::Int8:
        lo = -128, hi = 127;
        break;
      case PlyType::UInt8:
        lo = 0, hi = 255;
        break;
      case PlyType::Int16:
        lo = -32768, hi = 32767;
        break;
      case PlyType::UInt16:
        lo = 0, hi = 65535;
        break;
      case PlyType::Int32:
        lo = -2147483648.0, hi = 2147483647.0;
        break;
      default:
        lo = 0, hi = 4294967295.0;
        break;
    }
    r = std::to_chars(b, b + sizeof b, std::llround(std::clamp(v, lo, hi)));
  } else if (type == PlyType::Float32) {
    r = std::to_chars(b, b + sizeof b, static_cast<float>(v));
  } else {
    r = std::to_chars(b, b + sizeof b, v);
  }
  out.insert(out.end(), b, r.ptr);
}

// Not inlined on purpose: GCC 12's SLP vectorizer folds a vectorised double->float->double
// round trip into the identity, which would make every coordinate "fit".
[[gnu::noinline]] bool floatExact(double v) {
  volatile float f = static_cast<float>(v);
  return static_cast<double>(f) == v || std::isnan(v);
}

bool fitsFloat(const std::vector<Eigen::Vector3d>& positions) {
  for (const auto& p : positions)
    for (int k = 0; k < 3; ++k)
      if (!floatExact(p[k])) return false;
  return true;
}

std::string oneLine(const std::string& s) {
  std::string out = s;
  for (char& c : out)
    if (c == '\n' || c == '\r') c = ' ';
  return out;
}

}  // namespace

void writePlyWithFaces(const fs::path& path, const PointCloud& c,
                       const std::vector<Triangle>& faces, const WriteOptions& options) {
  checkConsistent(c);
  const std::string file = path.string();
  const std::size_t n = c.size();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (auto v : faces[f])
      if (v >= n)
        throw InputError(file + ": face " + std::to_string(f) + ": vertex index " +
                         std::to_string(v) + " out of range (" + std::to_string(n) + " vertices)");
  std::vector<PlyType> scalarTypes;
  for (const auto& s : c.scalars) {
    PlyType t;
    if (!parsePlyType(s.plyType, t))
      throw InputError(file + ": scalar '" + s.name + "' has unknown PLY type '" + s.plyType + "'");
    if (s.name.empty() || s.name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError(file + ": scalar name '" + s.name + "' is not a PLY property name");
    scalarTypes.push_back(t);
  }
  const PlyType positionType = fitsFloat(c.positions) ? PlyType::Float32 : PlyType::Float64;
  const bool ascii = options.ascii;

  PlyHeader header;
  header.encoding = ascii ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
  // The grid size lines are written from the grid itself (in place, so that a scan's header
  // keeps its order), and dropped when there is no grid: stale ones would mislead a reader.
  bool wroteCols = false, wroteRows = false;
  auto gridLine = [&](bool cols) {
    bool& wrote = cols ? wroteCols : wroteRows;
    if (!c.rangeGrid || wrote) return;
    wrote = true;
    header.comments.push_back(std::string("obj_info ") + (cols ? "num_cols " : "num_rows ") +
                              std::to_string(cols ? c.rangeGrid->cols : c.rangeGrid->rows));
  };
  for (const auto& raw : options.comments) {
    const std::string s = oneLine(raw);
    if (s.rfind("obj_info num_cols", 0) == 0)
      gridLine(true);
    else if (s.rfind("obj_info num_rows", 0) == 0)
      gridLine(false);
    else if (s.rfind("comment", 0) == 0 || s.rfind("obj_info", 0) == 0)
      header.comments.push_back(s);
    else
      header.comments.push_back("comment " + s);
  }
  gridLine(true);
  gridLine(false);
  PlyElement vertex{"vertex", n, {}};
  const std::string pt = plyTypeKeyword(positionType);
  for (const char* name : {"x", "y", "z"}) vertex.properties.push_back(plyScalarProperty(name, pt));
  if (c.hasNormals())
    for (const char* name : {"nx", "ny", "nz"})
      vertex.properties.push_back(plyScalarProperty(name, "float"));
  if (c.hasColors())
    for (const char* name : {"red", "green", "blue"})
      vertex.properties.push_back(plyScalarProperty(name, "uchar"));
  for (const auto& s : c.scalars) vertex.properties.push_back(plyScalarProperty(s.name, s.plyType));
  header.elements.push_back(std::move(vertex));
  if (!faces.empty()) header.elements.push_back({"face", faces.size(), {plyIndexListProperty()}});
  if (c.rangeGrid)
    header.elements.push_back(
        {"range_grid", c.rangeGrid->pixelToPoint.size(), {plyIndexListProperty()}});
  const std::string h = formatPlyHeader(header);

  AtomicFile out(path);
  out.write(h);
  auto put = ascii ? putAscii : putBinary;
  std::vector<char> buffer;
  constexpr std::size_t kFlushBytes = 1 << 20;  // write in large blocks, not value by value
  auto flush = [&](bool force) {
    if (buffer.size() >= kFlushBytes || (force && !buffer.empty())) {
      out.write(buffer.data(), buffer.size());
      buffer.clear();
    }
  };
  auto endRecord = [&] {
    if (ascii) {
      buffer.back() = '\n';  // replaces the last separator
    }
  };
  auto value = [&](PlyType t, double v) {
    put(buffer, t, v);
    if (ascii) buffer.push_back(' ');
  };
  const std::size_t step = n / 100 + 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % step == 0) reportProgress(options.progress, "writing vertices", double(i) / double(n));
    for (int k = 0; k < 3; ++k) value(positionType, c.positions[i][k]);
    if (c.hasNormals())
      for (int k = 0; k < 3; ++k) value(PlyType::Float32, c.normals[i][k]);
    if (c.hasColors())
      for (int k = 0; k < 3; ++k)
        value(PlyType::UInt8, std::isfinite(c.colors[i][k]) ? double(c.colors[i][k]) * 255.0 : 0.0);
    for (std::size_t s = 0; s < c.scalars.size(); ++s)
      value(scalarTypes[s], c.scalars[s].values[i]);
    endRecord();
    flush(false);
  }
  const std::size_t faceStep = faces.size() / 100 + 1;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (f % faceStep == 0)
      reportProgress(options.progress, "writing faces", double(f) / double(faces.size()));
    if (!ascii) {
      // The 13 bytes of a face copied at once, as putBinary would write them (count 3, then
      // three int32, indices beyond int32 clamped): value by value, the 6 * 10^6 faces of a
      // 10^6-point fan mesh took 0.15 s.
      char record[13];
      record[0] = 3;
      for (int k = 0; k < 3; ++k) {
        const std::int32_t v = std::int32_t(std::min<std::uint32_t>(
            faces[f][std::size_t(k)], std::uint32_t(std::numeric_limits<std::int32_t>::max())));
        std::memcpy(record + 1 + 4 * k, &v, sizeof v);
      }
      buffer.insert(buffer.end(), record, record + sizeof record);
      flush(false);
      continue;
    }
    value(PlyType::UInt8, 3);
    for (auto v : faces[f]) value(PlyType::Int32, v);
    endRecord();
    flush(false);
  }
  if (c.rangeGrid) {
    for (auto p : c.rangeGrid->pixelToPoint) {
      if (p < 0) {
        value(PlyType::UInt8, 0);
      } else {
        value(PlyType::UInt8, 1);
        value(PlyType::Int32, static_cast<double>(p));
      }
      endRecord();
      flush(false);
    }
  }
  flush(true);
  reportProgress(options.progress, "writing vertices", 1.0);
  out.commit();
}

void writePly(const fs::path& path, const TriangleMesh& mesh, const WriteOptions& options) {
  writePlyWithFaces(path, mesh.vertices, mesh.faces, options);
}

void writePly(const fs::path& path, const PointCloud& cloud, const WriteOptions& options) {
  writePlyWithFaces(path, cloud, {}, options);
}

}  // namespace pf::pointcloud
