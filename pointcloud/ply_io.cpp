#include "pointcloud/ply_io.h"

#include "pointcloud/ply_header.h"
#include "pointcloud/ply_vertices.h"
#include "pointcloud/progress.h"
#include "pointcloud/text_numbers.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

std::string plural(const std::string& element) {
  if (element == "vertex") return "vertices";
  if (element == "face") return "faces";
  return "'" + element + "' elements";
}

/// The body decoder state shared by the ascii and binary readers.
struct BodyReader {
  const std::string& file;
  const PlyHeader& header;
  const ReadOptions& options;
  ReadResult& result;
  std::uint64_t vertexCount = 0;
  std::vector<std::uint32_t> polygon;  // scratch for one face

  PlyVertexRoles prepareVertices(const PlyElement& e) {
    PointCloud& c = result.mesh.vertices;
    PlyVertexRoles roles = plyVertexRoles(file, e.properties, c);
    preparePlyVertices(roles, static_cast<std::size_t>(e.count), c);
    return roles;
  }

  void addPolygon(std::uint64_t face, std::size_t count) {
    if (count < 3)
      throw InputError(file + ": face " + std::to_string(face) + ": has " + std::to_string(count) +
                       " vertices (at least 3 needed)");
    for (std::size_t k = 0; k + 2 < count; ++k)
      result.mesh.faces.push_back({polygon[0], polygon[k + 1], polygon[k + 2]});
  }

  std::uint32_t checkIndex(std::uint64_t face, double index) const {
    if (!(index >= 0.0 && index < static_cast<double>(vertexCount)) || index != std::floor(index))
      throw InputError(file + ": face " + std::to_string(face) + ": vertex index " +
                       formatIndex(index) + " out of range (" + std::to_string(vertexCount) +
                       " vertices)");
    return static_cast<std::uint32_t>(index);
  }

  static std::string formatIndex(double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e18) return std::to_string(static_cast<long long>(v));
    return std::to_string(v);
  }

  RangeGrid prepareGrid(const PlyElement& e) const {
    if (header.numCols < 0 || header.numRows < 0)
      throw InputError(file + ": range_grid element without 'obj_info num_cols' and 'num_rows'");
    if (saturatingMultiply(static_cast<std::uint64_t>(header.numCols),
                           static_cast<std::uint64_t>(header.numRows)) != e.count)
      throw InputError(file + ": range_grid has " + std::to_string(e.count) +
                       " cells but obj_info says " + std::to_string(header.numCols) + " x " +
                       std::to_string(header.numRows));
    RangeGrid grid;
    grid.cols = header.numCols;
    grid.rows = header.numRows;
    grid.pixelToPoint.assign(static_cast<std::size_t>(e.count), -1);
    return grid;
  }

  std::int64_t checkPixel(std::uint64_t cell, std::size_t count, double index) const {
    if (count > 1)
      throw InputError(file + ": range_grid " + std::to_string(cell) + ": " +
                       std::to_string(count) + " indices (0 or 1 expected)");
    if (count == 0) return -1;
    if (!(index >= 0.0 && index < static_cast<double>(vertexCount)) || index != std::floor(index))
      throw InputError(file + ": range_grid " + std::to_string(cell) + ": vertex index " +
                       formatIndex(index) + " out of range (" + std::to_string(vertexCount) +
                       " vertices)");
    return static_cast<std::int64_t>(index);
  }

  const PlyProperty* faceList(const PlyElement& e) const {
    const PlyProperty* list = nullptr;
    for (const auto& p : e.properties)
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        if (!p.isList) throw InputError(file + ": face property " + p.name + " is not a list");
        if (!plyTypeIsInteger(p.type))
          throw InputError(file + ": face property " + p.name + " has non-integer type '" +
                           p.typeName + "'");
        list = &p;
      }
    if (!list) throw InputError(file + ": face element has no vertex_indices list");
    if (vertexCount > std::numeric_limits<std::uint32_t>::max())
      throw InputError(file + ": faces index more than 2^32 vertices");
    return list;
  }

  const PlyProperty* gridList(const PlyElement& e) const {
    for (const auto& p : e.properties)
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        if (!p.isList)
          throw InputError(file + ": range_grid property " + p.name + " is not a list");
        return &p;
      }
    throw InputError(file + ": range_grid element has no vertex_indices list");
  }
};

