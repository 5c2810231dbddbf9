#include "pointcloud/pcd_io.h"

#include "pointcloud/text_numbers.h"

#include <lzf.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

namespace pf::pointcloud {

namespace fs = std::filesystem;

// liblzf's decoder (Debian's liblzf 3.6, built with CHECK_INPUT: it refuses truncated streams
// and back references before the output) in place of the 30-line one this file had. Measured on
// the 32 MB block of a 1,000,000-point, 8-field binary_compressed file (best of 200 alternating
// runs, quiet machine): 19.5 ms against 18.5 ms for the hand-written loop, about 1.5 % of the
// 70 ms the whole file takes to read (`pointfan info` over 15 alternating runs: minima 75 ms
// with liblzf, 66 ms before; medians 87 and 110 ms: within the noise). fuzz_pcd compiles the
// same decoder instrumented.
bool lzfDecompress(const unsigned char* in, std::size_t inSize, unsigned char* out,
                   std::size_t outSize) {
  // liblzf takes unsigned int sizes (PCD's block sizes are 32-bit fields anyway).
  if (inSize > std::numeric_limits<unsigned int>::max() ||
      outSize > std::numeric_limits<unsigned int>::max())
    return false;
  // lzf_decompress reads one control byte before it checks the input's end, and gives 0 for an
  // error as for an empty result: an empty stream is decided here. So is an empty output (an
  // empty vector's data() may be null, and liblzf forms null + 0, which UBSan reports, found by
  // fuzz_pcd): every non-empty stream decodes to at least one byte.
  if (inSize == 0 || outSize == 0) return inSize == 0 && outSize == 0;
  const unsigned int n = ::lzf_decompress(in, static_cast<unsigned int>(inSize), out,
                                          static_cast<unsigned int>(outSize));
  return n != 0 && n == outSize;
}

namespace {

struct Field {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
  std::size_t offset = 0;  // within a binary record
};

enum class Data { Ascii, Binary, Compressed };

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

bool toUnsigned(std::string_view w, std::uint64_t& v) {
  const auto r = std::from_chars(w.data(), w.data() + w.size(), v);
  return r.ec == std::errc() && r.ptr == w.data() + w.size();
}

bool toDouble(std::string_view w, double& v) {
  if (parseWholeNumber(w, v)) return true;
  // PCL writes NaN as "nan" (handled above) but some tools write "NaN" / "-nan(ind)".
  if (w.size() >= 3 && (w[0] == 'n' || w[0] == 'N' || w[1] == 'n' || w[1] == 'N')) {
    std::string lower(w);
    for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower.rfind("nan", 0) == 0 || lower.rfind("-nan", 0) == 0) {
      v = std::nan("");
      return true;
    }
  }
  return false;
}

double loadBinary(const unsigned char* p, const Field& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'I':
      switch (f.size) {
        case 1:
          return static_cast<std::int8_t>(*p);
        case 2: {
          std::int16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          std::int32_t v;
          std::memcpy(&v, p, 4);
          return v;
        }
        default: {
          std::int64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<double>(v);
        }
      }
    default:
      switch (f.size) {
        case 1:
          return *p;
        case 2: {
          std::uint16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          std::uint32_t v;
          std::memcpy(&v, p, 4);
          return v;
        }
        default: {
          std::uint64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<double>(v);
        }
      }
  }
}

/// The packed colour of an rgb / rgba field: its four bytes as a uint32, whatever the type.
std::uint32_t packedColour(const unsigned char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

std::string plyTypeOf(const Field& f) {
  if (f.type == 'F') return f.size == 4 ? "float" : "double";
  if (f.size == 8) return "double";  // PLY has no 64-bit integers
  const char* names[2][3] = {{"char", "short", "int"}, {"uchar", "ushort", "uint"}};
  return names[f.type == 'U'][f.size == 1 ? 0 : f.size == 2 ? 1 : 2];
}

enum class Role { X, Y, Z, NX, NY, NZ, Colour, Skip, Scalar };

}  // namespace

