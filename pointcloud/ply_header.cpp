#include "pointcloud/ply_header.h"

#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <algorithm>
#include <charconv>

namespace pf::pointcloud {

bool parsePlyType(std::string_view s, PlyType& type) {
  struct Name {
    const char* name;
    PlyType type;
  };
  static const Name kNames[] = {
      {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
      {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64}};
  for (const auto& n : kNames)
    if (s == n.name) {
      type = n.type;
      return true;
    }
  return false;
}

std::size_t plyTypeSize(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8:
      return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
      return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 0;
}

bool plyTypeIsInteger(PlyType t) {
  return t != PlyType::Float32 && t != PlyType::Float64;
}

double plyTypeMax(PlyType t) {
  switch (t) {
    case PlyType::Int8:
      return 127.0;
    case PlyType::UInt8:
      return 255.0;
    case PlyType::Int16:
      return 32767.0;
    case PlyType::UInt16:
      return 65535.0;
    case PlyType::Int32:
      return 2147483647.0;
    case PlyType::UInt32:
      return 4294967295.0;
    default:
      return 1.0;
  }
}

const char* plyTypeKeyword(PlyType t) {
  switch (t) {
    case PlyType::Int8:
      return "char";
    case PlyType::UInt8:
      return "uchar";
    case PlyType::Int16:
      return "short";
    case PlyType::UInt16:
      return "ushort";
    case PlyType::Int32:
      return "int";
    case PlyType::UInt32:
      return "uint";
    case PlyType::Float32:
      return "float";
    case PlyType::Float64:
      return "double";
  }
  return "float";
}

const char* plyEncodingKeyword(PlyEncoding encoding) {
  switch (encoding) {
    case PlyEncoding::Ascii:
      return "ascii";
    case PlyEncoding::BinaryLittleEndian:
      return "binary_little_endian";
    case PlyEncoding::BinaryBigEndian:
      return "binary_big_endian";
  }
  return "ascii";
}

PlyProperty plyScalarProperty(const std::string& name, const std::string& typeName) {
  PlyProperty p;
  p.name = name;
  p.typeName = typeName;
  parsePlyType(typeName, p.type);
  return p;
}

PlyProperty plyIndexListProperty() {
  PlyProperty p;
  p.name = "vertex_indices";
  p.isList = true;
  p.countType = PlyType::UInt8;
  p.countTypeName = "uchar";
  p.type = PlyType::Int32;
  p.typeName = "int";
  return p;
}

bool PlyElement::fixedSize() const {
  for (const auto& p : properties)
    if (p.isList) return false;
  return true;
}

std::uint64_t PlyElement::minRecordBytes() const {
  std::uint64_t n = 0;
  for (const auto& p : properties) n += plyTypeSize(p.isList ? p.countType : p.type);
  return n;
}

const PlyElement* PlyHeader::find(std::string_view name) const {
  for (const auto& e : elements)
    if (e.name == name) return &e;
  return nullptr;
}

namespace {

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

bool isWord(const std::string& s) {
  return !s.empty() && s.find_first_of(" \t\r\n") == std::string::npos;
}

}  // namespace

PlyHeader parsePlyHeader(const std::string& file, const char* data, std::size_t size) {
  const std::string_view all(data, size);
  if (!(all.substr(0, 4) == "ply\n" || all.substr(0, 5) == "ply\r\n"))
    throw InputError(file + ": not a PLY file");
  PlyHeader header;
  bool sawFormat = false, sawCrlf = false, sawLf = false;
  PlyElement* current = nullptr;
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
        header.encoding = PlyEncoding::Ascii;
      else if (words[1] == "binary_little_endian")
        header.encoding = PlyEncoding::BinaryLittleEndian;
      else if (words[1] == "binary_big_endian")
        header.encoding = PlyEncoding::BinaryBigEndian;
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
      PlyElement e;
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
      PlyProperty p;
      if (words.size() >= 2 && words[1] == "list") {
        if (words.size() != 5)
          throw InputError(where + "expected 'property list COUNT_TYPE TYPE NAME'");
        if (!parsePlyType(words[2], p.countType))
          throw InputError(where + "unknown property type '" + std::string(words[2]) + "'");
        if (!plyTypeIsInteger(p.countType))
          throw InputError(where + "list count type '" + std::string(words[2]) +
                           "' is not an integer type");
        if (!parsePlyType(words[3], p.type))
          throw InputError(where + "unknown property type '" + std::string(words[3]) + "'");
        p.countTypeName = std::string(words[2]);
        p.typeName = std::string(words[3]);
        p.name = std::string(words[4]);
        p.isList = true;
      } else {
        if (words.size() != 3) throw InputError(where + "expected 'property TYPE NAME'");
        if (!parsePlyType(words[1], p.type))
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

std::string formatPlyHeader(const PlyHeader& header) {
  std::string h = "ply\nformat ";
  h += plyEncodingKeyword(header.encoding);
  h += " 1.0\n";
  for (const auto& line : header.comments) {
    if (line.find_first_of("\r\n") != std::string::npos)
      throw InputError("PLY header: comment line '" + line.substr(0, 40) + "' holds a line break");
    h += line + "\n";
  }
  for (const auto& e : header.elements) {
    if (!isWord(e.name))
      throw InputError("PLY header: element name '" + e.name + "' is not a word");
    h += "element " + e.name + " " + std::to_string(e.count) + "\n";
    for (const auto& p : e.properties) {
      PlyType ignored;
      if (!isWord(p.name) || !parsePlyType(p.typeName, ignored) ||
          (p.isList && !parsePlyType(p.countTypeName, ignored)))
        throw InputError("PLY header: property '" + p.typeName + " " + p.name + "' of " + e.name +
                         " is not a PLY type and name");
      h += p.isList ? "property list " + p.countTypeName + " " : std::string("property ");
      h += p.typeName + " " + p.name + "\n";
    }
  }
  h += "end_header\n";
  return h;
}

std::optional<PlyVertexLayout> plyVertexLayout(const std::string& file, const PlyHeader& header,
                                               std::uint64_t fileSize) {
  const PlyElement* vertex = header.find("vertex");
  if (!vertex) throw InputError(file + ": no vertex element");
  for (const char* name : {"x", "y", "z"}) {
    bool found = false;
    for (const auto& p : vertex->properties) found |= p.name == name;
    if (!found) throw InputError(file + ": vertex element has no '" + name + "' property");
  }
  if (header.encoding == PlyEncoding::Ascii || !vertex->fixedSize()) return std::nullopt;
  PlyVertexLayout layout;
  layout.path = file;
  layout.encoding = header.encoding;
  layout.count = vertex->count;
  std::uint64_t offset = header.bodyOffset;
  for (const auto& e : header.elements) {
    if (&e == vertex) break;
    if (!e.fixedSize()) return std::nullopt;
    offset = saturatingAdd(offset, saturatingMultiply(e.count, e.minRecordBytes()));
  }
  layout.dataOffset = offset;
  bool present[6] = {};
  const char* names[6] = {"nx", "ny", "nz", "red", "green", "blue"};
  for (const auto& p : vertex->properties) {
    layout.fields.push_back(
        {p.name, p.typeName, p.type, static_cast<std::size_t>(layout.recordBytes)});
    layout.recordBytes += plyTypeSize(p.type);
    for (int k = 0; k < 6; ++k) present[k] |= p.name == names[k];
  }
  layout.hasNormals = present[0] && present[1] && present[2];
  layout.hasColors = present[3] && present[4] && present[5];
  if (const PlyElement* face = header.find("face")) {
    layout.hasFaces = true;
    layout.faces = face->count;
  }
  const std::uint64_t needed =
      saturatingAdd(offset, saturatingMultiply(layout.count, layout.recordBytes));
  if (needed > fileSize)
    throw InputError(file + ": truncated: " + std::to_string(layout.count) + " vertices need " +
                     std::to_string(needed) + " bytes, the file has " + std::to_string(fileSize));
  return layout;
}

std::optional<PlyVertexLayout> readPlyVertexLayout(const std::filesystem::path& path) {
  const std::string file = path.string();
  FileBytes bytes(path);
  const std::string_view start(bytes.data(), std::min<std::size_t>(bytes.size(), 5));
  if (!(start.substr(0, 4) == "ply\n" || start == "ply\r\n")) return std::nullopt;
  const PlyHeader header = parsePlyHeader(file, bytes.data(), bytes.size());
  return plyVertexLayout(file, header, bytes.size());
}

}  // namespace pf::pointcloud