// ---- binary ----

void readBinaryBody(BodyReader& br, const char* data, std::size_t size) {
  const bool swap = (br.header.encoding == PlyEncoding::BinaryBigEndian) == kPlyHostLittleEndian;
  const std::string& file = br.file;
  std::size_t pos = br.header.bodyOffset;
  for (const PlyElement& e : br.header.elements) {
    const std::uint64_t remaining = size - pos;
    const std::uint64_t minRecord = e.minRecordBytes();
    if (minRecord > 0 && saturatingMultiply(e.count, minRecord) > remaining)
      throw InputError(file + ": header declares " + std::to_string(e.count) + " " +
                       plural(e.name) + " but the file holds at most " +
                       std::to_string(remaining / minRecord));
    const std::uint64_t step = e.count / 100 + 1;
    const std::string stage = "reading " + plural(e.name);
    auto truncated = [&](std::uint64_t i) {
      return InputError(file + ": truncated in " + e.name + " " + std::to_string(i));
    };
    // Reads a list's count at `p`, checking that its entries fit.
    auto listCount = [&](const PlyProperty& p, std::size_t at, std::uint64_t i) -> std::size_t {
      const double c = loadPlyValue(data + at, p.countType, swap);
      if (c < 0)
        throw InputError(file + ": " + e.name + " " + std::to_string(i) + ": negative list count");
      const auto n = static_cast<std::uint64_t>(c);
      if (saturatingMultiply(n, plyTypeSize(p.type)) > size - at - plyTypeSize(p.countType))
        throw truncated(i);
      return static_cast<std::size_t>(n);
    };
    if (e.name == "vertex") {
      br.vertexCount = e.count;
      const PlyVertexRoles roles = br.prepareVertices(e);
      PointCloud& c = br.result.mesh.vertices;
      if (e.fixedSize()) {
        const std::vector<PlyField> fields = plyFields(e);
        const auto record = static_cast<std::size_t>(minRecord);
        for (std::uint64_t i0 = 0; i0 < e.count; i0 += step) {
          reportProgress(br.options.progress, stage, double(i0) / double(e.count));
          const std::uint64_t n = std::min(e.count - i0, step);
          decodePlyVertexRecords(fields, record, roles, swap, data + pos + i0 * record, i0, n, c);
        }
        pos += static_cast<std::size_t>(e.count * record);
      } else {
        for (std::uint64_t i = 0; i < e.count; ++i) {
          if (i % step == 0)
            reportProgress(br.options.progress, stage, double(i) / double(e.count));
          for (std::size_t k = 0; k < e.properties.size(); ++k) {
            const PlyProperty& p = e.properties[k];
            if (p.isList) {
              if (size - pos < plyTypeSize(p.countType)) throw truncated(i);
              const std::size_t n = listCount(p, pos, i);
              pos += plyTypeSize(p.countType) + n * plyTypeSize(p.type);
            } else {
              if (size - pos < plyTypeSize(p.type)) throw truncated(i);
              storePlyVertexValue(c, roles, k, i, loadPlyValue(data + pos, p.type, swap));
              pos += plyTypeSize(p.type);
            }
          }
        }
      }
    } else if (e.name == "face" || e.name == "range_grid") {
      const bool isFace = e.name == "face";
      const PlyProperty* list = isFace ? br.faceList(e) : br.gridList(e);
      RangeGrid grid;
      if (isFace)
        br.result.mesh.faces.reserve(static_cast<std::size_t>(e.count));
      else
        grid = br.prepareGrid(e);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const PlyProperty& p : e.properties) {
          if (!p.isList) {
            if (size - pos < plyTypeSize(p.type)) throw truncated(i);
            pos += plyTypeSize(p.type);
            continue;
          }
          if (size - pos < plyTypeSize(p.countType)) throw truncated(i);
          const std::size_t n = listCount(p, pos, i);
          pos += plyTypeSize(p.countType);
          const std::size_t width = plyTypeSize(p.type);
          if (&p == list) {
            if (isFace) {
              br.polygon.resize(n);
              for (std::size_t k = 0; k < n; ++k)
                br.polygon[k] =
                    br.checkIndex(i, loadPlyValue(data + pos + k * width, p.type, swap));
              br.addPolygon(i, n);
            } else {
              const double index = n == 1 ? loadPlyValue(data + pos, p.type, swap) : 0.0;
              grid.pixelToPoint[static_cast<std::size_t>(i)] = br.checkPixel(i, n, index);
            }
          }
          pos += n * width;
        }
      }
      if (!isFace) br.result.mesh.vertices.rangeGrid = std::move(grid);
    } else if (e.fixedSize()) {
      pos += static_cast<std::size_t>(e.count * minRecord);
    } else {
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const PlyProperty& p : e.properties) {
          if (p.isList) {
            if (size - pos < plyTypeSize(p.countType)) throw truncated(i);
            const std::size_t n = listCount(p, pos, i);
            pos += plyTypeSize(p.countType) + n * plyTypeSize(p.type);
          } else {
            if (size - pos < plyTypeSize(p.type)) throw truncated(i);
            pos += plyTypeSize(p.type);
          }
        }
      }
    }
  }
}

