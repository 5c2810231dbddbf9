// Cloud and Mesh as Python classes: attributes as NumPy views without copies, construction
// from NumPy arrays, pickling (Dask ships clouds between workers), reading and writing files.

#include "common.h"

#include "pointcloud/io.h"

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>

namespace pf::python {

namespace {

using pointcloud::PointCloud;
using pointcloud::ScalarField;
using pointcloud::TriangleMesh;

/// A writable view of `count` rows of `columns` values at `data`, whose base `owner` (the
/// Python object holding the C++ data) is kept alive by the array.
template <typename Scalar>
py::array rowView(const Scalar* data, std::size_t count, py::ssize_t columns, py::handle owner) {
  if (count == 0) return py::array_t<Scalar>(std::vector<py::ssize_t>{0, columns});
  return py::array_t<Scalar>({static_cast<py::ssize_t>(count), columns},
                             {static_cast<py::ssize_t>(columns * sizeof(Scalar)),
                              static_cast<py::ssize_t>(sizeof(Scalar))},
                             data, owner);
}

template <typename Scalar>
py::array vectorView(const Scalar* data, std::size_t count, py::handle owner) {
  if (count == 0) return py::array_t<Scalar>(std::vector<py::ssize_t>{0});
  return py::array_t<Scalar>({static_cast<py::ssize_t>(count)}, {sizeof(Scalar)}, data, owner);
}

/// Copies rows into `target` in place when it already has as many (so earlier views stay
/// valid), or fills an empty attribute; any other size would invalidate views and is refused.
template <typename Scalar>
void assignRows(std::vector<Eigen::Matrix<Scalar, 3, 1>>& target, std::size_t points,
                const py::handle& value, const std::string& what) {
  auto rows = rowsFromNumpy<Scalar>(value, what);
  if (rows.size() != points)
    throw InputError(what + ": has " + std::to_string(rows.size()) + " rows, the cloud has " +
                     std::to_string(points) + " points");
  if (target.size() == rows.size()) {
    if (!rows.empty())
      std::memcpy(static_cast<void*>(target.data()), rows.data(), rows.size() * sizeof(rows[0]));
  } else if (target.empty()) {
    target = std::move(rows);
  } else {
    throw InputError(what + ": cannot change the number of rows of an existing attribute");
  }
}

PointCloud makeCloud(const py::object& positions, const py::object& normals,
                     const py::object& colors) {
  PointCloud cloud;
  cloud.positions = rowsFromNumpy<double>(positions, "positions");
  if (!normals.is_none()) assignRows<float>(cloud.normals, cloud.size(), normals, "normals");
  if (!colors.is_none()) assignRows<float>(cloud.colors, cloud.size(), colors, "colors");
  return cloud;
}

template <typename T>
py::array copyToNumpy(const std::vector<T>& values) {
  py::array_t<T> out(static_cast<py::ssize_t>(values.size()));
  if (!values.empty()) std::memcpy(out.mutable_data(), values.data(), values.size() * sizeof(T));
  return out;
}

py::dict cloudState(const PointCloud& c) {
  py::dict state;
  auto positions = c.positions;
  state["positions"] = moveRowsToNumpy<double>(std::move(positions));
  if (c.hasNormals()) {
    auto normals = c.normals;
    state["normals"] = moveRowsToNumpy<float>(std::move(normals));
  }
  if (c.hasColors()) {
    auto colors = c.colors;
    state["colors"] = moveRowsToNumpy<float>(std::move(colors));
  }
  py::list scalars;
  for (const ScalarField& s : c.scalars)
    scalars.append(py::make_tuple(s.name, s.plyType, copyToNumpy(s.values)));
  state["scalars"] = scalars;
  state["scan_ids"] = copyToNumpy(c.scanIds);
  auto scanners = c.scanners;
  state["scanners"] = moveRowsToNumpy<double>(std::move(scanners));
  if (c.rangeGrid)
    state["range_grid"] = py::make_tuple(c.rangeGrid->rows, c.rangeGrid->cols,
                                         copyToNumpy(c.rangeGrid->pixelToPoint));
  return state;
}

template <typename T>
std::vector<T> vectorFromNumpy(const py::handle& object) {
  auto array = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array) throw InputError("pickled cloud: not an array");
  return std::vector<T>(array.data(), array.data() + array.size());
}

PointCloud cloudFromState(const py::dict& state) {
  PointCloud c;
  c.positions = rowsFromNumpy<double>(state["positions"], "pickled cloud: positions");
  if (state.contains("normals"))
    c.normals = rowsFromNumpy<float>(state["normals"], "pickled cloud: normals");
  if (state.contains("colors"))
    c.colors = rowsFromNumpy<float>(state["colors"], "pickled cloud: colors");
  for (const auto& item : state["scalars"].cast<py::list>()) {
    auto t = item.cast<py::tuple>();
    c.scalars.push_back(
        {t[0].cast<std::string>(), t[1].cast<std::string>(), vectorFromNumpy<double>(t[2])});
  }
  c.scanIds = vectorFromNumpy<std::uint32_t>(state["scan_ids"]);
  c.scanners = rowsFromNumpy<double>(state["scanners"], "pickled cloud: scanners");
  if (state.contains("range_grid")) {
    auto t = state["range_grid"].cast<py::tuple>();
    c.rangeGrid = pointcloud::RangeGrid{t[0].cast<std::int64_t>(), t[1].cast<std::int64_t>(),
                                        vectorFromNumpy<std::int64_t>(t[2])};
  }
  pointcloud::checkConsistent(c);
  return c;
}

std::vector<pointcloud::Triangle> facesFromNumpy(const py::handle& object, std::size_t vertices) {
  auto array = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 2 || array.shape(1) != 3)
    throw InputError("faces: expected an integer array of shape (m, 3)");
  std::vector<pointcloud::Triangle> faces(static_cast<std::size_t>(array.shape(0)));
  const std::int64_t* data = array.data();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int c = 0; c < 3; ++c) {
      const std::int64_t v = data[3 * f + c];
      if (v < 0 || static_cast<std::uint64_t>(v) >= vertices)
        throw InputError("faces: face " + std::to_string(f) + ": vertex index " +
                         std::to_string(v) + " is out of range (the mesh has " +
                         std::to_string(vertices) + " vertices)");
      faces[f][c] = static_cast<std::uint32_t>(v);
    }
  return faces;
}

