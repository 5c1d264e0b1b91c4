// spa.train: `spa train` from Python. The GIL is released while the trainer runs; after every
// step it is taken back briefly to call `progress` and to run Python's signal handlers, so that
// Ctrl-C (KeyboardInterrupt), or any exception raised by `progress`, stops the run at a checkpoint
// (train/trainer.h TrainRequest::on_step) and is then re-raised; resume=True continues it.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <memory>

#include "bindings.h"
#include "body_model.h"
#include "convert.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/train/trainer.h"

namespace spa::python {

namespace {

train::TrainOptions resolve_options(const py::object& preset_obj, const py::object& config_obj) {
  const std::string preset = preset_obj.is_none() ? "" : str_arg(preset_obj, "spa.train preset");
  const auto names = train::TrainOptions::preset_names();
  if (!preset.empty() && std::find(names.begin(), names.end(), preset) == names.end())
    throw py::value_error(fmt::format("spa.train: unknown preset '{}' (valid: {})", preset, fmt::join(names, ", ")));
  Json config = Json::object();
  std::string what = "spa.train config";
  if (py::isinstance<py::dict>(config_obj)) {
    config = py_to_json(config_obj, what);
  } else if (!config_obj.is_none()) {
    const fs::path path = to_path(config_obj, what, PathKind::InputFile);
    config = read_json_file(path);
    if (!config.is_object())
      throw py::value_error(fmt::format("spa.train config: '{}' holds a JSON {}, expected an object", path.string(),
                                        config.type_name()));
    what = path.string();
  }
  try {
    return train::TrainOptions::resolve(preset, config, what);
  } catch (const Error& e) {
    throw py::value_error(e.what());  // unknown keys, wrong types: a bad argument
  } catch (const Json::exception& e) {
    throw py::value_error(fmt::format("{}: {}", what, e.what()));  // a value nlohmann cannot convert
  }
}

py::dict train_avatar(const py::object& model_obj, const py::object& subject_obj, const py::object& out_obj,
                      const py::object& preset, const py::object& config, const py::object& progress,
                      const py::object& seed, bool resume, const py::object& stop_after, bool force) {
  auto options = resolve_options(preset, config);
  if (!seed.is_none()) {
    const auto s = int_arg(seed, "spa.train seed");
    if (s < 0) throw py::value_error(fmt::format("spa.train: seed = {} (must be >= 0)", s));
    options.seed = static_cast<uint64_t>(s);
  }
  if (!stop_after.is_none()) {
    options.stop_after = int_arg(stop_after, "spa.train stop_after");
    if (options.stop_after < 0)
      throw py::value_error(fmt::format("spa.train: stop_after = {} (must be >= 0; None runs to the end)",
                                        options.stop_after));
  }
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("spa.train: progress must be callable (it gets a dict per step)");

  train::TrainRequest req;
  req.subject = to_path(subject_obj, "spa.train subject", PathKind::InputDir);
  req.out = to_path(out_obj, "spa.train out", PathKind::OutputDir);
  req.resume = resume;
  req.force = force;
  std::shared_ptr<const body::SmplxModel> owned;
  const body::SmplxModel* model = nullptr;
  if (py::isinstance<BodyModel>(model_obj)) {
    const auto& bm = model_obj.cast<const BodyModel&>();
    model = &bm.model;
    req.model_path = bm.path;
  } else {
    req.model_path = to_path(model_obj, "spa.train model", PathKind::InputFile);
  }

  std::unique_ptr<py::error_already_set> pending;  // raised by progress or a signal handler
  req.on_step = [&](const train::StepInfo& s) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (progress.is_none()) return true;
      py::dict loss;
      for (const auto& [k, v] : *s.terms) loss[py::str(k)] = v;
      py::dict info;
      info["stage"] = s.stage;
      info["step"] = s.step;
      info["stage_steps"] = s.stage_steps;
      info["done"] = s.done;
      info["total"] = s.total;
      info["loss"] = loss;
      const py::object r = progress(info);
      return !(py::isinstance<py::bool_>(r) && !r.cast<bool>());  // False stops, like Ctrl-C but silently
    } catch (py::error_already_set& e) {
      pending = std::make_unique<py::error_already_set>(std::move(e));
      return false;
    }
  };

  train::TrainResult result;
  {
    py::gil_scoped_release release;
    if (!model) {
      owned = std::make_shared<body::SmplxModel>(body::SmplxModel::load(req.model_path));
      model = owned.get();
    }
    log::info("training preset '{}' (seed {}) on {} -> {}", options.preset, options.seed, req.subject.string(),
              req.out.string());
    result = train::train_avatar(*model, req, options);
  }
  if (pending) {
    log::info("training stopped after {} of {} steps; {}/checkpoint.pt holds it: spa.train(..., resume=True) continues",
              result.steps_done, result.steps_total, req.out.string());
    throw *pending;
  }
  py::dict d;
  d["completed"] = result.completed;
  d["steps_done"] = result.steps_done;
  d["steps_total"] = result.steps_total;
  d["seconds"] = result.seconds;
  d["out"] = req.out.string();
  return d;
}

}  // namespace

void bind_train(py::module_& m) {
  m.def("train", &train_avatar, py::arg("model"), py::arg("subject"), py::arg("out"), py::arg("preset") = py::none(),
        py::arg("config") = py::none(), py::arg("progress") = py::none(), py::arg("seed") = py::none(),
        py::arg("resume") = false, py::arg("stop_after") = py::none(), py::arg("force") = false,
        R"(Trains an avatar from a subject folder, as `spa train` (the same avatar for the same seed).

Parameters
----------
model : BodyModel, str or os.PathLike
    The body model (or model file) to train with.
subject : str, bytes or os.PathLike
    A subject folder in the X-Humans layout.
out : str, bytes or os.PathLike
    The avatar folder, new or empty (a non-empty one is refused unless resume or force).
preset : str or None
    tiny | demo | cpu | paper; None: the config's "preset", else cpu.
config : dict, str, os.PathLike or None
    A dict or JSON file patched over the preset (the keys of docs/reference/config.md, JSON
    values: no NaN or inf).
progress : callable or None
    progress(info) is called after every step with {'stage', 'step', 'stage_steps', 'done',
    'total', 'loss': {term: value}}; returning False stops the run.
seed : int or None
    >= 0; None: the config's (0).
resume : bool
    Continue from out/checkpoint.pt.
stop_after : int or None
    >= 0: stop after this many steps in total, as if interrupted.
force : bool
    Replace an earlier spa train output in out (a folder with avatar.json, train_config.json or
    checkpoint.pt, removed whole).

Returns
-------
dict
    {'completed' (bool), 'steps_done', 'steps_total' (int), 'seconds' (float, wall time), 'out'
    (str)}; the avatar: spa.Avatar.load(out).

Ctrl-C or an exception from progress stops at a checkpoint, then is re-raised.)");
}

}  // namespace spa::python
