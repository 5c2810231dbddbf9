#include "pointcloud/ply_vertices.h"

#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace pf::pointcloud {

PlyVertexRoles plyVertexRoles(const std::string& file, const std::vector<PlyProperty>& properties,
                              PointCloud& cloud, bool scalars) {
  PlyVertexRoles r;
  int found[9] = {};
  const char* names[9] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
  for (const auto& p : properties) {
    int role = -1;
    for (int k = 0; k < 9; ++k)
      if (p.name == names[k]) role = k;
    if (role >= 0 && p.isList)
      throw InputError(file + ": vertex property " + p.name + " is a list, expected a number");
    if (role >= 0) found[role]++;
  }
  for (int k = 0; k < 3; ++k)
    if (!found[k]) throw InputError(file + ": vertex element has no '" + names[k] + "' property");
  r.hasNormals = found[3] && found[4] && found[5];
  r.hasColors = found[6] && found[7] && found[8];
  for (const auto& p : properties) {
    PlyVertexRole role = PlyVertexRole::Scalar;
    int scalar = -1;
    double scale = 1.0;
    if (p.isList)
      role = PlyVertexRole::Ignore;
    else if (p.name == "x")
      role = PlyVertexRole::X;
    else if (p.name == "y")
      role = PlyVertexRole::Y;
    else if (p.name == "z")
      role = PlyVertexRole::Z;
    else if (r.hasNormals && p.name == "nx")
      role = PlyVertexRole::NX;
    else if (r.hasNormals && p.name == "ny")
      role = PlyVertexRole::NY;
    else if (r.hasNormals && p.name == "nz")
      role = PlyVertexRole::NZ;
    else if (r.hasColors && (p.name == "red" || p.name == "green" || p.name == "blue")) {
      role = p.name == "red"     ? PlyVertexRole::R
             : p.name == "green" ? PlyVertexRole::G
                                 : PlyVertexRole::B;
      if (plyTypeIsInteger(p.type)) scale = plyTypeMax(p.type);
    } else if (p.name == "alpha")
      role = PlyVertexRole::Ignore;
    if (role == PlyVertexRole::Scalar && !scalars) role = PlyVertexRole::Ignore;
    if (role == PlyVertexRole::Scalar) {
      scalar = static_cast<int>(cloud.scalars.size());
      cloud.scalars.push_back({p.name, p.typeName, {}});
    }
    r.roles.push_back(role);
    r.scalarIndex.push_back(scalar);
    r.colorScale.push_back(scale);
  }
  return r;
}

void preparePlyVertices(const PlyVertexRoles& roles, std::size_t n, PointCloud& c) {
  c.positions.assign(n, Eigen::Vector3d::Zero());
  if (roles.hasNormals) c.normals.assign(n, Eigen::Vector3f::Zero());
  if (roles.hasColors) c.colors.assign(n, Eigen::Vector3f::Zero());
  for (auto& s : c.scalars) s.values.assign(n, 0.0);
}

std::vector<PlyField> plyFields(const PlyElement& vertex) {
  std::vector<PlyField> fields;
  std::size_t offset = 0;
  for (const auto& p : vertex.properties) {
    fields.push_back({p.name, p.typeName, p.type, offset});
    offset += plyTypeSize(p.type);
  }
  return fields;
}

void decodePlyVertexRecords(const std::vector<PlyField>& fields, std::size_t recordBytes,
                            const PlyVertexRoles& roles, bool swap, const char* records,
                            std::uint64_t first, std::uint64_t count, PointCloud& c) {
  // Fast path: float or double x y z (and float normals) first, host byte order, nothing else
  // to decode but the record stride.
  const bool xyzFirst = fields.size() >= 3 && fields[0].name == "x" && fields[1].name == "y" &&
                        fields[2].name == "z" && fields[0].type == fields[1].type &&
                        fields[1].type == fields[2].type &&
                        (fields[0].type == PlyType::Float32 || fields[0].type == PlyType::Float64);
  bool simple = !swap && xyzFirst;
  for (std::size_t k = 3; simple && k < fields.size(); ++k) {
    const PlyVertexRole role = roles.roles[k];
    simple =
        role == PlyVertexRole::Ignore ||
        ((role == PlyVertexRole::NX || role == PlyVertexRole::NY || role == PlyVertexRole::NZ) &&
         fields[k].type == PlyType::Float32);
  }
  if (simple) {
    const bool isFloat = fields[0].type == PlyType::Float32;
    for (std::uint64_t j = 0; j < count; ++j) {
      const char* r = records + j * recordBytes;
      const std::uint64_t i = first + j;
      if (isFloat) {
        float xyz[3];
        std::memcpy(xyz, r, sizeof xyz);
        c.positions[i] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
      } else {
        std::memcpy(c.positions[i].data(), r, 3 * sizeof(double));
      }
      for (std::size_t k = 3; k < fields.size(); ++k) {
        if (roles.roles[k] == PlyVertexRole::Ignore) continue;
        float v;
        std::memcpy(&v, r + fields[k].offset, sizeof v);
        c.normals[i][static_cast<int>(roles.roles[k]) - static_cast<int>(PlyVertexRole::NX)] = v;
      }
    }
    return;
  }
  for (std::uint64_t j = 0; j < count; ++j) {
    const char* r = records + j * recordBytes;
    for (std::size_t k = 0; k < fields.size(); ++k)
      if (roles.roles[k] != PlyVertexRole::Ignore)
        storePlyVertexValue(c, roles, k, static_cast<std::size_t>(first + j),
                            loadPlyValue(r + fields[k].offset, fields[k].type, swap));
  }
}

