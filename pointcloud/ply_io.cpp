#include "pointcloud/ply_io.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"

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

enum class Type : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parseType(std::string_view s, Type& type) {
  struct Name {
    const char* name;
    Type type;
  };
  static const Name kNames[] = {
      {"char", Type::Int8},      {"int8", Type::Int8},       {"uchar", Type::UInt8},
      {"uint8", Type::UInt8},    {"short", Type::Int16},     {"int16", Type::Int16},
      {"ushort", Type::UInt16},  {"uint16", Type::UInt16},   {"int", Type::Int32},
      {"int32", Type::Int32},    {"uint", Type::UInt32},     {"uint32", Type::UInt32},
      {"float", Type::Float32},  {"float32", Type::Float32}, {"double", Type::Float64},
      {"float64", Type::Float64}};
  for (const auto& n : kNames)
    if (s == n.name) {
      type = n.type;
      return true;
    }
  return false;
}

std::size_t typeSize(Type t) {
  switch (t) {
    case Type::Int8:
    case Type::UInt8:
      return 1;
    case Type::Int16:
    case Type::UInt16:
      return 2;
    case Type::Int32:
    case Type::UInt32:
    case Type::Float32:
      return 4;
    case Type::Float64:
      return 8;
  }
  return 0;
}

bool isInteger(Type t) {
  return t != Type::Float32 && t != Type::Float64;
}

/// Largest value of an integer type, used to scale integer colours to [0, 1].
double typeMax(Type t) {
  switch (t) {
    case Type::Int8:
      return 127.0;
    case Type::UInt8:
      return 255.0;
    case Type::Int16:
      return 32767.0;
    case Type::UInt16:
      return 65535.0;
    case Type::Int32:
      return 2147483647.0;
    case Type::UInt32:
      return 4294967295.0;
    default:
      return 1.0;
  }
}

constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

template <typename T>
T loadRaw(const char* p, bool swap) {
  T v;
  if (!swap) {
    std::memcpy(&v, p, sizeof(T));
    return v;
  }
  char b[sizeof(T)];
  for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
  std::memcpy(&v, b, sizeof(T));
  return v;
}

double loadValue(const char* p, Type t, bool swap) {
  switch (t) {
    case Type::Int8:
      return static_cast<std::int8_t>(*p);
    case Type::UInt8:
      return static_cast<std::uint8_t>(*p);
    case Type::Int16:
      return loadRaw<std::int16_t>(p, swap);
    case Type::UInt16:
      return loadRaw<std::uint16_t>(p, swap);
    case Type::Int32:
      return loadRaw<std::int32_t>(p, swap);
    case Type::UInt32:
      return loadRaw<std::uint32_t>(p, swap);
    case Type::Float32:
      return loadRaw<float>(p, swap);
    case Type::Float64:
      return loadRaw<double>(p, swap);
  }
  return 0.0;
}

enum class Encoding { Ascii, BinaryLittle, BinaryBig };

struct Property {
  std::string name;
  std::string typeName;  // as written, kept for ScalarField::plyType
  Type type = Type::Float32;
  bool isList = false;
  Type countType = Type::UInt8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  bool fixedSize() const {
    for (const auto& p : properties)
      if (p.isList) return false;
    return true;
  }
  /// Bytes of one record when no list has entries (the exact size when fixedSize()).
  std::uint64_t minRecordBytes() const {
    std::uint64_t n = 0;
    for (const auto& p : properties) n += typeSize(p.isList ? p.countType : p.type);
    return n;
  }
};

struct Header {
  Encoding encoding = Encoding::Ascii;
  std::vector<Element> elements;
  std::vector<std::string> comments;
  std::int64_t numCols = -1;
  std::int64_t numRows = -1;
  std::size_t bodyOffset = 0;
};

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

std::string plural(const std::string& element) {
  if (element == "vertex") return "vertices";
  if (element == "face") return "faces";
  return "'" + element + "' elements";
}

