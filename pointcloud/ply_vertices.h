#pragma once
// PLY vertex records: which point attribute each vertex property is read into (as readPly
// documents it), decoding fixed-size binary records, and reading a byte range of the vertices
// of a binary file without reading the rest, and writing one in place (the Dask driver's
// workers: python/pointfan/).

#include "pointcloud/ply_header.h"
#include "pointcloud/point_cloud.h"

#include <cstdint>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// What a vertex property is read into.
enum class PlyVertexRole { X, Y, Z, NX, NY, NZ, R, G, B, Ignore, Scalar };

/// The role of every vertex property, in property order.
struct PlyVertexRoles {
  std::vector<PlyVertexRole> roles;
  std::vector<int> scalarIndex;    ///< per property: index into PointCloud::scalars, or -1
  std::vector<double> colorScale;  ///< per property: divisor of a colour (typeMax of integers)
  bool hasNormals = false;         ///< nx, ny, nz all present
  bool hasColors = false;          ///< red, green, blue all present
};

/// The roles of `properties` (of the vertex element of `file`): x y z positions; nx ny nz
/// normals when all three are there; red green blue colours when all three are there (integer
/// types divided by their largest value, floats taken as they are); alpha and lists ignored;
/// every other property a scalar, appended to `cloud.scalars` (name, type as written) when
/// `scalars` is set and ignored otherwise. Throws InputError when x, y or z is missing or one of
/// the named properties is a list.
PlyVertexRoles plyVertexRoles(const std::string& file, const std::vector<PlyProperty>& properties,
                              PointCloud& cloud, bool scalars = true);

/// Sizes `cloud` for `n` points with the attributes `roles` fills (zeros).
void preparePlyVertices(const PlyVertexRoles& roles, std::size_t n, PointCloud& cloud);

/// Stores value `v` of property `prop` of vertex `i` in `cloud`.
inline void storePlyVertexValue(PointCloud& c, const PlyVertexRoles& r, std::size_t prop,
                                std::size_t i, double v) {
  switch (r.roles[prop]) {
    case PlyVertexRole::X:
      c.positions[i].x() = v;
      break;
    case PlyVertexRole::Y:
      c.positions[i].y() = v;
      break;
    case PlyVertexRole::Z:
      c.positions[i].z() = v;
      break;
    case PlyVertexRole::NX:
      c.normals[i].x() = static_cast<float>(v);
      break;
    case PlyVertexRole::NY:
      c.normals[i].y() = static_cast<float>(v);
      break;
    case PlyVertexRole::NZ:
      c.normals[i].z() = static_cast<float>(v);
      break;
    case PlyVertexRole::R:
      c.colors[i].x() = static_cast<float>(v / r.colorScale[prop]);
      break;
    case PlyVertexRole::G:
      c.colors[i].y() = static_cast<float>(v / r.colorScale[prop]);
      break;
    case PlyVertexRole::B:
      c.colors[i].z() = static_cast<float>(v / r.colorScale[prop]);
      break;
    case PlyVertexRole::Scalar:
      c.scalars[static_cast<std::size_t>(r.scalarIndex[prop])].values[i] = v;
      break;
    case PlyVertexRole::Ignore:
      break;
  }
}

/// The fields (property, type, offset in the record) of a vertex element without lists.
std::vector<PlyField> plyFields(const PlyElement& vertex);

/// Decodes `count` consecutive fixed-size records at `records` (`recordBytes` each, laid out as
/// `fields`, byte-swapped when `swap`) into points [first, first + count) of `cloud`, which
/// preparePlyVertices has sized.
void decodePlyVertexRecords(const std::vector<PlyField>& fields, std::size_t recordBytes,
                            const PlyVertexRoles& roles, bool swap, const char* records,
                            std::uint64_t first, std::uint64_t count, PointCloud& cloud);

/// Vertices [start, start + count) of the file of `layout` (readPlyVertexLayout), read from
/// their byte range only: positions, and normals and colours as readPly reads them (other
/// properties are left out). Throws InputError "FILE: range START + COUNT is beyond the N
/// vertices" and "FILE: truncated at vertex I" (a file shorter than its layout), and the
/// FileBytes errors for a file that cannot be opened.
PointCloud readPlyVertexRange(const PlyVertexLayout& layout, std::uint64_t start,
                              std::uint64_t count);

/// As readPlyVertexRange, into `cloud`, whose vectors keep their storage (a reader of chunk
/// after chunk allocates once; fresh memory costs page faults, on this project's virtual machine
/// faults in the host too). Every field of `cloud` is replaced.
void readPlyVertexRangeInto(const PlyVertexLayout& layout, std::uint64_t start, std::uint64_t count,
                            PointCloud& cloud);

/// The raw bytes of vertex records [start, start + count) of the file of `layout`, as they are
/// in the file (count * layout.recordBytes bytes); errors as readPlyVertexRange.
std::vector<char> readPlyVertexRecords(const PlyVertexLayout& layout, std::uint64_t start,
                                       std::uint64_t count);

/// Writes `bytes` bytes at `data` (whole records, as in the file) over vertex records
/// [start, start + bytes / recordBytes) of the existing file of `layout`, in place (the file is
/// neither created, truncated nor grown: a writer sizes it first, then fills ranges from many
/// processes). Throws InputError "FILE: cannot write (...)" and, for a partial record or a range
/// beyond the layout's vertices, "FILE: ... is not a range of the N vertices".
void writePlyVertexRecords(const PlyVertexLayout& layout, std::uint64_t start, const char* data,
                           std::size_t bytes);

}  // namespace pf::pointcloud
