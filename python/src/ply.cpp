// The PLY header and vertex byte ranges of the core (pointcloud/ply_header.h,
// pointcloud/ply_vertices.h) for the tiling of pointfan.distributed: the layout of a binary
// file's vertices, reading and writing a range of them, and writing a header.

#include "common.h"

#include "pointcloud/ply_header.h"
#include "pointcloud/ply_vertices.h"

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>

namespace pf::python {

namespace {

using pointcloud::PlyEncoding;
using pointcloud::PlyField;
using pointcloud::PlyType;
using pointcloud::PlyVertexLayout;

PlyEncoding encodingFromName(const std::string& name) {
  for (PlyEncoding e :
       {PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian})
    if (name == pointcloud::plyEncodingKeyword(e)) return e;
  throw InputError("PLY format '" + name +
                   "' is not one of ascii, binary_little_endian, binary_big_endian");
}

PlyType typeFromName(const std::string& name, const std::string& what) {
  PlyType type;
  if (!pointcloud::parsePlyType(name, type))
    throw InputError(what + ": '" + name + "' is not a PLY type");
  return type;
}

py::tuple layoutState(const PlyVertexLayout& l) {
  py::list fields;
  for (const auto& f : l.fields) fields.append(py::make_tuple(f.name, f.typeName, f.offset));
  return py::make_tuple(l.path, pointcloud::plyEncodingKeyword(l.encoding), l.count, l.recordBytes,
                        l.dataOffset, fields, l.faces, l.hasFaces, l.hasNormals, l.hasColors);
}

PlyVertexLayout layoutFromState(const py::tuple& s) {
  if (s.size() != 10) throw InputError("PlyLayout: bad pickled state");
  PlyVertexLayout l;
  l.path = s[0].cast<std::string>();
  l.encoding = encodingFromName(s[1].cast<std::string>());
  l.count = s[2].cast<std::uint64_t>();
  l.recordBytes = s[3].cast<std::uint64_t>();
  l.dataOffset = s[4].cast<std::uint64_t>();
  for (const auto& item : s[5].cast<py::list>()) {
    const auto f = item.cast<py::tuple>();
    PlyField field;
    field.name = f[0].cast<std::string>();
    field.typeName = f[1].cast<std::string>();
    field.type = typeFromName(field.typeName, "PlyLayout field " + field.name);
    field.offset = f[2].cast<std::size_t>();
    l.fields.push_back(std::move(field));
  }
  l.faces = s[6].cast<std::uint64_t>();
  l.hasFaces = s[7].cast<bool>();
  l.hasNormals = s[8].cast<bool>();
  l.hasColors = s[9].cast<bool>();
  return l;
}

}  // namespace

void registerPly(py::module_& m) {
  py::class_<PlyVertexLayout>(
      m, "PlyLayout",
      "Where the vertices of a binary PLY file are (ply_layout): vertex i is the record of "
      "record_size bytes at offset + i * record_size.")
      .def_readonly("path", &PlyVertexLayout::path)
      .def_property_readonly(
          "format",
          [](const PlyVertexLayout& l) { return pointcloud::plyEncodingKeyword(l.encoding); },
          "binary_little_endian or binary_big_endian")
      .def_readonly("count", &PlyVertexLayout::count, "vertices")
      .def_readonly("record_size", &PlyVertexLayout::recordBytes, "bytes of one vertex record")
      .def_readonly("offset", &PlyVertexLayout::dataOffset, "byte offset of the first vertex")
      .def_property_readonly(
          "fields",
          [](const PlyVertexLayout& l) {
            py::list out;
            for (const auto& f : l.fields) out.append(py::make_tuple(f.name, f.typeName, f.offset));
            return out;
          },
          "[(name, PLY type, byte offset in the record)] in record order")
      .def_readonly("faces", &PlyVertexLayout::faces, "faces declared (0 without a face element)")
      .def_readonly("has_faces", &PlyVertexLayout::hasFaces)
      .def_readonly("has_normals", &PlyVertexLayout::hasNormals, "nx, ny, nz all present")
      .def_readonly("has_colors", &PlyVertexLayout::hasColors, "red, green, blue all present")
      .def(
          "read",
          [](const PlyVertexLayout& l, std::uint64_t start, std::uint64_t count) {
            pointcloud::PointCloud c;
            {
              py::gil_scoped_release release;
              c = pointcloud::readPlyVertexRange(l, start, count);
            }
            const bool normals = l.hasNormals, colors = l.hasColors;
            py::object n = py::none(), k = py::none();
            if (normals) n = moveRowsToNumpy<float>(std::move(c.normals));
            if (colors) k = moveRowsToNumpy<float>(std::move(c.colors));
            return py::make_tuple(moveRowsToNumpy<double>(std::move(c.positions)), n, k);
          },
          py::arg("start"), py::arg("count"),
          "Vertices [start, start + count), read from their byte range only: (positions float64 "
          "(n, 3), normals float32 (n, 3) or None, colours float32 in [0, 1] or None), decoded as "
          "pointfan.read decodes them.")
      .def(
          "read_records",
          [](const PlyVertexLayout& l, std::uint64_t start, std::uint64_t count) {
            std::vector<char> bytes;
            {
              py::gil_scoped_release release;
              bytes = pointcloud::readPlyVertexRecords(l, start, count);
            }
            const auto n = static_cast<py::ssize_t>(bytes.size());
            return moveToNumpy<std::uint8_t>(std::move(bytes), {n});
          },
          py::arg("start"), py::arg("count"),
          "The bytes of vertex records [start, start + count) as in the file (uint8, "
          "count * record_size).")
      .def(
          "write_records",
          [](const PlyVertexLayout& l, std::uint64_t start, py::buffer data) {
            const py::buffer_info info = data.request();
            std::size_t bytes = static_cast<std::size_t>(info.itemsize);
            for (std::size_t d = 0; d < info.shape.size(); ++d) {
              // C order without gaps: each stride is the product of the later extents.
              const auto extent = static_cast<std::size_t>(info.shape[info.shape.size() - 1 - d]);
              if (extent > 1 &&
                  static_cast<std::size_t>(info.strides[info.shape.size() - 1 - d]) != bytes)
                throw InputError("write_records: the data must be one contiguous block");
              bytes *= extent;
            }
            py::gil_scoped_release release;
            pointcloud::writePlyVertexRecords(l, start, static_cast<const char*>(info.ptr), bytes);
          },
          py::arg("start"), py::arg("data"),
          "Writes `data` (a contiguous array or bytes of whole records, as in the file) over "
          "vertex records start, start + 1, ... of the existing file, in place.")
      .def("__repr__",
           [](const PlyVertexLayout& l) {
             return "<pointfan.PlyLayout " + l.path + ": " + std::to_string(l.count) +
                    " vertices of " + std::to_string(l.recordBytes) + " bytes at " +
                    std::to_string(l.dataOffset) + ">";
           })
      .def(py::pickle(&layoutState, &layoutFromState));

  m.def(
      "ply_layout",
      [](const std::filesystem::path& path) -> std::optional<PlyVertexLayout> {
        py::gil_scoped_release release;
        return pointcloud::readPlyVertexLayout(path);
      },
      py::arg("path"),
      "The PlyLayout of a binary PLY file's vertices (its header only is read), or None when "
      "the file is not a PLY file or its vertices are not fixed-size records at a fixed place "
      "(ascii, lists in the vertex element or before it). Raises InputError for a missing file, "
      "a damaged header, no x y z, or records that do not fit in the file.");

  m.def(
      "ply_header",
      [](std::uint64_t vertices, const std::vector<std::pair<std::string, std::string>>& properties,
         std::optional<std::uint64_t> faces, const std::vector<std::string>& comments,
         const std::string& format) {
        pointcloud::PlyHeader header;
        header.encoding = encodingFromName(format);
        header.comments = comments;
        pointcloud::PlyElement vertex{"vertex", vertices, {}};
        for (const auto& [name, type] : properties) {
          typeFromName(type, "ply_header property " + name);
          vertex.properties.push_back(pointcloud::plyScalarProperty(name, type));
        }
        header.elements.push_back(std::move(vertex));
        if (faces)
          header.elements.push_back({"face", *faces, {pointcloud::plyIndexListProperty()}});
        return py::bytes(pointcloud::formatPlyHeader(header));
      },
      py::arg("vertices"), py::arg("properties"), py::arg("faces") = py::none(),
      py::arg("comments") = std::vector<std::string>{}, py::arg("format") = "binary_little_endian",
      "The header (bytes) of a PLY file of `vertices` vertices with `properties` [(name, PLY "
      "type)] and, unless faces is None, a face element of `faces` `list uchar int "
      "vertex_indices` records, as pointfan.write writes it; `comments` are whole lines "
      "('comment ...', 'obj_info ...').");
}

}  // namespace pf::python