namespace {

/// Records [start, start + count) of the file of `layout`, checked to be in it when opened,
/// then read with pread (InputFile says why not through a mapping) in blocks of about 1 MiB.
class VertexRecords {
 public:
  VertexRecords(const PlyVertexLayout& layout, std::uint64_t start, std::uint64_t count)
      : layout_(layout), input_(layout.path), start_(start), count_(count) {
    const std::string& file = layout.path;
    if (start > layout.count || count > layout.count - start)
      throw InputError(file + ": range " + std::to_string(start) + " + " + std::to_string(count) +
                       " is beyond the " + std::to_string(layout.count) + " vertices");
    const std::uint64_t end =
        saturatingAdd(layout.dataOffset, saturatingMultiply(start + count, layout.recordBytes));
    if (end > input_.size()) throw truncatedAt(input_.size());
  }

  /// Calls use(records, first, n) for records [first, first + n) of the range, block by block.
  template <typename Use>
  void read(Use&& use) const {
    const std::uint64_t record = layout_.recordBytes;
    if (count_ == 0 || record == 0) return;
    const std::uint64_t perBlock = std::max<std::uint64_t>(1, (std::uint64_t(1) << 20) / record);
    std::vector<char> block(static_cast<std::size_t>(std::min(count_, perBlock) * record));
    for (std::uint64_t first = 0; first < count_; first += perBlock) {
      const std::uint64_t n = std::min(perBlock, count_ - first);
      const std::uint64_t at = layout_.dataOffset + (start_ + first) * record;
      const auto bytes = static_cast<std::size_t>(n * record);
      const std::size_t got = input_.readAt(block.data(), bytes, at);
      if (got < bytes) throw truncatedAt(at + got);  // shortened since it was opened
      use(static_cast<const char*>(block.data()), first, n);
    }
  }

 private:
  InputError truncatedAt(std::uint64_t size) const {
    const std::uint64_t record = layout_.recordBytes;
    const std::uint64_t held =
        size <= layout_.dataOffset || record == 0 ? 0 : (size - layout_.dataOffset) / record;
    return InputError(layout_.path + ": truncated at vertex " +
                      std::to_string(std::max(held, start_)));
  }
  const PlyVertexLayout& layout_;
  const InputFile input_;
  std::uint64_t start_, count_;
};

}  // namespace

void readPlyVertexRangeInto(const PlyVertexLayout& layout, std::uint64_t start, std::uint64_t count,
                            PointCloud& cloud) {
  const VertexRecords records(layout, start, count);
  std::vector<PlyProperty> properties;
  for (const auto& f : layout.fields) {
    PlyProperty p;
    p.name = f.name;
    p.typeName = f.typeName;
    p.type = f.type;
    properties.push_back(std::move(p));
  }
  cloud.scalars.clear();
  cloud.rangeGrid.reset();
  cloud.scanIds.clear();
  cloud.scanners.clear();
  const PlyVertexRoles roles = plyVertexRoles(layout.path, properties, cloud, false);
  // Sized, not filled: every record's position (and normal, colour where the file has them) is
  // decoded over it, and a kept cloud of the same size is then left as it is (filling 2 x 10^6
  // positions with zeros first was 4 % of a partition task).
  const auto n = static_cast<std::size_t>(count);
  cloud.positions.resize(n);
  if (roles.hasNormals)
    cloud.normals.resize(n);
  else
    cloud.normals.clear();
  if (roles.hasColors)
    cloud.colors.resize(n);
  else
    cloud.colors.clear();
  const bool swap = (layout.encoding == PlyEncoding::BinaryBigEndian) == kPlyHostLittleEndian;
  records.read([&](const char* data, std::uint64_t first, std::uint64_t m) {
    decodePlyVertexRecords(layout.fields, static_cast<std::size_t>(layout.recordBytes), roles, swap,
                           data, first, m, cloud);
  });
}

PointCloud readPlyVertexRange(const PlyVertexLayout& layout, std::uint64_t start,
                              std::uint64_t count) {
  PointCloud cloud;
  readPlyVertexRangeInto(layout, start, count, cloud);
  return cloud;
}

std::vector<char> readPlyVertexRecords(const PlyVertexLayout& layout, std::uint64_t start,
                                       std::uint64_t count) {
  const VertexRecords records(layout, start, count);
  std::vector<char> bytes;
  bytes.reserve(static_cast<std::size_t>(count * layout.recordBytes));
  records.read([&](const char* data, std::uint64_t, std::uint64_t n) {
    bytes.insert(bytes.end(), data, data + n * layout.recordBytes);
  });
  return bytes;
}

void writePlyVertexRecords(const PlyVertexLayout& layout, std::uint64_t start, const char* data,
                           std::size_t bytes) {
  const std::string& file = layout.path;
  const std::uint64_t count = layout.recordBytes ? bytes / layout.recordBytes : 0;
  if (layout.recordBytes == 0 || bytes % layout.recordBytes != 0 || start > layout.count ||
      count > layout.count - start)
    throw InputError(file + ": " + std::to_string(bytes) + " bytes of " +
                     std::to_string(layout.recordBytes) + "-byte records at vertex " +
                     std::to_string(start) + " is not a range of the " +
                     std::to_string(layout.count) + " vertices");
  if (bytes == 0) return;
  const int fd = ::open(file.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(file + ": cannot write (" + std::strerror(errno) + ")");
  auto at = static_cast<off_t>(layout.dataOffset + start * layout.recordBytes);
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t n = ::pwrite(fd, data + done, bytes - done, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : EIO;
      ::close(fd);
      throw InputError(file + ": cannot write (" + std::strerror(error) + ")");
    }
    done += static_cast<std::size_t>(n);
    at += n;
  }
  if (::close(fd) != 0) throw InputError(file + ": cannot write (" + std::strerror(errno) + ")");
}

}  // namespace pf::pointcloud
