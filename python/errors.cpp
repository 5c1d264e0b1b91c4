// Exceptions: spa::Error becomes spa.Error (a RuntimeError) with spa's message; missing inputs
// FileNotFoundError (errno and filename set, as open() raises it); LibTorch's own errors spa.Error
// without the C++ backtrace. Bad arguments raise ValueError where they are checked (convert.h).
#include <cerrno>
#include <cstring>

#include <c10/util/Exception.h>

#include "bindings.h"
#include "convert.h"
#include "spa/core/error.h"

namespace spa::python {

void bind_errors(py::module_& m) {
  // Never destroyed: a static py::object would be released after the interpreter has gone.
  static auto& error = *new py::exception<Error>(m, "Error", PyExc_RuntimeError);
  error.doc() = "Raised for spa's own failures (corrupt files, mismatched models, failed steps), with spa's message.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const FileNotFound& e) {
      py::object err = py::module_::import("builtins")
                           .attr("FileNotFoundError")(ENOENT, std::string(e.what()), e.path);
      PyErr_SetObject(PyExc_FileNotFoundError, err.ptr());
    } catch (const Error& e) {
      error(e.what());
    } catch (const c10::Error& e) {
      error(e.what_without_backtrace());
    }
  });
}

}  // namespace spa::python