Header parseHeader(const std::string& file, const char* data, std::size_t size) {
  const std::string_view all(data, size);
  if (!(all.substr(0, 4) == "ply\n" || all.substr(0, 5) == "ply\r\n"))
    throw InputError(file + ": not a PLY file");
  Header header;
  bool sawFormat = false, sawCrlf = false, sawLf = false;
  Element* current = nullptr;
  std::size_t pos = 0;
  for (int lineNo = 1;; ++lineNo) {
    const std::size_t nl = all.find('\n', pos);
    if (nl == std::string_view::npos)
      throw InputError(file + ": truncated in header (no end_header line)");
    std::string_view line = all.substr(pos, nl - pos);
    pos = nl + 1;
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
      sawCrlf = true;
    } else {
      sawLf = true;
    }
    if (sawCrlf && sawLf)
      throw InputError(file + ": header line " + std::to_string(lineNo) +
                       ": mixes CRLF and LF line endings");
    if (lineNo == 1) continue;  // "ply"
    if (line.find('\0') != std::string_view::npos)
      throw InputError(file + ": header line " + std::to_string(lineNo) +
                       ": binary data in header");
    const auto words = splitWords(line);
    if (words.empty()) continue;
    const std::string where = file + ": header line " + std::to_string(lineNo) + ": ";
    const std::string_view key = words[0];
    if (key == "format") {
      if (words.size() < 2) throw InputError(where + "format without a value");
      if (words[1] == "ascii")
        header.encoding = Encoding::Ascii;
      else if (words[1] == "binary_little_endian")
        header.encoding = Encoding::BinaryLittle;
      else if (words[1] == "binary_big_endian")
        header.encoding = Encoding::BinaryBig;
      else
        throw InputError(where + "unknown format '" + std::string(words[1]) + "'");
      sawFormat = true;
    } else if (key == "comment" || key == "obj_info") {
      header.comments.emplace_back(line);
      if (key == "obj_info" && words.size() >= 3 &&
          (words[1] == "num_cols" || words[1] == "num_rows")) {
        std::int64_t v = -1;
        const auto r = std::from_chars(words[2].data(), words[2].data() + words[2].size(), v);
        if (r.ec != std::errc() || r.ptr != words[2].data() + words[2].size() || v < 0)
          throw InputError(where + "bad " + std::string(words[1]) + " '" + std::string(words[2]) +
                           "'");
        (words[1] == "num_cols" ? header.numCols : header.numRows) = v;
      }
    } else if (key == "element") {
      if (words.size() != 3) throw InputError(where + "expected 'element NAME COUNT'");
      Element e;
      e.name = std::string(words[1]);
      const auto r = std::from_chars(words[2].data(), words[2].data() + words[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != words[2].data() + words[2].size())
        throw InputError(where + "bad count '" + std::string(words[2]) + "' of element " + e.name);
      for (const auto& other : header.elements)
        if (other.name == e.name) throw InputError(where + "element " + e.name + " declared twice");
      header.elements.push_back(std::move(e));
      current = &header.elements.back();
    } else if (key == "property") {
      if (!current) throw InputError(where + "property before any element");
      Property p;
      if (words.size() >= 2 && words[1] == "list") {
        if (words.size() != 5)
          throw InputError(where + "expected 'property list COUNT_TYPE TYPE NAME'");
        if (!parseType(words[2], p.countType))
          throw InputError(where + "unknown property type '" + std::string(words[2]) + "'");
        if (!isInteger(p.countType))
          throw InputError(where + "list count type '" + std::string(words[2]) +
                           "' is not an integer type");
        if (!parseType(words[3], p.type))
          throw InputError(where + "unknown property type '" + std::string(words[3]) + "'");
        p.typeName = std::string(words[3]);
        p.name = std::string(words[4]);
        p.isList = true;
      } else {
        if (words.size() != 3) throw InputError(where + "expected 'property TYPE NAME'");
        if (!parseType(words[1], p.type))
          throw InputError(where + "unknown property type '" + std::string(words[1]) + "'");
        p.typeName = std::string(words[1]);
        p.name = std::string(words[2]);
      }
      for (const auto& other : current->properties)
        if (other.name == p.name)
          throw InputError(where + "property " + p.name + " declared twice in " + current->name);
      current->properties.push_back(std::move(p));
    } else if (key == "end_header") {
      break;
    } else {
      throw InputError(where + "unexpected '" + std::string(key) + "'");
    }
  }
  if (!sawFormat) throw InputError(file + ": header has no format line");
  header.bodyOffset = pos;
  return header;
}

/// What a vertex property is read into.
enum class Role { X, Y, Z, NX, NY, NZ, R, G, B, Ignore, Scalar };

