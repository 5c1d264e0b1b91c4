// spa.Avatar: a trained (or composed) avatar folder with the body model it poses with: posed
// points (pose), meshes as `spa animate` writes them (mesh), and virtual try-on (compose).
// Parameters are dicts of the X-Humans keys (spa.load_params' result, or BodyModel.forward's
// keywords): hands 45-d axis-angle relative to the hand mean.
#include "avatar.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "bindings.h"
#include "body_model.h"
#include "convert.h"
#include "spa/body/params_io.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/animate.h"

namespace spa::python {

Avatar::~Avatar() {
  std::error_code ec;
  if (!temporary.empty()) fs::remove_all(temporary, ec);
}

namespace {

std::unique_ptr<Avatar> load_avatar(const py::object& dir_obj, const py::object& model_obj) {
  const fs::path dir = to_path(dir_obj, "spa.Avatar.load dir", PathKind::InputDir);
  auto a = std::make_unique<Avatar>();
  const BodyModel* given = model_obj.is_none() || !py::isinstance<BodyModel>(model_obj) ? nullptr
                                                                                         : &model_obj.cast<const BodyModel&>();
  fs::path model_path;
  if (!given && !model_obj.is_none()) model_path = to_path(model_obj, "spa.Avatar.load model", PathKind::InputFile);
  py::gil_scoped_release release;
  a->avatar = pipeline::load_avatar_any(dir);
  if (given) {
    // The model object's arrays, checked as load_body_model checks a file.
    const auto fingerprint = avatar::BodyFingerprint::of(given->model);
    for (const auto& c : a->avatar.components) c.geometry->body.check_matches(fingerprint, dir.string());
    a->model = std::make_shared<body::SmplxModel>(given->model);
    a->model_path = given->path;
  } else {
    a->model = std::make_shared<body::SmplxModel>(a->avatar.load_body_model(model_path));
    a->model_path = model_path.empty() ? a->avatar.model_path() : model_path;
  }
  return a;
}

// params: None (the avatar's template pose), a params file, or a dict of arrays.
body::SmplxParams avatar_params(const Avatar& a, const py::object& params, const std::string& what) {
  if (params.is_none()) return pipeline::template_params(a.avatar, *a.model);
  if (!py::isinstance<py::dict>(params)) {
    const fs::path path = to_path(params, what + " params", PathKind::InputFile);
    py::gil_scoped_release release;
    return body::load_params(path, *a.model);
  }
  const ParamWidths widths{a.model->num_betas(), a.model->num_expression(), 45};
  // Per row: the posed points and normals (N x 3 float32 each) pose() returns.
  const double row_bytes = 24.0 * static_cast<double>(a.avatar.num_points());
  return params_from_py(py::reinterpret_borrow<py::dict>(params), a.model.get(), widths, 1, what + " params:",
                        row_bytes, "1 row");
}

py::tuple pose(const Avatar& a, const py::object& params) {
  const auto p = avatar_params(a, params, "spa.Avatar.pose");
  const int64_t B = p.batch();
  // Each frame is copied into the outputs as it is posed (only one frame's working set at a time).
  const int64_t N = a.avatar.num_points();
  py::array_t<float> points({B, N, int64_t{3}}), normals({B, N, int64_t{3}});
  float* const pts = points.mutable_data();
  float* const nrm = normals.mutable_data();
  pipeline::PosedComposite first;
  {
    py::gil_scoped_release release;
    for (int64_t b = 0; b < B; ++b) {
      pipeline::PosedComposite posed = pipeline::pose_composite(a.avatar, *a.model, p.index(b));
      SPA_CHECK(posed.points.rows() == N && posed.normals.rows() == N,
                "spa.Avatar.pose: frame {} posed {} points, the avatar has {}", b, posed.points.rows(), N);
      std::memcpy(pts + b * N * 3, posed.points.data(), N * 3 * sizeof(float));
      std::memcpy(nrm + b * N * 3, posed.normals.data(), N * 3 * sizeof(float));
      if (b == 0) first = std::move(posed);
    }
  }
  py::array_t<int64_t> labels(N);
  for (int64_t i = 0; i < N; ++i) labels.mutable_data()[i] = first.labels[i];
  return py::make_tuple(points, normals, labels, from_matrix(first.colors));
}

mesh::MesherOptions mesher_options(const std::string& name, int resolution, int depth, const std::string& what) {
  const auto names = mesh::mesher_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw py::value_error(fmt::format("{}: unknown mesher '{}' (valid: {})", what, name, fmt::join(names, ", ")));
  // resolution: cells along the box (its grid holds about resolution^3 cells); depth: octree levels.
  if (resolution < 0 || resolution > 2048 || depth < 1 || depth > 16)
    throw py::value_error(fmt::format("{}: resolution = {}, depth = {} (resolution 0..2048, 0 = auto; depth 1..16)", what,
                                      resolution, depth));
  // The spectral grid (with its padding) as float32 field, spectrum and gradients: about 24 bytes a cell.
  const double cells = std::pow(double(resolution) + 32, 3);
  if (resolution > 0) require_memory(24.0 * cells, fmt::format("{}: resolution = {}", what, resolution));
  mesh::MesherOptions o;
  o.name = name;
  o.resolution = resolution;
  o.depth = depth;
  return o;
}

py::tuple mesh_of(const Avatar& a, const py::object& params, const std::string& mesher, int resolution, int depth,
                  int color_neighbours) {
  const auto p = avatar_params(a, params, "spa.Avatar.mesh");
  if (p.batch() != 1)
    throw py::value_error(fmt::format("spa.Avatar.mesh: params have {} rows, expected 1 (one mesh per call)", p.batch()));
  if (color_neighbours < 1 || color_neighbours > std::min<int64_t>(1024, a.avatar.num_points()))
    throw py::value_error(fmt::format("spa.Avatar.mesh: color_neighbours = {} (1..{}: at most 1024 and the avatar's "
                                      "points)", color_neighbours, std::min<int64_t>(1024, a.avatar.num_points())));
  pipeline::AnimateOptions o;
  o.mesher = mesher_options(mesher, resolution, depth, "spa.Avatar.mesh");
  o.color_neighbours = color_neighbours;
  Mesh m;
  {
    py::gil_scoped_release release;
    m = pipeline::animate_frame(a.avatar, *a.model, p, o);
  }
  return py::make_tuple(from_matrix(m.vertices), from_matrix(m.faces), from_matrix(m.colors));
}

std::vector<int> part_ids(const py::object& parts, const std::string& what) {
  std::string csv;
  if (py::isinstance<py::str>(parts)) {
    csv = parts.cast<std::string>();
  } else {
    if (!py::isinstance<py::iterable>(parts) || py::isinstance<py::dict>(parts) || py::isinstance<py::bytes>(parts))
      throw py::type_error(fmt::format("{}: expected a str or a list of part names or ids, got {}", what,
                                       py::str(py::type::handle_of(parts).attr("__name__")).cast<std::string>()));
    std::vector<std::string> names;
    for (auto item : parts) {
      // ints and numpy integers (not bools) are ids
      const bool is_id = PyIndex_Check(item.ptr()) && !py::isinstance<py::bool_>(item);
      if (!py::isinstance<py::str>(item) && !is_id)
        throw py::type_error(fmt::format("{}: an item is {}, expected a part name (str) or id (int)", what,
                                         py::repr(item).cast<std::string>()));
      if (is_id) {
        const int64_t id = int_arg(item, what);
        if (id < 0 || id >= body::kNumParts)
          throw py::value_error(fmt::format("{}: part id {} (valid: 0..{})", what, id, body::kNumParts - 1));
        names.push_back(body::part_name(static_cast<int>(id)));
      } else {
        names.push_back(py::str(item).cast<std::string>());
      }
    }
    csv = fmt::format("{}", fmt::join(names, ","));
  }
  try {
    const auto ids = body::parse_part_names(csv);
    if (ids.empty()) throw py::value_error(fmt::format("{}: no parts given", what));
    return ids;
  } catch (const Error& e) {
    throw py::value_error(fmt::format("{}: {}", what, e.what()));
  }
}

std::unique_ptr<Avatar> compose(const Avatar& base, const py::object& donor_obj, const py::object& parts,
                                const std::string& mode, const py::object& out_obj, bool force) {
  pipeline::ComposeMode cm;
  try {
    cm = pipeline::parse_compose_mode(mode);
  } catch (const Error& e) {
    throw py::value_error(fmt::format("spa.Avatar.compose: {}", e.what()));
  }
  const fs::path donor = py::isinstance<Avatar>(donor_obj) ? donor_obj.cast<const Avatar&>().avatar.root
                                                           : to_path(donor_obj, "spa.Avatar.compose donor", PathKind::InputDir);
  const auto ids = part_ids(parts, "spa.Avatar.compose parts");
  auto out = std::make_unique<Avatar>();
  fs::path dir;
  if (out_obj.is_none()) {
    dir = py::module_::import("tempfile").attr("mkdtemp")(py::arg("prefix") = "spa_composed_").cast<std::string>();
    out->temporary = dir;
  } else {
    dir = to_path(out_obj, "spa.Avatar.compose out", PathKind::OutputDir);
  }
  py::gil_scoped_release release;
  pipeline::compose_avatars(base.avatar.root, donor, ids, cm, dir, force);
  out->avatar = pipeline::load_avatar_any(dir);
  const auto fingerprint = avatar::BodyFingerprint::of(*base.model);
  for (const auto& c : out->avatar.components) c.geometry->body.check_matches(fingerprint, dir.string());
  out->model = base.model;
  out->model_path = base.model_path;
  return out;
}

}  // namespace

void bind_avatar(py::module_& m) {
  py::class_<Avatar>(m, "Avatar", R"(A trained avatar folder (spa train / spa.train) or a composed one.

Avatar.load(dir, model=None): model is a BodyModel or a model file; None uses the one the avatar
was trained with. Parameters (params=) are a dict of the X-Humans keys ((B, N) arrays, hands 45-d
relative to the hand mean: spa.load_params' result), a params file, or None for the avatar's
template pose.)")
      .def_static("load", &load_avatar, py::arg("dir"), py::arg("model") = py::none(), R"(Loads an avatar folder.

Parameters
----------
dir : str, bytes or os.PathLike
    An avatar folder as spa train / spa.train / Avatar.compose wrote it (avatar.json + avatar.npz,
    or composition.json).
model : BodyModel, str, os.PathLike or None
    The body model to pose it with (the layout must match the one it was trained on); None: the
    model file recorded in the avatar.

Returns
-------
Avatar)")
      .def("pose", &pose, py::arg("params") = py::none(),
           R"(Poses the avatar's points.

Parameters
----------
params : dict, str, os.PathLike or None
    None: the avatar's template pose. A params file (a regular file: .pkl / .json / .npz), or a dict
    of SMPL-X parameters as spa.load_params returns: {key: (B, n) array_like of finite real numbers},
    axis-angle in radians, transl in metres, hands 45-d relative to the hand mean.

Returns
-------
points : (B, N, 3) float32
    Posed points, metres.
normals : (B, N, 3) float32
    Unit normals.
labels : (N,) int64
    Part id per point, 0..7 (BodyModel.part_names).
colours : (N, 3) float32
    RGB in 0..1.

Raises MemoryError when the batch does not fit in the memory left.)")
      .def("mesh", &mesh_of, py::arg("params") = py::none(), py::arg("mesher") = "spectral",
           py::arg("resolution") = 0, py::arg("depth") = 9, py::arg("color_neighbours") = 4,
           R"(One posed, coloured mesh, as `spa animate` writes it.

Parameters
----------
params : dict, str, os.PathLike or None
    One pose (B = 1), as for pose().
mesher : str
    'spectral' (spa's own) or 'open3d' (Poisson, with the Open3D plugin).
resolution : int
    spectral: grid cells per axis, 0..2048 (0 = automatic).
depth : int
    open3d: octree depth, 1..16.
color_neighbours : int
    Points whose colours each vertex blends, 1..1024.

Returns
-------
V : (n, 3) float32
    Vertices, metres.
F : (m, 3) int64
    Triangles (indices into V).
colours : (n, 3) uint8
    RGB per vertex.)")
      .def("compose", &compose, py::arg("donor"), py::arg("parts"), py::arg("mode") = "texture",
           py::arg("out") = py::none(), py::arg("force") = false,
           R"(Virtual try-on: this avatar with some body parts taken from a donor.

Parameters
----------
donor : Avatar, str or os.PathLike
    The avatar (or avatar folder) the parts come from; same body model layout.
parts : str or list of str / int
    Part names such as 'head,left_hand', a list of names, or part ids 0..7 (BodyModel.part_names).
mode : str
    'texture' (the donor's appearance on this avatar's points) or 'points' (the donor's points).
out : str, os.PathLike or None
    A new or empty folder to write the composed avatar to; None: a temporary folder removed with
    the returned Avatar.
force : bool
    Replace an earlier composed avatar in out (a folder with composition.json); any other
    non-empty folder is still refused.

Returns
-------
Avatar
    The composed avatar.)")
      .def_property_readonly("root", [](const Avatar& a) { return a.avatar.root.string(); },
                             "str: the avatar folder.")
      .def_property_readonly("composed", [](const Avatar& a) { return a.avatar.composed(); },
                             "bool: True for a composed avatar (Avatar.compose / spa compose).")
      .def_property_readonly("num_points", [](const Avatar& a) { return a.avatar.num_points(); },
                             "int: N, the number of points.")
      .def_property_readonly("model_path", [](const Avatar& a) { return a.model_path.string(); },
                             "str: the body model file the avatar poses with.")
      .def_property_readonly("config", [](const Avatar& a) {
        return json_to_py(a.avatar.components.front().geometry->config);
      }, "The resolved training config (a dict).")
      .def("template_params", [](const Avatar& a) { return params_to_py(pipeline::template_params(a.avatar, *a.model)); },
           R"(The avatar's template pose.

Returns
-------
dict
    {key: (1, n) float32} SMPL-X parameters (the keys of spa.load_params), axis-angle in radians.)")
      .def("__repr__", [](const Avatar& a) {
        return fmt::format("spa.Avatar('{}', N={}{})", a.avatar.root.string(), a.avatar.num_points(),
                           a.avatar.composed() ? ", composed" : "");
      });
}

}  // namespace spa::python
