#pragma once
// What the binding sources of the `_pointfan` extension share: NumPy conversions, the progress
// callback that turns Ctrl-C into pf::Cancelled, and the registration functions of each source.

#include "pointcloud/neighbourhood.h"
#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace pf::python {

namespace py = pybind11;

/// A NumPy array that takes over `values` (no copy): the vector moves to the heap and is freed
/// with the array. `shape` must hold values.size() * sizeof(T) / sizeof(Scalar) scalars.
template <typename Scalar, typename T>
py::array_t<Scalar> moveToNumpy(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  auto* owner = new std::vector<T>(std::move(values));
  py::capsule free(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<Scalar>(shape, reinterpret_cast<const Scalar*>(owner->data()), free);
}

/// An n x 3 NumPy array (n rows of a fixed-size Eigen vector), taking over `values`.
template <typename Scalar>
py::array_t<Scalar> moveRowsToNumpy(std::vector<Eigen::Matrix<Scalar, 3, 1>>&& values) {
  const auto n = static_cast<py::ssize_t>(values.size());
  return moveToNumpy<Scalar>(std::move(values), {n, 3});
}

/// Reads an n x 3 array of any real dtype (converted, C-contiguous) into rows; throws InputError
/// naming `what` when the shape is not (n, 3) or a value is not finite and `finite` is set.
template <typename Scalar>
std::vector<Eigen::Matrix<Scalar, 3, 1>> rowsFromNumpy(const py::handle& object,
                                                       const std::string& what) {
  auto array = py::array_t<Scalar, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array) throw InputError(what + ": not an array of numbers");
  if (array.ndim() != 2 || array.shape(1) != 3)
    throw InputError(what + ": expected an array of shape (n, 3), got " +
                     std::to_string(array.ndim()) + " dimensions");
  const auto n = static_cast<std::size_t>(array.shape(0));
  std::vector<Eigen::Matrix<Scalar, 3, 1>> rows(n);
  if (n) std::memcpy(static_cast<void*>(rows.data()), array.data(), n * 3 * sizeof(Scalar));
  return rows;
}

/// An n x 3 array of any real dtype as rows without a copy: the array (converted to C order and
/// `Scalar` only where it is not already) is kept alive by the view, whose rows point into it.
/// Throws InputError naming `what` as rowsFromNumpy does. For the chunk passes of the tiled
/// driver, where the copy of a chunk's 48 MB of positions (fresh pages, faulted in) cost more
/// than the pass over them.
template <typename Scalar>
struct RowsView {
  using Row = Eigen::Matrix<Scalar, 3, 1>;
  py::array_t<Scalar, py::array::c_style | py::array::forcecast> array;
  const Row* rows = nullptr;
  std::size_t n = 0;

  RowsView(const py::handle& object, const std::string& what)
      : array(py::array_t<Scalar, py::array::c_style | py::array::forcecast>::ensure(object)) {
    if (!array) throw InputError(what + ": not an array of numbers");
    if (array.ndim() != 2 || array.shape(1) != 3)
      throw InputError(what + ": expected an array of shape (n, 3), got " +
                       std::to_string(array.ndim()) + " dimensions");
    static_assert(sizeof(Row) == 3 * sizeof(Scalar), "rows are packed triples");
    n = static_cast<std::size_t>(array.shape(0));
    rows = reinterpret_cast<const Row*>(array.data());
  }
  const Row* data() const { return rows; }
  std::size_t size() const { return n; }
  const Row& operator[](std::size_t i) const { return rows[i]; }
};

/// A one-dimensional boolean mask of `n` entries from any array-like of truth values; empty
/// (meaning "all") for None. Throws InputError naming `what` on a wrong size.
std::vector<bool> maskFromPython(const py::handle& object, std::size_t n, const std::string& what);

/// A ProgressCallback for C++ work run with the GIL released: it checks for pending signals
/// (Ctrl-C asks the work to stop, which then raises pointfan.Cancelled) and forwards to the
/// optional Python callable `callback(stage, fraction) -> bool | None` (False stops the work).
ProgressCallback makeProgress(py::object callback);

/// NeighbourhoodOptions' default angle limit in degrees, the unit of the max_angle_deg keywords.
double defaultMaxAngleDeg();

/// The core's neighbourhood options from the keywords k, candidates, max_angle_deg (degrees)
/// and threads, checked by pointcloud::validate: out-of-range values raise InputError (a
/// ValueError) with the command line's words, e.g. "k = 300: must be 3 to 255".
pointcloud::NeighbourhoodOptions neighbourhoodOptions(int k, int candidates, double maxAngleDeg,
                                                      int threads, ProgressCallback progress = {});

/// Registration functions of the binding sources (one per source file).
void registerCloud(py::module_& m);       // cloud.cpp: Cloud, Mesh, read, write, pickling
void registerAlgorithms(py::module_& m);  // algorithms.cpp: normals, fans, smooth, reduce, ...
void registerTiles(py::module_& m);       // tiles.cpp: the per-tile entry points
void registerPly(py::module_& m);         // ply.cpp: PLY layout, vertex byte ranges, headers

}  // namespace pf::python