struct VertexLayout {
  std::vector<Role> roles;       // per property
  std::vector<int> scalarIndex;  // per property: index into the cloud's scalars, or -1
  bool hasNormals = false;
  bool hasColors = false;
  std::vector<double> colorScale;  // per property (R/G/B): divisor
};

VertexLayout vertexLayout(const std::string& file, const Element& e, PointCloud& cloud) {
  VertexLayout layout;
  int found[9] = {};
  const char* names[9] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
  for (const auto& p : e.properties) {
    int role = -1;
    for (int r = 0; r < 9; ++r)
      if (p.name == names[r]) role = r;
    if (role >= 0 && p.isList)
      throw InputError(file + ": vertex property " + p.name + " is a list, expected a number");
    if (role >= 0) found[role]++;
  }
  for (int r = 0; r < 3; ++r)
    if (!found[r]) throw InputError(file + ": vertex element has no '" + names[r] + "' property");
  layout.hasNormals = found[3] && found[4] && found[5];
  layout.hasColors = found[6] && found[7] && found[8];
  for (const auto& p : e.properties) {
    Role role = Role::Scalar;
    int scalar = -1;
    double scale = 1.0;
    if (p.isList)
      role = Role::Ignore;
    else if (p.name == "x")
      role = Role::X;
    else if (p.name == "y")
      role = Role::Y;
    else if (p.name == "z")
      role = Role::Z;
    else if (layout.hasNormals && p.name == "nx")
      role = Role::NX;
    else if (layout.hasNormals && p.name == "ny")
      role = Role::NY;
    else if (layout.hasNormals && p.name == "nz")
      role = Role::NZ;
    else if (layout.hasColors && (p.name == "red" || p.name == "green" || p.name == "blue")) {
      role = p.name == "red" ? Role::R : p.name == "green" ? Role::G : Role::B;
      if (isInteger(p.type)) scale = typeMax(p.type);
    } else if (p.name == "alpha")
      role = Role::Ignore;
    if (role == Role::Scalar) {
      scalar = static_cast<int>(cloud.scalars.size());
      cloud.scalars.push_back({p.name, p.typeName, {}});
    }
    layout.roles.push_back(role);
    layout.scalarIndex.push_back(scalar);
    layout.colorScale.push_back(scale);
  }
  return layout;
}

/// Stores one decoded vertex value.
inline void storeVertexValue(PointCloud& c, const VertexLayout& l, std::size_t prop, std::size_t i,
                             double v) {
  switch (l.roles[prop]) {
    case Role::X:
      c.positions[i].x() = v;
      break;
    case Role::Y:
      c.positions[i].y() = v;
      break;
    case Role::Z:
      c.positions[i].z() = v;
      break;
    case Role::NX:
      c.normals[i].x() = static_cast<float>(v);
      break;
    case Role::NY:
      c.normals[i].y() = static_cast<float>(v);
      break;
    case Role::NZ:
      c.normals[i].z() = static_cast<float>(v);
      break;
    case Role::R:
      c.colors[i].x() = static_cast<float>(v / l.colorScale[prop]);
      break;
    case Role::G:
      c.colors[i].y() = static_cast<float>(v / l.colorScale[prop]);
      break;
    case Role::B:
      c.colors[i].z() = static_cast<float>(v / l.colorScale[prop]);
      break;
    case Role::Scalar:
      c.scalars[static_cast<std::size_t>(l.scalarIndex[prop])].values[i] = v;
      break;
    case Role::Ignore:
      break;
  }
}

/// The body decoder state shared by the ascii and binary readers.
struct BodyReader {
  const std::string& file;
  const Header& header;
  const ReadOptions& options;
  ReadResult& result;
  std::uint64_t vertexCount = 0;
  std::vector<std::uint32_t> polygon;  // scratch for one face

