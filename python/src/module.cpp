// The `_pointfan` extension: exceptions, shared helpers, and the registration of every part.

#include "common.h"

#include <cmath>

namespace pf::python {

std::vector<bool> maskFromPython(const py::handle& object, std::size_t n, const std::string& what) {
  if (object.is_none()) return {};
  auto array = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 1)
    throw InputError(what + ": expected a one-dimensional array of truth values");
  if (static_cast<std::size_t>(array.shape(0)) != n)
    throw InputError(what + ": has " + std::to_string(array.shape(0)) + " entries, expected " +
                     std::to_string(n) + " (one per point)");
  const bool* data = array.data();
  return std::vector<bool>(data, data + n);
}

ProgressCallback makeProgress(py::object callback) {
  // The callable is shared by copies of the std::function; it is released with the GIL held.
  auto holder = std::shared_ptr<py::object>(new py::object(std::move(callback)), [](py::object* o) {
    py::gil_scoped_acquire gil;
    delete o;
  });
  return [holder](const std::string& stage, double fraction) -> bool {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
      // The pending KeyboardInterrupt is replaced by pf::Cancelled (pointfan.Cancelled, a
      // KeyboardInterrupt) thrown by the work once it sees the false.
      PyErr_Clear();
      return false;
    }
    if (holder->is_none()) return true;
    py::object answer = (*holder)(stage, fraction);
    return answer.is_none() || answer.cast<bool>();
  };
}

}  // namespace pf::python

PYBIND11_MODULE(_pointfan, m) {
  namespace py = pybind11;
  m.doc() =
      "C++ core of pointfan (Linsen 2001, Point Cloud Representation); use the "
      "`pointfan` package, which wraps it.";
  // InputError is a ValueError (std::invalid_argument), Cancelled a KeyboardInterrupt: the
  // caller's `except ValueError` and Ctrl-C handling see them as they expect.
  py::register_exception<pf::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<pf::Cancelled>(m, "Cancelled", PyExc_KeyboardInterrupt);
#ifdef PF_HAVE_BASELINES
  m.attr("have_baselines") = true;
#else
  m.attr("have_baselines") = false;
#endif
  pf::python::registerCloud(m);
  pf::python::registerAlgorithms(m);
  pf::python::registerTiles(m);
  pf::python::registerPly(m);
}
