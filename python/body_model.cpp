// spa.BodyModel: the SMPL-X model with the constructor and forward() keywords of the official
// smplx.SMPLX (defaults included: use_pca=True with 6 components, flat_hand_mean=False,
// num_betas = num_expression_coeffs = 10, batch_size=1), so smplx code ports by changing the
// import. Inputs are numpy array_likes; outputs float32 numpy arrays.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "bindings.h"
#include "body_model.h"
#include "convert.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"

namespace spa::python {

BodyModel::BodyModel(const fs::path& p, int64_t betas, int64_t expression, bool pca, int pca_comps, bool flat,
                     int64_t batch)
    : path(p), num_betas(betas), num_expression_coeffs(expression), use_pca(pca), num_pca_comps(pca_comps),
      flat_hand_mean(flat), batch_size(batch) {
  if (betas < 0 || expression < 0)
    throw py::value_error(fmt::format("spa.BodyModel: num_betas = {}, num_expression_coeffs = {} (must be >= 0)",
                                      betas, expression));
  if (batch < 1) throw py::value_error(fmt::format("spa.BodyModel: batch_size = {} (must be >= 1)", batch));
  {
    py::gil_scoped_release release;
    model = body::SmplxModel::load(path);
  }
  // forward() with no arguments poses batch_size rows: refused here when they cannot fit.
  require_memory(static_cast<double>(batch) * forward_bytes_per_row(),
                 fmt::format("spa.BodyModel: batch_size = {} (forward() without parameters)", batch));
  // As smplx: asking for more coefficients than the file holds uses all it has.
  num_betas = std::min(num_betas, model.num_shape_components());
  num_expression_coeffs = std::min(num_expression_coeffs, model.num_expression_components());
  if (use_pca && (num_pca_comps < 1 || num_pca_comps > model.num_hand_components()))
    throw py::value_error(fmt::format("spa.BodyModel: num_pca_comps = {}, the model has {} hand components", num_pca_comps,
                                      model.num_hand_components()));
}

ParamWidths BodyModel::widths() const { return {num_betas, num_expression_coeffs, use_pca ? num_pca_comps : 45}; }

double BodyModel::forward_bytes_per_row() const {
  // The forward pass's tensors per row (body/smplx_model.cpp): v_shaped, v_posed and the vertices
  // (V x 3 each, float32), the per-vertex transforms T (V x 12) and T x v (V x 9), the outputs'
  // numpy copies (V x 3 twice), joints, landmarks and the bone transforms (J x 16 and more).
  const double V = static_cast<double>(model.num_vertices()), J = static_cast<double>(model.num_joints());
  return 4.0 * (V * (3 * 5 + 12 + 9 + 6) + J * (16 * 4 + 9 * 2) + 512);
}

namespace {

fs::path resolve_model_path(const py::object& model_path, const std::string& gender, const std::string& ext) {
  fs::path p = to_path(model_path, "spa.BodyModel model_path", PathKind::InputFileOrDir);
  // As smplx: a folder holds SMPLX_<GENDER>.<ext>.
  if (fs::is_directory(p)) {
    // A file name part, not a path: letters, digits, '_' and '-' only.
    const auto plain = [](const std::string& s) {
      return !s.empty() && s.size() <= 64 && std::all_of(s.begin(), s.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
      });
    };
    if (!plain(gender))
      throw py::value_error(fmt::format("spa.BodyModel gender: {} (model_path is a folder: expected a name such as "
                                        "neutral, male or female)", py::repr(py::str(gender)).cast<std::string>()));
    if (ext != "npz" && ext != "pkl")
      throw py::value_error(fmt::format("spa.BodyModel ext: {} (valid: npz, pkl)", py::repr(py::str(ext)).cast<std::string>()));
    std::string g = gender;
    for (auto& c : g) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    p = to_path(py::str((p / ("SMPLX_" + g + "." + ext)).string()),
                "spa.BodyModel model_path (folder, gender '" + gender + "', ext '" + ext + "')", PathKind::InputFile);
  }
  return p;
}

// The output of forward(): smplx.SMPLXOutput's fields plus A (rest-relative bone transforms).
struct Output {
  py::object vertices, joints, A, v_shaped, full_pose, betas, expression, global_orient, body_pose, left_hand_pose,
      right_hand_pose, jaw_pose, leye_pose, reye_pose, transl;
};

Output forward(const BodyModel& self, const py::dict& kwargs, bool return_verts, bool return_full_pose, bool pose2rot,
               bool return_shaped, bool pose_correctives) {
  if (!pose2rot)
    throw py::value_error("spa.BodyModel.forward: pose2rot=False (rotation-matrix inputs) is not supported; pass "
                          "axis-angle poses");
  const body::SmplxParams p =
      params_from_py(kwargs, &self.model, self.widths(), self.batch_size, "spa.BodyModel.forward:",
                     self.forward_bytes_per_row(), "batch_size");
  body::SmplxForwardOptions fo;
  fo.pose_correctives = pose_correctives;
  fo.flat_hand_mean = self.flat_hand_mean;
  fo.num_pca_comps = self.use_pca ? self.num_pca_comps : 0;
  body::SmplxOutput out;
  torch::Tensor full_pose;
  {
    py::gil_scoped_release release;
    torch::NoGradGuard no_grad;
    out = self.model.forward(p, fo);
    if (return_full_pose) {
      // As smplx: hands after PCA and the mean, in joint order (B, 165).
      torch::Tensor lh = p.left_hand_pose, rh = p.right_hand_pose;
      if (fo.num_pca_comps > 0) {
        lh = torch::matmul(lh, self.model.hands_components_l().narrow(0, 0, fo.num_pca_comps));
        rh = torch::matmul(rh, self.model.hands_components_r().narrow(0, 0, fo.num_pca_comps));
      }
      if (!fo.flat_hand_mean) lh = lh + self.model.hands_mean_l(), rh = rh + self.model.hands_mean_r();
      full_pose = torch::cat({p.global_orient, p.body_pose, p.jaw_pose, p.leye_pose, p.reye_pose, lh, rh}, 1);
    }
  }
  Output o;
  o.vertices = return_verts ? py::object(from_tensor(out.vertices)) : py::none();
  o.joints = from_tensor(out.joints);
  o.A = from_tensor(out.A);
  o.v_shaped = return_shaped ? py::object(from_tensor(out.v_shaped)) : py::none();
  o.full_pose = return_full_pose ? py::object(from_tensor(full_pose)) : py::none();
  o.betas = from_tensor(p.betas);
  o.expression = from_tensor(p.expression);
  o.global_orient = from_tensor(p.global_orient);
  o.body_pose = from_tensor(p.body_pose);
  o.left_hand_pose = from_tensor(p.left_hand_pose);
  o.right_hand_pose = from_tensor(p.right_hand_pose);
  o.jaw_pose = from_tensor(p.jaw_pose);
  o.leye_pose = from_tensor(p.leye_pose);
  o.reye_pose = from_tensor(p.reye_pose);
  o.transl = from_tensor(p.transl);
  return o;
}

const char* kForwardDoc = R"(Poses the model (smplx.SMPLX.forward's keywords and defaults).

Every array parameter is a numpy array_like of finite real numbers (any float or int dtype, any
layout, read-only or not), (B, n), (n,) or (B, n/3, 3); a missing one is zero. B is the largest row
count given (rows of 1 are broadcast), else batch_size. Angles are axis-angle in radians.

Parameters
----------
betas : (B, nb) array_like
    Shape coefficients, nb up to the model's.
global_orient : (B, 3) array_like
    Root rotation.
body_pose : (B, 63) array_like
    Joints 1..21.
left_hand_pose, right_hand_pose : (B, num_pca_comps) or (B, 45) array_like
    PCA coefficients with use_pca, else 15 joints' axis-angle, relative to the hand mean unless
    flat_hand_mean.
transl : (B, 3) array_like
    Translation, metres.
expression : (B, ne) array_like
    Expression coefficients, ne up to the model's.
jaw_pose, leye_pose, reye_pose : (B, 3) array_like
    Jaw and eye rotations.
return_verts, return_full_pose, return_shaped : bool
    As smplx: compute vertices, return full_pose (B, 165), return v_shaped.
pose2rot : bool
    Must be True (axis-angle inputs).
pose_correctives : bool
    False skips the pose blend shapes (spa's --no-correctives).

Returns
-------
BodyModelOutput
    vertices (B, V, 3) float32 metres, joints (B, J', 3) (55 + extra vertex joints + landmarks),
    A (B, 55, 4, 4), v_shaped (B, V, 3), full_pose (B, 165) or None, and the parameters as used,
    (B, n) float32 each.

Raises MemoryError (with the size it needs) when the batch does not fit in the memory left.)";

}  // namespace

void bind_body_model(py::module_& m) {
  py::class_<Output>(m, "BodyModelOutput", "Result of BodyModel.forward (smplx.SMPLXOutput's fields plus A).")
      .def_readonly("vertices", &Output::vertices, "(B, V, 3) float32 posed vertices, + transl (None without return_verts)")
      .def_readonly("joints", &Output::joints, "(B, J', 3) float32: 55 posed joints, extra vertex joints, landmarks")
      .def_readonly("A", &Output::A, "(B, 55, 4, 4) float32 rest-relative bone transforms (without transl)")
      .def_readonly("v_shaped", &Output::v_shaped, "(B, V, 3) float32 rest-pose shaped vertices")
      .def_readonly("full_pose", &Output::full_pose, "(B, 165) float32 with return_full_pose, else None")
      .def_readonly("betas", &Output::betas, "(B, nb) float32 shape coefficients as used")
      .def_readonly("expression", &Output::expression, "(B, ne) float32 expression coefficients as used")
      .def_readonly("global_orient", &Output::global_orient, "(B, 3) float32 root rotation as used, axis-angle, radians")
      .def_readonly("body_pose", &Output::body_pose, "(B, 63) float32 body pose as used, axis-angle, radians")
      .def_readonly("left_hand_pose", &Output::left_hand_pose,
                    "(B, 45) float32 left hand pose as used (PCA expanded), axis-angle, radians")
      .def_readonly("right_hand_pose", &Output::right_hand_pose,
                    "(B, 45) float32 right hand pose as used (PCA expanded), axis-angle, radians")
      .def_readonly("jaw_pose", &Output::jaw_pose, "(B, 3) float32 jaw rotation as used, axis-angle, radians")
      .def_readonly("leye_pose", &Output::leye_pose, "(B, 3) float32 left eye rotation as used, axis-angle, radians")
      .def_readonly("reye_pose", &Output::reye_pose, "(B, 3) float32 right eye rotation as used, axis-angle, radians")
      .def_readonly("transl", &Output::transl, "(B, 3) float32 translation as used, metres");

  auto forward_fn = [](const BodyModel& self, py::object betas, py::object global_orient, py::object body_pose,
                       py::object left_hand_pose, py::object right_hand_pose, py::object transl, py::object expression,
                       py::object jaw_pose, py::object leye_pose, py::object reye_pose, bool return_verts,
                       bool return_full_pose, bool pose2rot, bool return_shaped, bool pose_correctives) {
    py::dict kw;
    kw["betas"] = betas, kw["global_orient"] = global_orient, kw["body_pose"] = body_pose;
    kw["left_hand_pose"] = left_hand_pose, kw["right_hand_pose"] = right_hand_pose, kw["transl"] = transl;
    kw["expression"] = expression, kw["jaw_pose"] = jaw_pose, kw["leye_pose"] = leye_pose, kw["reye_pose"] = reye_pose;
    return forward(self, kw, return_verts, return_full_pose, pose2rot, return_shaped, pose_correctives);
  };
  auto forward_args = [](auto& cls, const char* name, auto fn) {
    cls.def(name, fn, py::arg("betas") = py::none(), py::arg("global_orient") = py::none(),
            py::arg("body_pose") = py::none(), py::arg("left_hand_pose") = py::none(),
            py::arg("right_hand_pose") = py::none(), py::arg("transl") = py::none(), py::arg("expression") = py::none(),
            py::arg("jaw_pose") = py::none(), py::arg("leye_pose") = py::none(), py::arg("reye_pose") = py::none(),
            py::arg("return_verts") = true, py::arg("return_full_pose") = false, py::arg("pose2rot") = true,
            py::arg("return_shaped") = true, py::arg("pose_correctives") = true, kForwardDoc);
  };

  py::class_<BodyModel> cls(m, "BodyModel", R"(An SMPL-X body model (.npz / .pkl, v1.0 or v1.1, any V and F).

The constructor's arguments are smplx.SMPLX's.

Parameters
----------
model_path : str, bytes or os.PathLike
    The model file (a regular file), or a folder holding SMPLX_<GENDER>.<ext>.
num_betas, num_expression_coeffs : int
    Shape and expression coefficients used, >= 0 (capped at the model's).
use_pca : bool
    Hand poses as PCA coefficients; X-Humans and spa's own files use 45-d hand poses: pass
    use_pca=False for those.
num_pca_comps : int
    With use_pca: 1..the model's hand components.
flat_hand_mean : bool
    Hand poses relative to the flat hand instead of the mean hand.
batch_size : int
    Rows when no parameter gives B, >= 1 (MemoryError when they cannot fit).
gender : str
    With a folder: the file's gender, a plain name (neutral, male, female).
ext : str
    With a folder: npz or pkl.)");
  cls.def(py::init([](const py::object& model_path, int64_t num_betas, int64_t num_expression_coeffs, bool use_pca,
                      int num_pca_comps, bool flat_hand_mean, int64_t batch_size, const std::string& gender,
                      const std::string& ext) {
            return std::make_unique<BodyModel>(resolve_model_path(model_path, gender, ext), num_betas,
                                               num_expression_coeffs, use_pca, num_pca_comps, flat_hand_mean,
                                               batch_size);
          }),
          py::arg("model_path"), py::arg("num_betas") = 10, py::arg("num_expression_coeffs") = 10,
          py::arg("use_pca") = true, py::arg("num_pca_comps") = 6, py::arg("flat_hand_mean") = false,
          py::arg("batch_size") = 1, py::arg("gender") = "neutral", py::arg("ext") = "npz");
  forward_args(cls, "forward", forward_fn);
  forward_args(cls, "__call__", forward_fn);
  cls.def_property_readonly("faces", [](const BodyModel& s) { return from_tensor(s.model.faces()); },
                            "(F, 3) int64 triangles")
      .def_property_readonly("parents", [](const BodyModel& s) { return from_vector(s.model.parents()); },
                             "(55,) int32 kinematic tree, parents[0] = -1")
      .def_property_readonly("parts", [](const BodyModel& s) { return from_vector(s.model.vertex_parts()); },
                             "(V,) int32 semantic part per vertex, 0..7 (part_names)")
      .def_property_readonly_static("part_names", [](const py::object&) {
        std::vector<std::string> names;
        for (int i = 0; i < body::kNumParts; ++i) names.push_back(body::part_name(i));
        return names;
      }, "list of str: the 8 part names, indexed by part id (parts, Avatar labels)")
      .def_property_readonly_static("joint_names", [](const py::object&) {
        std::vector<std::string> names;
        for (int j = 0; j < body::kNumSmplxJoints; ++j) names.push_back(body::joint_name(j));
        return names;
      }, "list of str: the 55 SMPL-X joint names, in joint order")
      .def_property_readonly("v_template", [](const BodyModel& s) { return from_tensor(s.model.v_template()); },
                             "(V, 3) float32 rest vertices")
      .def_property_readonly("lbs_weights", [](const BodyModel& s) { return from_tensor(s.model.lbs_weights()); },
                             "(V, 55) float32 skinning weights")
      .def_property_readonly("J_regressor", [](const BodyModel& s) { return from_tensor(s.model.J_regressor()); },
                             "(55, V) float32 joint regressor (joints = J_regressor @ vertices)")
      .def_property_readonly("model_path", [](const BodyModel& s) { return s.path.string(); }, "str: the model file")
      .def_property_readonly("layout", [](const BodyModel& s) { return s.model.layout(); },
                             "str: \"v1.1\" (300 shape + 100 expression) or \"v1.0\" (10 + 10), with the counts if non-standard")
      .def_property_readonly("num_vertices", [](const BodyModel& s) { return s.model.num_vertices(); }, "int: V")
      .def_property_readonly("num_faces", [](const BodyModel& s) { return s.model.num_faces(); }, "int: F")
      .def_property_readonly("num_joints", [](const BodyModel& s) { return s.model.num_joints(); }, "int: 55")
      .def_readonly("num_betas", &BodyModel::num_betas, "int: shape coefficients used (nb)")
      .def_readonly("num_expression_coeffs", &BodyModel::num_expression_coeffs, "int: expression coefficients used (ne)")
      .def_readonly("use_pca", &BodyModel::use_pca, "bool: hand poses are PCA coefficients")
      .def_readonly("num_pca_comps", &BodyModel::num_pca_comps, "int: hand PCA coefficients with use_pca")
      .def_readonly("flat_hand_mean", &BodyModel::flat_hand_mean, "bool: hand poses relative to the flat hand")
      .def_readonly("batch_size", &BodyModel::batch_size, "int: rows when no parameter gives B")
      .def("__repr__", [](const BodyModel& s) {
        return fmt::format("spa.BodyModel('{}', V={}, F={}, layout={}, num_betas={}, use_pca={})", s.path.string(),
                           s.model.num_vertices(), s.model.num_faces(), s.model.layout(), s.num_betas,
                           s.use_pca ? "True" : "False");
      });
}

}  // namespace spa::python