  void prepareVertices(const Element& e, VertexLayout& layout) {
    PointCloud& c = result.mesh.vertices;
    layout = vertexLayout(file, e, c);
    const auto n = static_cast<std::size_t>(e.count);
    c.positions.assign(n, Eigen::Vector3d::Zero());
    if (layout.hasNormals) c.normals.assign(n, Eigen::Vector3f::Zero());
    if (layout.hasColors) c.colors.assign(n, Eigen::Vector3f::Zero());
    for (auto& s : c.scalars) s.values.assign(n, 0.0);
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

  RangeGrid prepareGrid(const Element& e) const {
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

  const Property* faceList(const Element& e) const {
    const Property* list = nullptr;
    for (const auto& p : e.properties)
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        if (!p.isList) throw InputError(file + ": face property " + p.name + " is not a list");
        if (!isInteger(p.type))
          throw InputError(file + ": face property " + p.name + " has non-integer type '" +
                           p.typeName + "'");
        list = &p;
      }
    if (!list) throw InputError(file + ": face element has no vertex_indices list");
    if (vertexCount > std::numeric_limits<std::uint32_t>::max())
      throw InputError(file + ": faces index more than 2^32 vertices");
    return list;
  }

  const Property* gridList(const Element& e) const {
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
  const bool swap = (br.header.encoding == Encoding::BinaryBig) == kHostLittleEndian;
  const std::string& file = br.file;
  std::size_t pos = br.header.bodyOffset;
  for (const Element& e : br.header.elements) {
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
    auto listCount = [&](const Property& p, std::size_t at, std::uint64_t i) -> std::size_t {
      const double c = loadValue(data + at, p.countType, swap);
      if (c < 0)
        throw InputError(file + ": " + e.name + " " + std::to_string(i) + ": negative list count");
      const auto n = static_cast<std::uint64_t>(c);
      if (saturatingMultiply(n, typeSize(p.type)) > size - at - typeSize(p.countType))
        throw truncated(i);
      return static_cast<std::size_t>(n);
    };
    if (e.name == "vertex") {
      br.vertexCount = e.count;
      VertexLayout layout;
      br.prepareVertices(e, layout);
      PointCloud& c = br.result.mesh.vertices;
      if (e.fixedSize()) {
        // Offsets are the same in every record: precompute them once.
        std::vector<std::size_t> offset;
        std::size_t record = 0;
        for (const auto& p : e.properties) {
          offset.push_back(record);
          record += typeSize(p.type);
        }
        // Fast path: float or double x y z (and float normals) in file order, host endianness,
        // nothing else to decode but the record stride.
        const auto& props = e.properties;
        const bool xyzFirst = props.size() >= 3 && props[0].name == "x" && props[1].name == "y" &&
                              props[2].name == "z" && props[0].type == props[1].type &&
                              props[1].type == props[2].type &&
                              (props[0].type == Type::Float32 || props[0].type == Type::Float64);
        bool simple = !swap && xyzFirst;
        for (std::size_t k = 3; simple && k < props.size(); ++k)
          simple = layout.roles[k] == Role::Ignore ||
                   ((layout.roles[k] == Role::NX || layout.roles[k] == Role::NY ||
                     layout.roles[k] == Role::NZ) &&
                    props[k].type == Type::Float32);
        const char* base = data + pos;
        for (std::uint64_t i0 = 0; i0 < e.count; i0 += step) {
          reportProgress(br.options.progress, stage, double(i0) / double(e.count));
          const std::uint64_t i1 = std::min(e.count, i0 + step);
          if (simple) {
            const bool isFloat = props[0].type == Type::Float32;
            for (std::uint64_t i = i0; i < i1; ++i) {
              const char* r = base + i * record;
              if (isFloat) {
                float xyz[3];
                std::memcpy(xyz, r, sizeof xyz);
                c.positions[i] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
              } else {
                std::memcpy(c.positions[i].data(), r, 3 * sizeof(double));
              }
              for (std::size_t k = 3; k < props.size(); ++k) {
                if (layout.roles[k] == Role::Ignore) continue;
                float v;
                std::memcpy(&v, r + offset[k], sizeof v);
                c.normals[i][static_cast<int>(layout.roles[k]) - static_cast<int>(Role::NX)] = v;
              }
            }
          } else {
            for (std::uint64_t i = i0; i < i1; ++i) {
              const char* r = base + i * record;
              for (std::size_t k = 0; k < props.size(); ++k)
                if (layout.roles[k] != Role::Ignore)
                  storeVertexValue(c, layout, k, i, loadValue(r + offset[k], props[k].type, swap));
            }
          }
        }
        pos += static_cast<std::size_t>(e.count * record);
      } else {
        for (std::uint64_t i = 0; i < e.count; ++i) {
          if (i % step == 0)
            reportProgress(br.options.progress, stage, double(i) / double(e.count));
          for (std::size_t k = 0; k < e.properties.size(); ++k) {
            const Property& p = e.properties[k];
            if (p.isList) {
              if (size - pos < typeSize(p.countType)) throw truncated(i);
              const std::size_t n = listCount(p, pos, i);
              pos += typeSize(p.countType) + n * typeSize(p.type);
            } else {
              if (size - pos < typeSize(p.type)) throw truncated(i);
              storeVertexValue(c, layout, k, i, loadValue(data + pos, p.type, swap));
              pos += typeSize(p.type);
            }
          }
        }
      }
    } else if (e.name == "face" || e.name == "range_grid") {
      const bool isFace = e.name == "face";
      const Property* list = isFace ? br.faceList(e) : br.gridList(e);
      RangeGrid grid;
      if (isFace)
        br.result.mesh.faces.reserve(static_cast<std::size_t>(e.count));
      else
        grid = br.prepareGrid(e);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const Property& p : e.properties) {
          if (!p.isList) {
            if (size - pos < typeSize(p.type)) throw truncated(i);
            pos += typeSize(p.type);
            continue;
          }
          if (size - pos < typeSize(p.countType)) throw truncated(i);
          const std::size_t n = listCount(p, pos, i);
          pos += typeSize(p.countType);
          const std::size_t width = typeSize(p.type);
          if (&p == list) {
            if (isFace) {
              br.polygon.resize(n);
              for (std::size_t k = 0; k < n; ++k)
                br.polygon[k] = br.checkIndex(i, loadValue(data + pos + k * width, p.type, swap));
              br.addPolygon(i, n);
            } else {
              const double index = n == 1 ? loadValue(data + pos, p.type, swap) : 0.0;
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
        for (const Property& p : e.properties) {
          if (p.isList) {
            if (size - pos < typeSize(p.countType)) throw truncated(i);
            const std::size_t n = listCount(p, pos, i);
            pos += typeSize(p.countType) + n * typeSize(p.type);
          } else {
            if (size - pos < typeSize(p.type)) throw truncated(i);
            pos += typeSize(p.type);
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
bool parseNumber(std::string_view token, Type type, double& value) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b < e && *b == '+') ++b;
  if (isInteger(type)) {
    long long v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec == std::errc() && r.ptr == e) {
      value = static_cast<double>(v);
      return true;
    }
  }
  if (type == Type::Float32) {
    // A float property is the float nearest to the text, not the double nearest to it.
    float f = 0.0f;
    const auto r = std::from_chars(b, e, f);
    value = f;
    return r.ec == std::errc() && r.ptr == e;
  }
  const auto r = std::from_chars(b, e, value);
  return r.ec == std::errc() && r.ptr == e;
}

void readAsciiBody(BodyReader& br, const char* data, std::size_t size) {
  const std::string& file = br.file;
  Tokens tokens{data + br.header.bodyOffset, data + size};
  for (const Element& e : br.header.elements) {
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
    auto value = [&](std::uint64_t i, Type type) -> double {
      if (!tokens.next(token))
        throw InputError(file + ": truncated in " + e.name + " " + std::to_string(i));
      double v;
      if (!parseNumber(token, type, v))
        throw InputError(file + ": " + e.name + " " + std::to_string(i) + ": '" +
                         std::string(token.substr(0, 40)) + "' is not a number");
      return v;
    };
    auto count = [&](std::uint64_t i, const Property& p) -> std::size_t {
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
      VertexLayout layout;
      br.prepareVertices(e, layout);
      PointCloud& c = br.result.mesh.vertices;
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          const Property& p = e.properties[k];
          if (p.isList) {
            const std::size_t n = count(i, p);
            for (std::size_t j = 0; j < n; ++j) value(i, p.type);
          } else {
            storeVertexValue(c, layout, k, static_cast<std::size_t>(i), value(i, p.type));
          }
        }
      }
    } else if (e.name == "face" || e.name == "range_grid") {
      const bool isFace = e.name == "face";
      const Property* list = isFace ? br.faceList(e) : br.gridList(e);
      RangeGrid grid;
      if (isFace)
        br.result.mesh.faces.reserve(static_cast<std::size_t>(e.count));
      else
        grid = br.prepareGrid(e);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (i % step == 0) reportProgress(br.options.progress, stage, double(i) / double(e.count));
        for (const Property& p : e.properties) {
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
        for (const Property& p : e.properties) {
          const std::size_t n = p.isList ? count(i, p) : 1;
          for (std::size_t j = 0; j < n; ++j) value(i, p.type);
        }
      }
    }
  }
}

// ---- writing ----

struct OutProperty {
  Type type;
  const std::vector<double>* values = nullptr;  // scalars
};

std::string typeKeyword(Type t) {
  switch (t) {
    case Type::Int8:
      return "char";
    case Type::UInt8:
      return "uchar";
    case Type::Int16:
      return "short";
    case Type::UInt16:
      return "ushort";
    case Type::Int32:
      return "int";
    case Type::UInt32:
      return "uint";
    case Type::Float32:
      return "float";
    case Type::Float64:
      return "double";
  }
  return "float";
}

/// Appends `v` as `type` (little endian) to `out`.
void putBinary(std::vector<char>& out, Type type, double v) {
  char b[8];
  std::size_t n = typeSize(type);
  auto integer = [&](auto tag, double lo, double hi) {
    using T = decltype(tag);
    const T x = static_cast<T>(std::llround(std::clamp(v, lo, hi)));
    std::memcpy(b, &x, sizeof x);
  };
  switch (type) {
    case Type::Int8:
      integer(std::int8_t{}, -128, 127);
      break;
    case Type::UInt8:
      integer(std::uint8_t{}, 0, 255);
      break;
    case Type::Int16:
      integer(std::int16_t{}, -32768, 32767);
      break;
    case Type::UInt16:
      integer(std::uint16_t{}, 0, 65535);
      break;
    case Type::Int32:
      integer(std::int32_t{}, -2147483648.0, 2147483647.0);
      break;
    case Type::UInt32:
      integer(std::uint32_t{}, 0, 4294967295.0);
      break;
    case Type::Float32: {
      const float f = static_cast<float>(v);
      std::memcpy(b, &f, 4);
      break;
    }
    case Type::Float64:
      std::memcpy(b, &v, 8);
      break;
  }
  if (!kHostLittleEndian) std::reverse(b, b + n);
  out.insert(out.end(), b, b + n);
}

/// Appends `v` as ascii text of `type` (shortest form that reads back to the same value).
void putAscii(std::vector<char>& out, Type type, double v) {
  char b[64];
  std::to_chars_result r;
  if (isInteger(type)) {
    double lo = 0, hi = 0;
    switch (type) {
      case Type::Int8:
        lo = -128, hi = 127;
        break;
      case Type::UInt8:
        lo = 0, hi = 255;
        break;
      case Type::Int16:
        lo = -32768, hi = 32767;
        break;
      case Type::UInt16:
        lo = 0, hi = 65535;
        break;
      case Type::Int32:
        lo = -2147483648.0, hi = 2147483647.0;
        break;
      default:
        lo = 0, hi = 4294967295.0;
        break;
    }
    r = std::to_chars(b, b + sizeof b, std::llround(std::clamp(v, lo, hi)));
  } else if (type == Type::Float32) {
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

ReadResult readPly(const fs::path& path, const ReadOptions& options) {
  const std::string file = path.string();
  FileBytes bytes(path);
  if (bytes.size() == 0) throw InputError(file + ": empty file");
  const Header header = parseHeader(file, bytes.data(), bytes.size());
  ReadResult result;
  result.comments = header.comments;
  result.format = header.encoding == Encoding::Ascii          ? "ply-ascii"
                  : header.encoding == Encoding::BinaryLittle ? "ply-binary-le"
                                                              : "ply-binary-be";
  bool hasVertex = false;
  for (const auto& e : header.elements) hasVertex |= e.name == "vertex";
  if (!hasVertex) throw InputError(file + ": no vertex element");
  BodyReader br{file, header, options, result, 0, {}};
  // Faces and the range grid may come before the vertices: index checks need the count first.
  for (const auto& e : header.elements)
    if (e.name == "vertex") br.vertexCount = e.count;
  if (header.encoding == Encoding::Ascii)
    readAsciiBody(br, bytes.data(), bytes.size());
  else
    readBinaryBody(br, bytes.data(), bytes.size());
  reportProgress(options.progress, "reading vertices", 1.0);
  applyInvalidPolicy(file, result, options);
  return result;
}

namespace {

void writePlyFile(const fs::path& path, const PointCloud& c, const std::vector<Triangle>& faces,
                  const WriteOptions& options) {
  checkConsistent(c);
  const std::string file = path.string();
  const std::size_t n = c.size();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (auto v : faces[f])
      if (v >= n)
        throw InputError(file + ": face " + std::to_string(f) + ": vertex index " +
                                    std::to_string(v) + " out of range (" + std::to_string(n) +
                                    " vertices)");
  std::vector<Type> scalarTypes;
  for (const auto& s : c.scalars) {
    Type t;
    if (!parseType(s.plyType, t))
      throw InputError(file + ": scalar '" + s.name + "' has unknown PLY type '" +
                                  s.plyType + "'");
    if (s.name.empty() || s.name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError(file + ": scalar name '" + s.name +
                                  "' is not a PLY property name");
    scalarTypes.push_back(t);
  }
  const Type positionType = fitsFloat(c.positions) ? Type::Float32 : Type::Float64;
  const bool ascii = options.ascii;

  std::string h = "ply\nformat ";
  h += ascii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  // The grid size lines are written from the grid itself (in place, so that a scan's header
  // keeps its order), and dropped when there is no grid: stale ones would mislead a reader.
  bool wroteCols = false, wroteRows = false;
  auto gridLine = [&](bool cols) {
    bool& wrote = cols ? wroteCols : wroteRows;
    if (!c.rangeGrid || wrote) return;
    wrote = true;
    h += std::string("obj_info ") + (cols ? "num_cols " : "num_rows ") +
         std::to_string(cols ? c.rangeGrid->cols : c.rangeGrid->rows) + "\n";
  };
  for (const auto& raw : options.comments) {
    const std::string s = oneLine(raw);
    if (s.rfind("obj_info num_cols", 0) == 0)
      gridLine(true);
    else if (s.rfind("obj_info num_rows", 0) == 0)
      gridLine(false);
    else if (s.rfind("comment", 0) == 0 || s.rfind("obj_info", 0) == 0)
      h += s + "\n";
    else
      h += "comment " + s + "\n";
  }
  gridLine(true);
  gridLine(false);
  h += "element vertex " + std::to_string(n) + "\n";
  const std::string pt = typeKeyword(positionType);
  h += "property " + pt + " x\nproperty " + pt + " y\nproperty " + pt + " z\n";
  if (c.hasNormals()) h += "property float nx\nproperty float ny\nproperty float nz\n";
  if (c.hasColors()) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (std::size_t s = 0; s < c.scalars.size(); ++s)
    h += "property " + c.scalars[s].plyType + " " + c.scalars[s].name + "\n";
  if (!faces.empty())
    h += "element face " + std::to_string(faces.size()) +
         "\nproperty list uchar int vertex_indices\n";
  if (c.rangeGrid)
    h += "element range_grid " + std::to_string(c.rangeGrid->pixelToPoint.size()) +
         "\nproperty list uchar int vertex_indices\n";
  h += "end_header\n";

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
  auto value = [&](Type t, double v) {
    put(buffer, t, v);
    if (ascii) buffer.push_back(' ');
  };
  const std::size_t step = n / 100 + 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % step == 0) reportProgress(options.progress, "writing vertices", double(i) / double(n));
    for (int k = 0; k < 3; ++k) value(positionType, c.positions[i][k]);
    if (c.hasNormals())
      for (int k = 0; k < 3; ++k) value(Type::Float32, c.normals[i][k]);
    if (c.hasColors())
      for (int k = 0; k < 3; ++k)
        value(Type::UInt8, std::isfinite(c.colors[i][k]) ? double(c.colors[i][k]) * 255.0 : 0.0);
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
    value(Type::UInt8, 3);
    for (auto v : faces[f]) value(Type::Int32, v);
    endRecord();
    flush(false);
  }
  if (c.rangeGrid) {
    for (auto p : c.rangeGrid->pixelToPoint) {
      if (p < 0) {
        value(Type::UInt8, 0);
      } else {
        value(Type::UInt8, 1);
        value(Type::Int32, static_cast<double>(p));
      }
      endRecord();
      flush(false);
    }
  }
  flush(true);
  reportProgress(options.progress, "writing vertices", 1.0);
  out.commit();
}

}  // namespace

void writePly(const fs::path& path, const TriangleMesh& mesh, const WriteOptions& options) {
  writePlyFile(path, mesh.vertices, mesh.faces, options);
}

void writePly(const fs::path& path, const PointCloud& cloud, const WriteOptions& options) {
  writePlyFile(path, cloud, {}, options);
}

}  // namespace pf::pointcloud
