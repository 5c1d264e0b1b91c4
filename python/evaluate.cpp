// spa.evaluate: the evaluation protocol of `spa eval` (pipeline/evaluate.h) on an Avatar, returning
// what eval writes to metrics.json (rows of CD / CD-MAX / NC / IoU per frame, method and region)
// plus the mean table as markdown.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

#include "avatar.h"
#include "bindings.h"
#include "convert.h"
#include "spa/core/error.h"
#include "spa/data/xhumans.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/evaluate.h"

namespace spa::python {

namespace {

py::dict evaluate(const Avatar& a, const py::object& subject_obj, const std::string& split, const std::string& frames,
                  const std::string& mesher, int samples, int iou_grid, uint64_t seed, bool baselines) {
  const fs::path subject_dir = to_path(subject_obj, "spa.evaluate subject", PathKind::InputDir);
  if (split != "train" && split != "test")
    throw py::value_error(fmt::format("spa.evaluate: split '{}' (valid: train, test)", split));
  if (samples < 1 || iou_grid < 2 || iou_grid > 1024)
    throw py::value_error(fmt::format("spa.evaluate: samples = {}, iou_grid = {} (samples >= 1, iou_grid 2..1024)",
                                      samples, iou_grid));
  // Per frame and mesh pair: the samples of both meshes (points, normals, faces, distances) and the
  // IoU grid's cells (one byte each, both meshes).
  require_memory(double(samples) * 2 * 64 + 2.0 * double(iou_grid) * iou_grid * iou_grid,
                 fmt::format("spa.evaluate: samples = {}, iou_grid = {}", samples, iou_grid));
  const auto names = mesh::mesher_names();
  if (std::find(names.begin(), names.end(), mesher) == names.end())
    throw py::value_error(fmt::format("spa.evaluate mesher: unknown mesher {} (valid: {})",
                                      py::repr(py::str(mesher)).cast<std::string>(), fmt::join(names, ", ")));
  pipeline::EvalOptions o;
  o.split = split;
  try {
    o.range = pipeline::FrameRange::parse(frames);
  } catch (const Error& e) {
    throw py::value_error(fmt::format("spa.evaluate frames: {}", e.what()));
  }
  o.mesher.name = mesher;
  o.metrics.samples = samples;
  o.metrics.iou_grid = iou_grid;
  o.metrics.seed = seed;
  o.baselines = baselines;
  pipeline::EvalReport report;
  {
    py::gil_scoped_release release;
    const auto subject = data::open_xhumans(subject_dir);
    report = pipeline::evaluate_avatar(a.avatar, *a.model, subject, o);
  }
  py::dict d = json_to_py(pipeline::eval_report_json(report));
  d["markdown"] = report.markdown;
  return d;
}

}  // namespace

void bind_evaluate(py::module_& m) {
  m.def("evaluate", &evaluate, py::arg("avatar"), py::arg("subject"), py::arg("split") = "test",
        py::arg("frames") = "", py::arg("mesher") = "spectral", py::arg("samples") = 10000, py::arg("iou_grid") = 128,
        py::arg("seed") = 0, py::arg("baselines") = true,
        R"(Evaluates an Avatar against a subject's scans, as `spa eval` (same options, same numbers).

Parameters
----------
avatar : Avatar
    The avatar to evaluate.
subject : str, bytes or os.PathLike
    An X-Humans subject folder.
split : str
    'train' or 'test'.
frames : str
    A range 'A:B' of the split's frames (B exclusive, either side may be empty); '' = all.
mesher : str
    'spectral' or 'open3d' (the avatar's points are meshed before measuring).
samples : int
    Surface samples per mesh, >= 1.
iou_grid : int
    Cells per axis of the volumetric IoU grid, 2..1024.
seed : int
    Sampling seed, >= 0.
baselines : bool
    Also measure the posed SMPL-X body and the meshed scan points (reference rows).

Returns
-------
dict
    metrics.json's content (docs/reference/formats.md): {'rows': [{'frame', 'method' (avatar |
    smplx | scan-points), 'region' (all | hands | face), 'cd_mm' (mm), 'cd_max_mm' (mm), 'nc'
    (0..1), 'iou', 'bbox_iou', 'seconds', 'iou_cells', 'detached' (mesh pieces apart from the
    largest, in the region), 'train_pose_deg' (mean body-joint rotation to the nearest training
    pose of the subject, degrees; -1: no train split)}], 'train_seconds'}, plus 'markdown' (the
    mean table, str).

Raises MemoryError when samples or iou_grid cannot fit in the memory left.)");
}

}  // namespace spa::python
