#pragma once
// The PLY header (Turk 1994; the Stanford scans' dialect): its scalar types, parsing it into
// elements and properties, writing it back as text, and the byte layout of the vertex records
// of a binary file (where chunk [start, start + count) of the vertices is, so that workers read
// their own byte ranges: python/pointfan/tiling.py).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pf::pointcloud {

/// A PLY scalar type (`char`/`int8` ... `double`/`float64`).
enum class PlyType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

/// Parses a PLY type keyword (both the old names `uchar` and the sized names `uint8`); false for
/// anything else.
bool parsePlyType(std::string_view keyword, PlyType& type);

/// Bytes of one value of `type` (1, 2, 4 or 8).
std::size_t plyTypeSize(PlyType type);

/// True for the integer types.
bool plyTypeIsInteger(PlyType type);

/// Largest value of an integer type (integer colours are divided by it to give [0, 1]); 1 for
/// the float types.
double plyTypeMax(PlyType type);

/// The keyword the writer uses for `type` (`char`, `uchar`, `short`, ..., `float`, `double`).
const char* plyTypeKeyword(PlyType type);

/// True when this machine stores numbers little endian (binary PLY bodies are byte-swapped
/// when their order differs).
constexpr bool kPlyHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

/// The value of `type` stored at `p` (unaligned; its bytes reversed first when `swap`), as a
/// double (exact for every PLY type).
inline double loadPlyValue(const char* p, PlyType type, bool swap) {
  auto raw = [&](auto tag) -> double {
    using T = decltype(tag);
    char b[sizeof(T)];
    if (swap)
      for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    else
      std::memcpy(b, p, sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return static_cast<double>(v);
  };
  switch (type) {
    case PlyType::Int8:
      return static_cast<std::int8_t>(*p);
    case PlyType::UInt8:
      return static_cast<std::uint8_t>(*p);
    case PlyType::Int16:
      return raw(std::int16_t{});
    case PlyType::UInt16:
      return raw(std::uint16_t{});
    case PlyType::Int32:
      return raw(std::int32_t{});
    case PlyType::UInt32:
      return raw(std::uint32_t{});
    case PlyType::Float32:
      return raw(float{});
    case PlyType::Float64:
      return raw(double{});
  }
  return 0.0;
}

/// How the body is encoded.
enum class PlyEncoding { Ascii, BinaryLittleEndian, BinaryBigEndian };

/// The `format` keyword of an encoding: "ascii", "binary_little_endian", "binary_big_endian".
const char* plyEncodingKeyword(PlyEncoding encoding);

/// One `property` line.
struct PlyProperty {
  std::string name;
  std::string typeName;  ///< the value type as written (kept for ScalarField::plyType)
  PlyType type = PlyType::Float32;
  bool isList = false;
  PlyType countType = PlyType::UInt8;   ///< the list's count type (lists only)
  std::string countTypeName = "uchar";  ///< as written (lists only)
};

/// The property `TYPE NAME` of one value (`type` parsed from `typeName`; formatPlyHeader
/// refuses a typeName that is not a PLY type).
PlyProperty plyScalarProperty(const std::string& name, const std::string& typeName);

/// `property list uchar int vertex_indices`: the face (and range grid) list writePly writes.
PlyProperty plyIndexListProperty();

/// One `element` line and its properties.
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  /// No list property: every record has the same size, minRecordBytes().
  bool fixedSize() const;
  /// Bytes of one record when no list has entries (the exact size when fixedSize()).
  std::uint64_t minRecordBytes() const;
};

/// A parsed header.
struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::Ascii;
  std::vector<PlyElement> elements;
  std::vector<std::string> comments;  ///< `comment` and `obj_info` lines, whole, in order
  std::int64_t numCols = -1;          ///< `obj_info num_cols N` (the Stanford range grid), or -1
  std::int64_t numRows = -1;          ///< `obj_info num_rows N`, or -1
  std::size_t bodyOffset = 0;         ///< bytes of the header: where the body starts
  /// The element named `name`, or nullptr.
  const PlyElement* find(std::string_view name) const;
};

/// Parses the header at the start of `data` (`size` bytes; the body may follow). `file` names
/// the file in messages. Accepts LF or CRLF lines (not mixed), `comment` / `obj_info` lines
/// anywhere; refuses unknown keywords and types, duplicate elements and properties, a missing
/// `format` or `end_header`: throws InputError "FILE: header line L: ...".
PlyHeader parsePlyHeader(const std::string& file, const char* data, std::size_t size);

/// The header as text, as writePly writes it: `ply`, `format KEYWORD 1.0`, the comment lines,
/// each element with its properties (types as their typeName, lists as
/// `property list COUNT_TYPE TYPE NAME`), `end_header`, every line ending in LF. Parsing the
/// text gives `header` back (bodyOffset aside). Throws InputError when a name or type name is
/// empty or holds white space, or a comment line holds a line break.
std::string formatPlyHeader(const PlyHeader& header);

/// One fixed-size vertex property: where it is in the record.
struct PlyField {
  std::string name;
  std::string typeName;  ///< as written
  PlyType type = PlyType::Float32;
  std::size_t offset = 0;  ///< bytes from the start of the record
};

/// Where the vertices of a binary PLY file are: record i occupies bytes
/// [dataOffset + i * recordBytes, dataOffset + (i + 1) * recordBytes) of the file.
struct PlyVertexLayout {
  std::string path;  ///< the file (as given)
  PlyEncoding encoding = PlyEncoding::BinaryLittleEndian;
  std::uint64_t count = 0;        ///< vertices
  std::uint64_t recordBytes = 0;  ///< bytes of one vertex record
  std::uint64_t dataOffset = 0;   ///< byte offset of the first vertex record
  std::vector<PlyField> fields;   ///< the vertex properties in record order
  std::uint64_t faces = 0;        ///< count of the `face` element (0 when there is none)
  bool hasFaces = false;          ///< the file has a `face` element
  bool hasNormals = false;        ///< nx, ny and nz are all present (as readPly decides)
  bool hasColors = false;         ///< red, green and blue are all present (as readPly decides)
};

/// The vertex layout of `header` (of `file`, `fileSize` bytes), or nullopt when the vertices are
/// not records of one size at a fixed place: an ascii file, a list in the vertex element, or an
/// element with lists before it. Throws InputError as readPly does for a header that has no
/// vertex element or no x, y, z, and "FILE: truncated: N vertices need B bytes, the file has S"
/// when the records do not fit in the file.
std::optional<PlyVertexLayout> plyVertexLayout(const std::string& file, const PlyHeader& header,
                                               std::uint64_t fileSize);

/// The vertex layout of the PLY file at `path` (reads its header only; see the overload), or
/// nullopt also when the file is not a PLY file at all (its first line is not `ply`). Throws
/// InputError for a missing or unreadable file and a damaged header.
std::optional<PlyVertexLayout> readPlyVertexLayout(const std::filesystem::path& path);

}  // namespace pf::pointcloud