pointcloud::ReadOptions readOptions(bool dropInvalid) {
  pointcloud::ReadOptions options;
  options.dropInvalid = dropInvalid;
  options.progress = makeProgress(py::none());
  return options;
}

}  // namespace

void registerCloud(py::module_& m) {
  py::class_<PointCloud>(m, "Cloud", R"doc(
A point cloud: positions (n x 3 float64) plus optional normals (n x 3 float32, unit), colours
(n x 3 float32 in [0, 1]), named per-point scalars, scan ids and scanner positions.

The array attributes are NumPy views of the C++ storage, without copies; they keep the cloud
alive. Assigning to an attribute copies into the existing storage (same number of rows), so
views taken before stay valid.)doc")
      .def(py::init(&makeCloud), py::arg("positions"), py::arg("normals") = py::none(),
           py::arg("colors") = py::none(),
           "A cloud from an (n, 3) array of positions and optional (n, 3) normals and colours "
           "(copied).")
      .def("__len__", &PointCloud::size)
      .def_property_readonly("size", &PointCloud::size, "number of points")
      .def_property_readonly("has_normals", &PointCloud::hasNormals)
      .def_property_readonly("has_colors", &PointCloud::hasColors)
      .def_property(
          "positions",
          [](py::object self) {
            auto& c = self.cast<PointCloud&>();
            return rowView(c.positions.empty() ? nullptr : c.positions[0].data(), c.size(), 3,
                           self);
          },
          [](PointCloud& c, py::object v) {
            assignRows<double>(c.positions, c.size(), v, "positions");
          },
          "(n, 3) float64 view of the positions")
      .def_property(
          "normals",
          [](py::object self) -> py::object {
            auto& c = self.cast<PointCloud&>();
            if (!c.hasNormals()) return py::none();
            return rowView(c.normals[0].data(), c.size(), 3, self);
          },
          [](PointCloud& c, py::object v) { assignRows<float>(c.normals, c.size(), v, "normals"); },
          "(n, 3) float32 view of the unit normals, or None")
      .def_property(
          "colors",
          [](py::object self) -> py::object {
            auto& c = self.cast<PointCloud&>();
            if (!c.hasColors()) return py::none();
            return rowView(c.colors[0].data(), c.size(), 3, self);
          },
          [](PointCloud& c, py::object v) { assignRows<float>(c.colors, c.size(), v, "colors"); },
          "(n, 3) float32 view of the RGB colours in [0, 1], or None")
      .def_property_readonly(
          "scalars",
          [](py::object self) {
            auto& c = self.cast<PointCloud&>();
            py::dict out;
            for (const ScalarField& s : c.scalars)
              out[py::str(s.name)] = vectorView(s.values.data(), s.values.size(), self);
            return out;
          },
          "dict of name -> float64 view of each per-point scalar field")
      .def(
          "set_scalar",
          [](PointCloud& c, const std::string& name, py::object values,
             const std::string& plyType) {
            auto array =
                py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(values);
            if (!array || array.ndim() != 1 || static_cast<std::size_t>(array.size()) != c.size())
              throw InputError("scalar " + name + ": expected " + std::to_string(c.size()) +
                               " values (one per point)");
            std::vector<double> copy(array.data(), array.data() + array.size());
            if (ScalarField* existing = c.scalar(name)) {
              std::copy(copy.begin(), copy.end(), existing->values.begin());
              existing->plyType = plyType;
            } else {
              c.scalars.push_back({name, plyType, std::move(copy)});
            }
          },
          py::arg("name"), py::arg("values"), py::arg("ply_type") = "float",
          "Sets (copies) the per-point scalar `name`, written as PLY type `ply_type`.")
      .def_property_readonly(
          "scan_ids",
          [](py::object self) -> py::object {
            auto& c = self.cast<PointCloud&>();
            if (!c.hasScanIds()) return py::none();
            return vectorView(c.scanIds.data(), c.size(), self);
          },
          "uint32 view of the scan each point came from, or None")
      .def_property(
          "scanners",
          [](const PointCloud& c) {
            auto copy = c.scanners;
            return moveRowsToNumpy<double>(std::move(copy));
          },
          [](PointCloud& c, py::object v) { c.scanners = rowsFromNumpy<double>(v, "scanners"); },
          "(s, 3) float64 copy of the scanner positions")
      .def_property_readonly(
          "bbox",
          [](const PointCloud& c) {
            const auto box = pointcloud::boundingBox(c.positions);
            return py::make_tuple(py::array_t<double>(3, box.min.data()),
                                  py::array_t<double>(3, box.max.data()));
          },
          "(min, max) corners of the bounding box; min > max for an empty cloud")
      .def(
          "copy", [](const PointCloud& c) { return PointCloud(c); }, "a deep copy")
      .def("__repr__",
           [](const PointCloud& c) {
             return "<pointfan.Cloud " + std::to_string(c.size()) + " points" +
                    (c.hasNormals() ? ", normals" : "") + (c.hasColors() ? ", colours" : "") + ">";
           })
      .def(py::pickle([](const PointCloud& c) { return cloudState(c); },
                      [](const py::dict& state) { return cloudFromState(state); }));

  py::class_<TriangleMesh>(m, "Mesh", R"doc(
A triangle mesh: `vertices` (a Cloud, with its optional normals and colours) and `faces`
(m x 3 uint32 view, counter-clockwise seen from the side the normals point to).)doc")
      .def(py::init([](py::object vertices, py::object faces) {
             TriangleMesh mesh;
             if (py::isinstance<PointCloud>(vertices))
               mesh.vertices = vertices.cast<const PointCloud&>();
             else
               mesh.vertices.positions = rowsFromNumpy<double>(vertices, "vertices");
             mesh.faces = facesFromNumpy(faces, mesh.vertices.size());
             return mesh;
           }),
           py::arg("vertices"), py::arg("faces"),
           "A mesh from a Cloud (or an (n, 3) array of positions) and an (m, 3) array of vertex "
           "indices (both copied).")
      .def_property_readonly(
          "vertices", [](TriangleMesh& m) -> PointCloud& { return m.vertices; },
          py::return_value_policy::reference_internal, "the vertices (a Cloud sharing memory)")
      .def_property(
          "faces",
          [](py::object self) {
            auto& mesh = self.cast<TriangleMesh&>();
            return rowView(mesh.faces.empty() ? nullptr : mesh.faces[0].data(), mesh.faces.size(),
                           3, self);
          },
          [](TriangleMesh& mesh, py::object v) {
            auto faces = facesFromNumpy(v, mesh.vertices.size());
            if (faces.size() != mesh.faces.size())
              throw InputError(
                  "faces: cannot change the number of faces of a mesh in place "
                  "(make a new Mesh)");
            mesh.faces = std::move(faces);
          },
          "(m, 3) uint32 view of the faces")
      .def("__repr__",
           [](const TriangleMesh& m) {
             return "<pointfan.Mesh " + std::to_string(m.vertices.size()) + " vertices, " +
                    std::to_string(m.faces.size()) + " faces>";
           })
      .def(py::pickle(
          [](const TriangleMesh& m) {
            auto faces = m.faces;
            return py::make_tuple(
                cloudState(m.vertices),
                moveToNumpy<std::uint32_t>(std::move(faces), {py::ssize_t(m.faces.size()), 3}));
          },
          [](const py::tuple& state) {
            TriangleMesh mesh;
            mesh.vertices = cloudFromState(state[0].cast<py::dict>());
            mesh.faces = facesFromNumpy(state[1], mesh.vertices.size());
            return mesh;
          }));

  m.def(
      "read",
      [](const std::filesystem::path& path, bool dropInvalid) {
        auto options = readOptions(dropInvalid);
        py::gil_scoped_release release;
        return pointcloud::readPointCloud(path, options);
      },
      py::arg("path"), py::arg("drop_invalid") = false,
      "Reads a point cloud (.ply, .off, .xyz, .pcd; a mesh gives its vertices).");
  m.def(
      "read_mesh",
      [](const std::filesystem::path& path, bool dropInvalid) {
        auto options = readOptions(dropInvalid);
        py::gil_scoped_release release;
        return pointcloud::readMesh(path, options);
      },
      py::arg("path"), py::arg("drop_invalid") = false,
      "Reads a mesh (.ply, .off, ...); a point-cloud file gives a mesh without faces.");
  m.def(
      "read_file",
      [](const std::filesystem::path& path, bool dropInvalid) {
        auto options = readOptions(dropInvalid);
        pointcloud::ReadResult result;
        {
          py::gil_scoped_release release;
          result = pointcloud::readFile(path, options);
        }
        py::dict info;
        info["format"] = result.format;
        info["dropped"] = result.dropped;
        info["dropped_faces"] = result.droppedFaces;
        info["comments"] = result.comments;
        return py::make_tuple(std::move(result.mesh), info);
      },
      py::arg("path"), py::arg("drop_invalid") = false,
      "Reads any supported file: (Mesh, dict with format, dropped, dropped_faces, comments).");
  m.def(
      "write",
      [](const std::filesystem::path& path, py::object object, bool ascii,
         std::vector<std::string> comments) {
        pointcloud::WriteOptions options;
        options.ascii = ascii;
        options.comments = std::move(comments);
        options.progress = makeProgress(py::none());
        if (py::isinstance<TriangleMesh>(object)) {
          const auto& mesh = object.cast<const TriangleMesh&>();
          py::gil_scoped_release release;
          pointcloud::writeFile(path, mesh, options);
        } else if (py::isinstance<PointCloud>(object)) {
          const auto& cloud = object.cast<const PointCloud&>();
          py::gil_scoped_release release;
          if (path.extension() == ".ply") {
            pointcloud::writePly(path, cloud, options);
          } else {
            TriangleMesh mesh;
            mesh.vertices = cloud;
            pointcloud::writeFile(path, mesh, options);
          }
        } else {
          throw InputError("write: expected a pointfan.Cloud or pointfan.Mesh");
        }
      },
      py::arg("path"), py::arg("obj"), py::arg("ascii") = false,
      py::arg("comments") = std::vector<std::string>{},
      "Writes a Cloud or Mesh by extension (.ply binary unless ascii, .off, .xyz), atomically.");
}

}  // namespace pf::python
