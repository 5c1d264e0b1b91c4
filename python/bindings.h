// The parts of the Python module `spa`, one per concept (python/<concept>.cpp); module.cpp
// calls them in this order (errors first: the others' docstrings and translators rely on it).
#pragma once
#include <pybind11/pybind11.h>

namespace spa::python {

namespace py = pybind11;

void bind_errors(py::module_& m);      // spa.Error, FileNotFoundError / ValueError translation
void bind_body_model(py::module_& m);  // spa.BodyModel, spa.BodyModelOutput
void bind_params(py::module_& m);      // spa.load_params, spa.save_params
void bind_io(py::module_& m);          // spa.io.read_npz / read_pickle / read_ply / write_ply
void bind_avatar(py::module_& m);      // spa.Avatar
void bind_evaluate(py::module_& m);    // spa.evaluate
void bind_render(py::module_& m);      // spa.render
void bind_train(py::module_& m);       // spa.train

}  // namespace spa::python