// ---- ascii ----

struct Tokens {
  const char* p;
  const char* end;
  bool next(std::string_view& token) {
    while (p < end &&
           (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == '\v' || *p == '\f'))
      ++p;
    if (p == end) return false;
    const char* start = p;
    while (p < end &&
           !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == '\v' || *p == '\f'))
      ++p;
    token = std::string_view(start, static_cast<std::size_t>(p - start));
    return true;
  }
};

/// Parses one ascii value; integers are parsed exactly (values above 2^53 would not be exact
/// through a double parse), "nan" and "inf" are accepted so that the caller can name them.
bool parseNumber(std::string_view token, PlyType type, double& value) {
  if (plyTypeIsInteger(type)) {
    long long v = 0;
    if (parseWholeNumber(token, v)) {
      value = static_cast<double>(v);
      return true;
    }
  }
  if (type == PlyType::Float32) {
    // A float property is the float nearest to the text, not the double nearest to it.
    float f = 0.0f;
    const bool parsed = parseWholeNumber(token, f);
    value = f;
    return parsed;
  }
  return parseWholeNumber(token, value);
}

void readAsciiBody(BodyReader& br, const char* data, std::size_t size) {
  const std::string& file = br.file;
  Tokens tokens{data + br.header.bodyOffset, data + size};
  for (const PlyElement& e : br.header.elements) {
    const std::uint64_t remaining = static_cast<std::uint64_t>(tokens.end - tokens.p);
    // Every value takes at least one character and one separator (the last one may end the file).
    const std::uint64_t minValues = e.properties.size();
    if (minValues > 0 && saturatingMultiply(e.count, 2 * minValues) > remaining + 1)
      throw InputError(file + ": header declares " + std::to_string(e.count) + " " +
                       plural(e.name) + " but the file holds at most " +
                       std::to_string((remaining + 1) / (2 * minValues)));
    const std::uint64_t step = e.count / 100 + 1;
    const std::string stage = "reading " + plural(e.name);
    std::string_view token;
    auto value = [&](std::uint64_t i, PlyType type) -> double {
      if (!tokens.next(token))
        throw InputError(file + ": truncated in " + e.name + " " + std::to_string(i));
      double v;
      if (!parseNumber(token, type, v))
        throw InputError(file + ": " + e.name + " " + std::to_string(i) + ": '" +
                         std::string(token.substr(0, 40)) + "' is not a number");
      return v;
    };
    auto count = [&](std::uint64_t i, const PlyProperty& p) -> std::size_t {
      const double c = value(i, p.countType);
      if (!(c >= 0) || c != std::floor(c))
        throw InputError(file + ": " + e.name + " " + std::to_string(i) + ": bad list count '" +
                         std::string(token) + "'");
      if (c > double(tokens.end - tokens.p))
        throw InputError(file + ": truncated in " + e.name + " " + std::to_string(i));
      return static_cast<std::size_t>(c);
    };
    if (e.name == "vertex") {
      br.vertexCount = e.count;
      const PlyVertexRoles roles = br.prepareVertices(e);
      PointCloud& c = br.result.mesh.vertices;
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          if (p.isList) {
            const std::size_t n = count(i, p);
            for (std::size_t j = 0; j < n; ++j) value(i, p.type);
          } else {
            storePlyVertexValue(c, roles, k, static_cast<std::size_t>(i), value(i, p.type));
          }
        }
      }
    } else if (e.name == "face" || e.name == "range_grid") {
      const bool isFace = e.name == "face";
      const PlyProperty* list = isFace ? br.faceList(e) : br.gridList(e);
      RangeGrid grid;
      if (isFace)
        br.result.mesh.faces.reserve(static_cast<std::size_t>(e.count));
      else
        grid = br.prepareGrid(e);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const PlyProperty& p : e.properties) {
          if (!p.isList) {
            value(i, p.type);
            continue;
          }
          const std::size_t n = count(i, p);
          if (&p != list) {
            for (std::size_t j = 0; j < n; ++j) value(i, p.type);
          } else if (isFace) {
            br.polygon.resize(n);
            for (std::size_t j = 0; j < n; ++j) br.polygon[j] = br.checkIndex(i, value(i, p.type));
            br.addPolygon(i, n);
          } else {
            double index = 0.0;
            for (std::size_t j = 0; j < n; ++j) index = value(i, p.type);
            grid.pixelToPoint[static_cast<std::size_t>(i)] = br.checkPixel(i, n, index);
          }
        }
      }
      if (!isFace) br.result.mesh.vertices.rangeGrid = std::move(grid);
    } else if (!e.properties.empty()) {  // an element without properties holds no bytes
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const PlyProperty& p : e.properties) {
          const std::size_t n = p.isList ? count(i, p) : 1;
          for (std::size_t j = 0; j < n; ++j) value(i, p.type);
        }
      }
    }
  }
}

}  // namespace

