// spa.load_params / spa.save_params: SMPL-X parameter files with the X-Humans keys (.pkl, .json,
// .npz), through spa's own readers and writers (body/params_io.h), as dicts of (B, N) float32
// arrays that BodyModel.forward(**params) and Avatar.pose(params) take as they are.
#include <fmt/format.h>

#include "bindings.h"
#include "body_model.h"
#include "convert.h"
#include "spa/body/param_arrays.h"
#include "spa/body/params_io.h"

namespace spa::python {

namespace {

py::dict load_params(const py::object& path_obj, const py::object& model_obj) {
  const fs::path path = to_path(path_obj, "spa.load_params path", PathKind::InputFile);
  if (!model_obj.is_none()) {
    if (!py::isinstance<BodyModel>(model_obj))
      throw py::type_error(fmt::format("spa.load_params model: expected None or a spa.BodyModel, got {}",
                                       py::str(py::type::handle_of(model_obj).attr("__name__")).cast<std::string>()));
    const auto& model = model_obj.cast<const BodyModel&>();
    body::SmplxParams p;
    {
      py::gil_scoped_release release;
      p = body::load_params(path, model.model);
    }
    // Widened to the model's widths with zeros (what the forward pass uses), so the dict's
    // shapes are the model's whatever the file held.
    const auto widen = [](const torch::Tensor& t, int64_t n) {
      return t.size(1) >= n ? t : torch::cat({t, torch::zeros({t.size(0), n - t.size(1)}, t.options())}, 1);
    };
    p.betas = widen(p.betas, model.model.num_betas());
    p.expression = widen(p.expression, model.model.num_expression());
    return params_to_py(p);
  }
  body::ParamArrays arrays;
  {
    py::gil_scoped_release release;
    arrays = body::read_param_arrays(path);
    // The same checks as with a model (shapes, frames, NaN / inf), with SMPL-X's largest widths
    // (300 shape, 100 expression components) for the keys whose width is the model's.
    body::check_param_arrays(arrays, path.string(), 300, 100);
  }
  py::dict d;
  for (const auto& [key, a] : arrays) {
    const int64_t rows = a.shape.size() == 2 ? a.shape[0] : 1;
    const int64_t width = rows > 0 ? static_cast<int64_t>(a.values.size()) / rows : 0;
    py::array_t<float> out({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(width)});
    for (size_t i = 0; i < a.values.size(); ++i) out.mutable_data()[i] = static_cast<float>(a.values[i]);
    d[py::str(key)] = out;
  }
  return d;
}

void save_params(const py::object& path_obj, const py::dict& params) {
  const fs::path path = to_path(path_obj, "spa.save_params path", PathKind::OutputFile);
  const std::string ext = path.extension().string();
  if (ext != ".pkl" && ext != ".npz" && ext != ".json")
    throw py::value_error(fmt::format("spa.save_params path: '{}' has extension '{}', expected .pkl, .npz or .json",
                                      path.string(), ext));
  // Any betas / expression width a file may hold; the X-Humans widths for the rest.
  ParamWidths widths;
  py::dict kw;
  for (auto kv : params) kw[kv.first] = kv.second;
  const auto width_of = [&](const char* key, int64_t fallback) {
    if (!kw.contains(key) || kw[key].is_none()) return fallback;
    const auto a = float_array(kw[key], std::string("spa.save_params params: ") + key);
    return a.ndim() >= 1 ? static_cast<int64_t>(a.shape(a.ndim() - 1)) : int64_t{0};
  };
  widths.betas = width_of("betas", 10);
  widths.expression = width_of("expression", 10);
  // Per row beyond the float32 tensors: the writer's copy and the file image in memory (JSON text:
  // about 24 bytes a number).
  const double row_values = static_cast<double>(widths.betas + widths.expression + 2 * widths.hands + 63 + 5 * 3);
  const body::SmplxParams p = params_from_py(kw, nullptr, widths, 1, "spa.save_params params:",
                                             row_values * (ext == ".json" ? 24 : 8), "1 row");
  py::gil_scoped_release release;
  if (ext == ".pkl") body::save_params_pkl(path, p);
  else if (ext == ".npz") body::save_params_npz(path, p);
  else body::save_params_json(path, p);
}

}  // namespace

void bind_params(py::module_& m) {
  m.def("load_params", &load_params, py::arg("path"), py::arg("model") = py::none(),
        R"(Reads SMPL-X parameters (.pkl / .json / .npz with the X-Humans keys) with spa's reader.

Parameters
----------
path : str, bytes or os.PathLike
    A regular file.
model : BodyModel or None
    None: the keys the file holds; a BodyModel: every key, missing ones zero, betas / expression
    widened to the model's (what `spa pose` poses).

Returns
-------
dict
    {key: (B, n) float32}: axis-angle poses in radians (hands 45-d, relative to the hand mean),
    transl in metres, betas / expression coefficients.

Bad sizes and NaN / inf in the file raise spa.Error naming the file and key.)");
  m.def("save_params", &save_params, py::arg("path"), py::arg("params"),
        R"(Writes {key: (B, N) or (N,) array} as .pkl (the X-Humans layout), .npz or .json by extension.

Parameters
----------
path : str, bytes or os.PathLike
    A new file or a regular file (not a folder, FIFO or device); .pkl, .npz or .json.
params : dict
    {key: array_like} with the X-Humans names; values finite real numbers (any float or int dtype
    and layout), (n,), (B, n) or (B, n/3, 3): axis-angle in radians, transl in metres. Missing keys
    are written as zeros; the widths are checked (hands 45, body_pose 63, betas / expression any,
    the rest 3).)");
}

}  // namespace spa::python
