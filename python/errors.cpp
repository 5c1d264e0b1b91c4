// Exceptions: spa::Error becomes spa.Error (a RuntimeError) with spa's message; missing inputs
// FileNotFoundError (errno and filename set, as open() raises it); LibTorch's own errors spa.Error
// without the C++ backtrace, or MemoryError when it is the allocator's (it states the bytes asked
// for). Bad arguments raise ValueError where they are checked (convert.h); inputs too big for the
// memory left MemoryError, from the estimate made before allocating (convert.h require_memory).
#include <cerrno>
#include <cstring>

#include <c10/util/Exception.h>

#include "bindings.h"
#include "convert.h"
#include "spa/core/error.h"

namespace spa::python {

namespace {

// Messages may quote a file's bytes or a path that is not UTF-8: decoded with backslash escapes,
// so that the exception keeps its text (PyErr_SetString would leave it empty).
void set_error(PyObject* type, const std::string& message) {
  PyObject* text = PyUnicode_DecodeUTF8(message.data(), static_cast<Py_ssize_t>(message.size()), "backslashreplace");
  if (!text) {
    PyErr_Clear();
    PyErr_SetString(type, "(a message that could not be decoded)");
    return;
  }
  PyErr_SetObject(type, text);
  Py_DECREF(text);
}

}  // namespace

void bind_errors(py::module_& m) {
  // Never destroyed: a static py::object would be released after the interpreter has gone.
  static auto& error = *new py::exception<Error>(m, "Error", PyExc_RuntimeError);
  error.doc() = "Raised for spa's own failures (corrupt files, mismatched models, failed steps), with spa's message.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const MemoryNeeded& e) {
      set_error(PyExc_MemoryError, e.what());
    } catch (const FileNotFound& e) {
      // filename as os functions give it (undecodable bytes as surrogates)
      const std::string what = e.what();
      py::object message = py::reinterpret_steal<py::object>(
          PyUnicode_DecodeUTF8(what.data(), static_cast<Py_ssize_t>(what.size()), "backslashreplace"));
      py::object filename = py::reinterpret_steal<py::object>(
          PyUnicode_DecodeFSDefaultAndSize(e.path.data(), static_cast<Py_ssize_t>(e.path.size())));
      if (!message || !filename) {
        PyErr_Clear();
        set_error(PyExc_FileNotFoundError, what + ": " + e.path);
        return;
      }
      py::object err = py::module_::import("builtins").attr("FileNotFoundError")(ENOENT, message, filename);
      PyErr_SetObject(PyExc_FileNotFoundError, err.ptr());
    } catch (const py::value_error& e) {
      set_error(PyExc_ValueError, e.what());
    } catch (const py::type_error& e) {
      set_error(PyExc_TypeError, e.what());
    } catch (const Error& e) {
      set_error(error.ptr(), e.what());
    } catch (const c10::Error& e) {
      // "DefaultCPUAllocator: can't allocate memory: you tried to allocate N bytes."
      const std::string what = e.what_without_backtrace();
      if (what.find("allocate") != std::string::npos && what.find("bytes") != std::string::npos)
        set_error(PyExc_MemoryError, what);
      else
        set_error(error.ptr(), what);
    }
  });
}

}  // namespace spa::python