ReadResult readPly(const fs::path& path, const ReadOptions& options) {
  const std::string file = path.string();
  FileBytes bytes(path);
  if (bytes.size() == 0) throw InputError(file + ": empty file");
  const PlyHeader header = parsePlyHeader(file, bytes.data(), bytes.size());
  ReadResult result;
  result.comments = header.comments;
  result.format = header.encoding == PlyEncoding::Ascii                ? "ply-ascii"
                  : header.encoding == PlyEncoding::BinaryLittleEndian ? "ply-binary-le"
                                                                       : "ply-binary-be";
  bool hasVertex = false;
  for (const auto& e : header.elements) hasVertex |= e.name == "vertex";
  if (!hasVertex) throw InputError(file + ": no vertex element");
  BodyReader br{file, header, options, result, 0, {}};
  // Faces and the range grid may come before the vertices: index checks need the count first.
  for (const auto& e : header.elements)
    if (e.name == "vertex") br.vertexCount = e.count;
  if (header.encoding == PlyEncoding::Ascii)
    readAsciiBody(br, bytes.data(), bytes.size());
  else
    readBinaryBody(br, bytes.data(), bytes.size());
  reportProgress(options.progress, "reading vertices", 1.0);
  applyInvalidPolicy(file, result, options);
  return result;
}

}  // namespace pf::pointcloud