ReadResult readPcd(const fs::path& path, const ReadOptions& options) {
  const std::string file = path.string();
  FileBytes bytes(path);
  if (bytes.size() == 0) throw InputError(file + ": empty file");
  const std::string_view all(bytes.data(), bytes.size());

  std::vector<Field> fields;
  std::vector<std::uint64_t> sizes, counts;
  std::vector<std::string_view> types;
  std::uint64_t width = 0, height = 1, points = 0;
  bool sawPoints = false, sawWidth = false, sawFields = false;
  Data data = Data::Ascii;
  std::size_t pos = 0;
  for (int lineNo = 1;; ++lineNo) {
    const std::size_t nl = all.find('\n', pos);
    if (nl == std::string_view::npos)
      throw InputError(file +
                       (lineNo == 1 ? ": not a PCD file" : ": truncated in header (no DATA line)"));
    const std::string_view line = all.substr(pos, nl - pos);
    pos = nl + 1;
    if (line.find('\0') != std::string_view::npos) throw InputError(file + ": not a PCD file");
    const auto w = splitWords(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string where = file + ": header line " + std::to_string(lineNo) + ": ";
    const std::string_view key = w[0];
    auto numbers = [&](std::vector<std::uint64_t>& out) {
      out.clear();
      for (std::size_t k = 1; k < w.size(); ++k) {
        std::uint64_t v;
        if (!toUnsigned(w[k], v))
          throw InputError(where + "bad number '" + std::string(w[k]) + "'");
        out.push_back(v);
      }
    };
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      fields.clear();
      for (std::size_t k = 1; k < w.size(); ++k) fields.push_back({std::string(w[k])});
      sawFields = true;
    } else if (key == "SIZE") {
      numbers(sizes);
    } else if (key == "TYPE") {
      types.assign(w.begin() + 1, w.end());
    } else if (key == "COUNT") {
      numbers(counts);
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      std::uint64_t v;
      if (w.size() != 2 || !toUnsigned(w[1], v))
        throw InputError(where + "expected '" + std::string(key) + " N'");
      if (key == "WIDTH")
        width = v, sawWidth = true;
      else if (key == "HEIGHT")
        height = v;
      else
        points = v, sawPoints = true;
    } else if (key == "DATA") {
      if (w.size() != 2) throw InputError(where + "expected 'DATA ascii|binary|binary_compressed'");
      if (w[1] == "ascii")
        data = Data::Ascii;
      else if (w[1] == "binary")
        data = Data::Binary;
      else if (w[1] == "binary_compressed")
        data = Data::Compressed;
      else
        throw InputError(where + "unknown DATA '" + std::string(w[1]) + "'");
      break;
    } else {
      if (lineNo == 1) throw InputError(file + ": not a PCD file");
      throw InputError(where + "unexpected '" + std::string(key) + "'");
    }
  }
  if (!sawFields) throw InputError(file + ": header has no FIELDS line");
  if (sizes.size() != fields.size() || types.size() != fields.size())
    throw InputError(file + ": header has " + std::to_string(fields.size()) + " FIELDS but " +
                     std::to_string(sizes.size()) + " SIZE and " + std::to_string(types.size()) +
                     " TYPE entries");
  if (!counts.empty() && counts.size() != fields.size())
    throw InputError(file + ": header has " + std::to_string(fields.size()) + " FIELDS but " +
                     std::to_string(counts.size()) + " COUNT entries");
  std::size_t record = 0;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    Field& f = fields[k];
    f.size = static_cast<std::size_t>(sizes[k]);
    if (types[k].size() != 1 || (types[k][0] != 'F' && types[k][0] != 'I' && types[k][0] != 'U'))
      throw InputError(file + ": field " + f.name + ": unknown TYPE '" + std::string(types[k]) +
                       "'");
    f.type = types[k][0];
    const bool sizeOk = f.type == 'F' ? (f.size == 4 || f.size == 8)
                                      : (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8);
    if (!sizeOk)
      throw InputError(file + ": field " + f.name + ": SIZE " + std::to_string(f.size) +
                       " does not fit TYPE " + f.type);
    f.count = counts.empty() ? 1 : static_cast<std::size_t>(counts[k]);
    if (f.count == 0 || f.count > 1u << 20)
      throw InputError(file + ": field " + f.name + ": bad COUNT " + std::to_string(f.count));
    f.offset = record;
    record += f.size * f.count;
  }
  if (!sawPoints) {
    if (!sawWidth) throw InputError(file + ": header has neither POINTS nor WIDTH");
    points = saturatingMultiply(width, height);
  }

  // Roles of the fields; each is one value unless it is a scalar of COUNT > 1.
  ReadResult result;
  result.format = "pcd";
  PointCloud& c = result.mesh.vertices;
  std::vector<Role> roles;
  std::vector<std::size_t> scalarIndex;
  int found[6] = {};
  const char* names[6] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  bool colour = false;
  for (const auto& f : fields) {
    Role role = Role::Scalar;
    for (int r = 0; r < 6; ++r)
      if (f.name == names[r]) role = static_cast<Role>(r), ++found[r];
    if ((f.name == "rgb" || f.name == "rgba") && f.size == 4 && f.count == 1 && !colour)
      role = Role::Colour, colour = true;
    if (f.name == "_") role = Role::Skip;
    if (role < Role::Colour && f.count != 1)
      throw InputError(file + ": field " + f.name + " has COUNT " + std::to_string(f.count) +
                       ", expected 1");
    roles.push_back(role);
    scalarIndex.push_back(c.scalars.size());
    if (role == Role::Scalar) {
      for (std::size_t k = 0; k < f.count; ++k)
        c.scalars.push_back(
            {f.count == 1 ? f.name : f.name + "_" + std::to_string(k), plyTypeOf(f), {}});
    }
  }
  for (int r = 0; r < 3; ++r)
    if (found[r] != 1) throw InputError(file + ": header has no field '" + names[r] + "'");
  const bool normals = found[3] == 1 && found[4] == 1 && found[5] == 1;
  if (!normals)
    for (std::size_t k = 0; k < fields.size(); ++k)
      if (roles[k] >= Role::NX && roles[k] <= Role::NZ) {
        roles[k] = Role::Scalar;
        scalarIndex[k] = c.scalars.size();
        c.scalars.push_back({fields[k].name, plyTypeOf(fields[k]), {}});
      }

  // What the body can hold, before any allocation.
  const std::uint64_t remaining = bytes.size() - pos;
  const unsigned char* body = reinterpret_cast<const unsigned char*>(bytes.data()) + pos;
  std::vector<unsigned char> decompressed;
  if (data == Data::Binary) {
    if (record == 0 || saturatingMultiply(points, record) > remaining)
      throw InputError(file + ": header declares " + std::to_string(points) +
                       " points but the file holds at most " +
                       std::to_string(record ? remaining / record : 0));
  } else if (data == Data::Compressed) {
    if (remaining < 8) throw InputError(file + ": truncated in the compressed block header");
    std::uint32_t packed, unpacked;
    std::memcpy(&packed, body, 4);
    std::memcpy(&unpacked, body + 4, 4);
    if (packed > remaining - 8)
      throw InputError(file + ": compressed block of " + std::to_string(packed) +
                       " bytes but the file holds " + std::to_string(remaining - 8));
    if (saturatingMultiply(points, record) != unpacked)
      throw InputError(file + ": header declares " + std::to_string(points) + " points of " +
                       std::to_string(record) + " bytes but the compressed block holds " +
                       std::to_string(unpacked) + " bytes");
    // LZF expands at most about 100 times, bounding what a small file may ask us to allocate.
    constexpr std::uint64_t kMaxLzfRatio = 104;
    if (unpacked > saturatingAdd(saturatingMultiply(packed, kMaxLzfRatio), 64))
      throw InputError(file + ": compressed block of " + std::to_string(packed) +
                       " bytes cannot hold the " + std::to_string(unpacked) + " declared bytes");
    decompressed.resize(unpacked);
    if (!lzfDecompress(body + 8, packed, decompressed.data(), unpacked))
      throw InputError(file + ": the compressed block is corrupt");
  } else {
    std::uint64_t values = 0;
    for (const auto& f : fields) values += f.count;
    if (saturatingMultiply(points, 2 * values) > remaining + 1)
      throw InputError(file + ": header declares " + std::to_string(points) +
                       " points but the file holds at most " +
                       std::to_string((remaining + 1) / (2 * values)));
  }

  const auto n = static_cast<std::size_t>(points);
  c.positions.assign(n, Eigen::Vector3d::Zero());
  if (normals) c.normals.assign(n, Eigen::Vector3f::Zero());
  if (colour) c.colors.assign(n, Eigen::Vector3f::Zero());
  for (auto& s : c.scalars) s.values.assign(n, 0.0);
  auto store = [&](std::size_t k, std::size_t i, std::size_t element, double v) {
    switch (roles[k]) {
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
      case Role::Scalar:
        c.scalars[scalarIndex[k] + element].values[i] = v;
        break;
      default:
        break;
    }
  };
  auto setColour = [&](std::size_t i, std::uint32_t rgb) {
    c.colors[i] = Eigen::Vector3f(static_cast<float>(((rgb >> 16) & 0xff) / 255.0),
                                  static_cast<float>(((rgb >> 8) & 0xff) / 255.0),
                                  static_cast<float>((rgb & 0xff) / 255.0));
  };
  const std::size_t step = n / 100 + 1;
  if (data == Data::Ascii) {
    const char* p = bytes.data() + pos;
    const char* end = bytes.data() + bytes.size();
    auto next = [&](std::size_t i) -> std::string_view {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
      if (p == end) throw InputError(file + ": truncated in point " + std::to_string(i));
      const char* s = p;
      while (p < end && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') ++p;
      return std::string_view(s, static_cast<std::size_t>(p - s));
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (i % step == 0) reportProgress(options.progress, "reading points", double(i) / double(n));
      for (std::size_t k = 0; k < fields.size(); ++k)
        for (std::size_t e = 0; e < fields[k].count; ++e) {
          const std::string_view w = next(i);
          if (roles[k] == Role::Colour) {
            // Written as the float whose bits are the packed colour, or as the integer itself.
            std::uint64_t asInt;
            double asFloat;
            if (fields[k].type != 'F' && toUnsigned(w, asInt)) {
              setColour(i, static_cast<std::uint32_t>(asInt));
            } else if (toDouble(w, asFloat)) {
              const float f = static_cast<float>(asFloat);
              std::uint32_t bits;
              std::memcpy(&bits, &f, 4);
              setColour(i, bits);
            } else {
              throw InputError(file + ": point " + std::to_string(i) + ": '" +
                               std::string(w.substr(0, 40)) + "' is not a number");
            }
            continue;
          }
          double v;
          if (!toDouble(w, v))
            throw InputError(file + ": point " + std::to_string(i) + ": '" +
                             std::string(w.substr(0, 40)) + "' is not a number");
          if (fields[k].type == 'F' && fields[k].size == 4) v = static_cast<float>(v);
          store(k, i, e, v);
        }
    }
  } else {
    // binary: records one after the other; binary_compressed: each field's values for all
    // points together (structure of arrays).
    const bool soa = data == Data::Compressed;
    const unsigned char* base = soa ? decompressed.data() : body;
    std::vector<std::size_t> fieldStart(fields.size());
    for (std::size_t k = 0, start = 0; k < fields.size(); ++k) {
      fieldStart[k] = start;
      start += n * fields[k].size * fields[k].count;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (i % step == 0) reportProgress(options.progress, "reading points", double(i) / double(n));
      for (std::size_t k = 0; k < fields.size(); ++k) {
        const Field& f = fields[k];
        if (roles[k] == Role::Skip) continue;
        const unsigned char* at =
            soa ? base + fieldStart[k] + i * f.size * f.count : base + i * record + f.offset;
        if (roles[k] == Role::Colour) {
          setColour(i, packedColour(at));
          continue;
        }
        for (std::size_t e = 0; e < f.count; ++e) store(k, i, e, loadBinary(at + e * f.size, f));
      }
    }
  }
  reportProgress(options.progress, "reading points", 1.0);
  applyInvalidPolicy(file, result, options);
  return result;
}

}  // namespace pf::pointcloud
