// The Python module `spa` (issue #19): `import spa` with PYTHONPATH=build/python, or after
// `cmake --install build --component python`. docs/guide/python.md lists the API.
#include "bindings.h"
#include "spa/core/log.h"
#include "spa/core/runtime.h"

PYBIND11_MODULE(spa, m) {
  using namespace spa::python;
  m.doc() = "spa: semantic-preserved point-based human avatars (numpy in, numpy out).";
  m.attr("__version__") = SPA_VERSION;
  spa::configure_runtime();  // as the CLI's main: threads, allocator, OpenMP wait policy
  bind_errors(m);
  bind_body_model(m);
  bind_params(m);
  bind_io(m);
  bind_avatar(m);
  bind_evaluate(m);
  bind_render(m);
  bind_train(m);
  m.def(
      "set_log_level",
      [](const std::string& level) {
        if (level == "quiet") spa::log::set_level(spa::log::Level::Quiet);
        else if (level == "normal") spa::log::set_level(spa::log::Level::Normal);
        else if (level == "verbose") spa::log::set_level(spa::log::Level::Verbose);
        else throw py::value_error("spa.set_log_level level: " + py::repr(py::str(level)).cast<std::string>() +
                                   " (valid: quiet, normal, verbose)");
      },
      py::arg("level"), R"(Sets how much spa logs on stderr.

Parameters
----------
level : str
    'quiet' (warnings and errors), 'normal' or 'verbose' (the CLI's --quiet / --verbose).)");
  m.def(
      "set_threads", [](int n) {
        // More threads than this only thrash (and OpenMP aborts when it cannot create them).
        constexpr int kMaxThreads = 1024;
        if (n < 0 || n > kMaxThreads)
          throw py::value_error("spa.set_threads n: " + std::to_string(n) + " (0 = all hardware threads, at most " +
                                std::to_string(kMaxThreads) + ")");
        spa::configure_runtime({n});
      },
      py::arg("n"), R"(Sets the LibTorch and OpenMP threads spa uses.

Parameters
----------
n : int
    0..1024; 0 = all hardware threads.)");
  m.def("get_threads", &spa::runtime_threads, R"(The LibTorch and OpenMP threads spa uses.

Returns
-------
int)");
}
