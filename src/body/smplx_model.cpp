// SMPL-X loading, validation and the forward pass (/work/shared/docs/SMPLX.md).
#include "spa/body/smplx_model.h"

#include <torch/torch.h>

#include "spa/body/kinematic_tree.h"
#include "spa/body/parts.h"
#include "spa/body/rotation.h"
#include "spa/core/error.h"
#include "spa/core/hash.h"
#include "spa/core/log.h"
#include "spa/core/torch_eigen.h"

namespace spa::body {

namespace F = torch::indexing;

namespace {

std::string shape_str(torch::IntArrayRef s) {
  std::string out = "(";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + (s.size() == 1 ? ",)" : ")");
}

// The 21 extra vertex joints of the smplx package (VertexJointSelector, vertex_ids['smplx']):
// nose, eyes, ears, big toes, small toes, heels, then the finger tips of the left and right hand
// (thumb, index, middle, ring, pinky). They index the real 10475-vertex topology only.
constexpr int64_t kRealSmplxVertices = 10475;
const std::vector<int64_t> kExtraVertexIds = {9120, 9929, 9448, 616,  6,    5770, 5780, 8846, 8463, 8474, 8635,
                                              5361, 4933, 5058, 5169, 5286, 8079, 7669, 7794, 7905, 8022};

// Shape and dtype checks over the arrays of one model file; every error names the file and key.
// release() drops an array once it is converted, so that its memory goes as soon as nothing else
// holds it.
class Validator {
 public:
  Validator(SmplxArrays& arrays, std::string source) : arrays_(arrays), source_(std::move(source)) {
    for (const auto& [k, v] : arrays_) present_ += (present_.empty() ? "" : ", ") + k;
  }

  bool has(const std::string& key) const { return arrays_.count(key) > 0; }

  const torch::Tensor& get(const std::string& key) const {
    auto it = arrays_.find(key);
    SPA_CHECK(it != arrays_.end(), "{}: missing key '{}' (an SMPL-X model file needs it); the file has: {}", source_,
              key, present_);
    SPA_CHECK(it->second.defined(), "{}: key '{}' holds no array", source_, key);
    return it->second;
  }

  // A floating-point array of exactly `expected` (names in `what`, e.g. "(V=10475, 3)").
  torch::Tensor floating(const std::string& key, const std::vector<int64_t>& expected, const std::string& what) {
    const auto& t = get(key);
    SPA_CHECK(t.is_floating_point(), "{}: key '{}' has dtype {}, expected float32 or float64", source_, key,
              std::string(c10::toString(t.scalar_type())));
    check_shape(key, t, expected, what);
    auto d = t.to(torch::kFloat64).contiguous();
    SPA_CHECK(torch::isfinite(d).all().item<bool>(), "{}: key '{}' contains NaN or infinite values", source_, key);
    return d;
  }

  torch::Tensor integral(const std::string& key, const std::vector<int64_t>& expected, const std::string& what) {
    const auto& t = get(key);
    SPA_CHECK(!t.is_floating_point() && !t.is_complex() && t.scalar_type() != torch::kBool,
              "{}: key '{}' has dtype {}, expected an integer type (int32/int64/uint32)", source_, key,
              std::string(c10::toString(t.scalar_type())));
    check_shape(key, t, expected, what);
    return t.to(torch::kLong).contiguous();
  }

  void check_shape(const std::string& key, const torch::Tensor& t, const std::vector<int64_t>& expected,
                   const std::string& what) const {
    bool ok = t.dim() == static_cast<int64_t>(expected.size());
    for (size_t i = 0; ok && i < expected.size(); ++i) ok = expected[i] < 0 || t.size(i) == expected[i];
    SPA_CHECK(ok, "{}: key '{}' has shape {}, expected {}", source_, key, shape_str(t.sizes()), what);
  }

  void release(const std::string& key) { arrays_.erase(key); }

 private:
  SmplxArrays& arrays_;
  std::string source_, present_;
};

// J_regressor [J,V] @ x [V,C] over the vertices the regressor uses (a model's regressor is
// sparse: a few vertices per joint), so that folding it into the 400 shape directions of a v1.1
// model costs milliseconds instead of a dense [55,V] x [V,1200] float64 product. Zero columns add
// exactly nothing, so only the order of the summation differs from the dense product.
torch::Tensor regress(const torch::Tensor& jr, const torch::Tensor& x) {
  const auto used = (jr != 0).any(0).nonzero().squeeze(1);  // [K] int64
  if (used.size(0) * 2 > jr.size(1)) return torch::matmul(jr, x);
  return torch::matmul(jr.index_select(1, used), x.index_select(0, used));
}

// float32 copy of x in one pass (x may be a strided view).
torch::Tensor to_float32(const torch::Tensor& x) {
  return torch::empty(x.sizes(), x.options().dtype(torch::kFloat32)).copy_(x);
}

}  // namespace

SmplxModel SmplxModel::from_arrays(const SmplxArrays& arrays, const std::string& source) {
  SmplxArrays shared = arrays;  // shares the tensors' memory
  return from_arrays_consumed(std::move(shared), source);
}

SmplxModel SmplxModel::from_arrays_consumed(SmplxArrays&& arrays, const std::string& source) {
  Validator val(arrays, source);
  SmplxModel m;
  m.source_ = source;

  // The kinematic tree fixes J; the params layout (SMPLX.md "Forward pass") needs the 55 SMPL-X joints.
  {
    const auto& kt = val.get("kintree_table");
    val.check_shape("kintree_table", kt, {2, -1}, "(2, J=55)");
    auto k = val.integral("kintree_table", {2, -1}, "(2, J=55)");
    SPA_CHECK(k.size(1) == kNumSmplxJoints, "{}: key 'kintree_table' has shape {}, expected (2, 55): SMPL-X has 55 joints",
              source, shape_str(k.sizes()));
    std::vector<int64_t> table(k.data_ptr<int64_t>(), k.data_ptr<int64_t>() + k.numel());
    m.parents_ = parents_from_kintree(table, kNumSmplxJoints, source);
    m.levels_ = joint_levels(m.parents_);
  }
  const int64_t J = kNumSmplxJoints;

  auto vt = val.floating("v_template", {-1, 3}, "(V, 3)");  // [V,3] float64
  const int64_t V = vt.size(0);
  SPA_CHECK(V > 0, "{}: key 'v_template' has no vertices", source);
  const std::string Vs = "V=" + std::to_string(V);

  auto f = val.integral("f", {-1, 3}, "(F, 3)");
  if (f.numel() > 0) {
    const int64_t lo = f.min().item<int64_t>(), hi = f.max().item<int64_t>();
    SPA_CHECK(lo >= 0 && hi < V, "{}: key 'f' indexes vertices {}..{}, expected 0..{} (V = {})", source, lo, hi, V - 1, V);
  }

  auto sd = val.floating("shapedirs", {V, 3, -1}, "(" + Vs + ", 3, 400) for v1.1 or (" + Vs + ", 3, 20) for v1.0");
  const int64_t n = sd.size(2);
  SPA_CHECK(n > 0, "{}: key 'shapedirs' has shape {}, expected at least one component", source, shape_str(sd.sizes()));
  // Layouts as the smplx package reads them: v1.1 holds 300 shape then 100 expression directions,
  // v1.0 holds 10 + 10. Anything below 400 is read the v1.0 way.
  int64_t ns, nx_start, nx;
  if (n >= 400) {
    ns = 300, nx_start = 300, nx = n - 300;
    m.layout_ = n == 400 ? "v1.1" : fmt::format("v1.1-like (300 shape + {} expression)", nx);
  } else {
    ns = std::min<int64_t>(10, n), nx_start = ns, nx = std::min<int64_t>(10, n - ns);
    m.layout_ = n == 20 ? "v1.0" : fmt::format("v1.0-like ({} shape + {} expression of {} components)", ns, nx, n);
  }
  m.num_betas_ = std::min<int64_t>(10, ns);
  m.num_expression_ = std::min<int64_t>(10, nx);

  const int64_t P = 9 * (J - 1);
  {
    auto pd = val.floating("posedirs", {V, 3, P}, fmt::format("({}, 3, {}) = 9 x (J-1) pose features", Vs, P));
    // posedirs as the smplx package multiplies them: [486, V*3] so that pose_feature @ posedirs.
    m.posedirs_ = to_float32(pd.reshape({V * 3, P}).t());
    val.release("posedirs");
  }
  auto jr = val.floating("J_regressor", {J, V}, fmt::format("(J=55, {}), dense", Vs));
  {
    // The shape and expression bases as multiplied, [n,V*3]; SMPLX.md step 4, J = J_regressor @
    // v_shaped, is linear in betas and expression: fold the regressor into the bases once,
    // J = J_template + betas @ J_shape_basis + expr @ J_expr_basis (products in float64).
    auto basis = sd.reshape({V * 3, n}).t();  // [n,V*3]
    m.shape_basis_ = to_float32(basis.narrow(0, 0, ns));
    m.expr_basis_ = to_float32(basis.narrow(0, nx_start, nx));
    auto jdirs = regress(jr, sd.reshape({V, 3 * n})).view({J, 3, n}).permute({2, 0, 1}).reshape({n, J * 3});  // [n,165]
    m.J_shape_basis_ = to_float32(jdirs.narrow(0, 0, ns));
    m.J_expr_basis_ = to_float32(jdirs.narrow(0, nx_start, nx));
    sd = torch::Tensor();
    val.release("shapedirs");
  }
  auto w = val.floating("weights", {V, J}, fmt::format("({}, J=55)", Vs));
  {
    auto rows = w.sum(1);
    const double worst = (rows - 1).abs().max().item<double>();
    const int64_t at = (rows - 1).abs().argmax().item<int64_t>();
    SPA_CHECK(worst < 1e-3, "{}: key 'weights': row {} sums to {}, expected 1 (LBS weights rows sum to 1)", source, at,
              rows[at].item<double>());
    SPA_CHECK(w.min().item<double>() > -1e-4, "{}: key 'weights' has negative entries (min {})", source,
              w.min().item<double>());
  }
  auto hcl = val.floating("hands_componentsl", {-1, 45}, "(45, 45): PCA components as rows");
  auto hcr = val.floating("hands_componentsr", {-1, 45}, "(45, 45): PCA components as rows");
  SPA_CHECK(hcl.size(0) >= 1 && hcl.size(0) <= 45 && hcr.size(0) == hcl.size(0),
            "{}: keys 'hands_componentsl' {} and 'hands_componentsr' {}: expected the same (n <= 45, 45)", source,
            shape_str(hcl.sizes()), shape_str(hcr.sizes()));
  auto hml = val.floating("hands_meanl", {45}, "(45,)");
  auto hmr = val.floating("hands_meanr", {45}, "(45,)");

  const bool has_lmk = val.has("lmk_faces_idx"), has_bary = val.has("lmk_bary_coords");
  SPA_CHECK(has_lmk == has_bary, "{}: key '{}' is present but '{}' is missing (landmarks need both)", source,
            has_lmk ? "lmk_faces_idx" : "lmk_bary_coords", has_lmk ? "lmk_bary_coords" : "lmk_faces_idx");
  if (has_lmk) {
    auto li = val.integral("lmk_faces_idx", {-1}, "(L,)");
    const int64_t L = li.size(0);
    auto lb = val.floating("lmk_bary_coords", {L, 3}, fmt::format("(L={}, 3) matching lmk_faces_idx", L));
    if (L > 0) {
      const int64_t lo = li.min().item<int64_t>(), hi = li.max().item<int64_t>();
      SPA_CHECK(lo >= 0 && hi < f.size(0), "{}: key 'lmk_faces_idx' indexes faces {}..{}, expected 0..{} (F = {})",
                source, lo, hi, f.size(0) - 1, f.size(0));
    }
    m.lmk_faces_idx_ = li;
    m.lmk_bary_coords_ = lb.to(torch::kFloat32);
    m.lmk_vertex_idx_ = f.index_select(0, li).contiguous();  // [L,3]
  }

  // Model tensors are float32; the products that fold J_regressor into the bases use float64.
  m.v_template_ = vt.to(torch::kFloat32);
  m.faces_ = f;
  m.weights_ = w.to(torch::kFloat32);
  m.J_regressor_ = jr.to(torch::kFloat32);
  m.J_template_ = regress(jr, vt).to(torch::kFloat32);  // [55,3]
  m.hands_components_l_ = hcl.to(torch::kFloat32);
  m.hands_components_r_ = hcr.to(torch::kFloat32);
  m.hands_mean_l_ = hml.to(torch::kFloat32);
  m.hands_mean_r_ = hmr.to(torch::kFloat32);
  m.extra_vertex_ids_ = V == kRealSmplxVertices ? torch::tensor(kExtraVertexIds, torch::kLong)
                                                : torch::zeros({0}, torch::kLong);

  MatXf wm(V, J);
  auto wf = m.weights_.contiguous();
  std::memcpy(wm.data(), wf.data_ptr<float>(), sizeof(float) * V * J);
  m.vertex_parts_ = vertex_parts_from_weights(wm);
  auto hash_of = [](const torch::Tensor& t) {
    const auto c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    return fnv1a_hex(c.data_ptr<float>(), sizeof(float) * static_cast<size_t>(c.numel()));
  };
  m.v_template_hash_ = hash_of(m.v_template_);
  m.shape_hash_ = hash_of(m.shapedirs()) + hash_of(m.J_regressor_);
  return m;
}

torch::Tensor SmplxModel::shapedirs() const {
  return shape_basis_.view({shape_basis_.size(0), num_vertices(), 3}).permute({1, 2, 0});
}
torch::Tensor SmplxModel::exprdirs() const {
  return expr_basis_.view({expr_basis_.size(0), num_vertices(), 3}).permute({1, 2, 0});
}

void SmplxModel::to(torch::Device device) {
  for (torch::Tensor* t : {&v_template_, &faces_, &weights_, &posedirs_, &J_regressor_, &shape_basis_, &expr_basis_,
                           &J_template_, &J_shape_basis_, &J_expr_basis_, &hands_components_l_, &hands_components_r_,
                           &hands_mean_l_, &hands_mean_r_, &lmk_faces_idx_, &lmk_bary_coords_, &lmk_vertex_idx_,
                           &extra_vertex_ids_})
    if (t->defined()) *t = t->to(device);
}

SmplxOutput SmplxModel::forward(const SmplxParams& p, const SmplxForwardOptions& opt) const {
  SPA_CHECK(v_template_.defined(), "SmplxModel::forward: the model is empty (load one first)");
  const int64_t B = p.batch();
  const int64_t V = num_vertices(), J = num_joints();
  const int nh = opt.num_pca_comps;
  SPA_CHECK(nh >= 0 && nh <= num_hand_components(), "SmplxModel::forward: num_pca_comps = {}, the model has {} hand components",
            nh, num_hand_components());
  const int64_t hand_width = nh > 0 ? nh : 45;
  auto check = [&](const char* name, const torch::Tensor& t, int64_t lo, int64_t hi) {
    SPA_CHECK(t.defined(), "SmplxModel::forward: params.{} is not set", name);
    SPA_CHECK(t.dim() == 2 && t.size(0) == B && t.size(1) >= lo && t.size(1) <= hi,
              "SmplxModel::forward: params.{} has shape {}, expected (B={}, {})", name, shape_str(t.sizes()), B,
              lo == hi ? std::to_string(lo) : fmt::format("{}..{}", lo, hi));
    SPA_CHECK(t.scalar_type() == torch::kFloat32, "SmplxModel::forward: params.{} is {}, expected float32", name,
              std::string(c10::toString(t.scalar_type())));
    SPA_CHECK(t.device() == device(), "SmplxModel::forward: params.{} is on {}, the model on {}", name, t.device().str(),
              device().str());
  };
  check("betas", p.betas, 0, num_shape_components());
  check("expression", p.expression, 0, num_expression_components());
  check("global_orient", p.global_orient, 3, 3);
  check("body_pose", p.body_pose, 63, 63);
  check("jaw_pose", p.jaw_pose, 3, 3);
  check("leye_pose", p.leye_pose, 3, 3);
  check("reye_pose", p.reye_pose, 3, 3);
  check("left_hand_pose", p.left_hand_pose, hand_width, hand_width);
  check("right_hand_pose", p.right_hand_pose, hand_width, hand_width);
  check("transl", p.transl, 3, 3);
  const int64_t nb = p.betas.size(1), ne = p.expression.size(1);

  // 1. Hands: PCA coefficients -> axis-angle; data sets store poses relative to hands_mean.
  torch::Tensor lh = p.left_hand_pose, rh = p.right_hand_pose;  // [B,45]
  if (nh > 0) {
    lh = torch::matmul(lh, hands_components_l_.narrow(0, 0, nh));
    rh = torch::matmul(rh, hands_components_r_.narrow(0, 0, nh));
  }
  if (!opt.flat_hand_mean) {
    lh = lh + hands_mean_l_;
    rh = rh + hands_mean_r_;
  }
  // 2. Full pose in joint order.
  auto full_pose = torch::cat({p.global_orient, p.body_pose, p.jaw_pose, p.leye_pose, p.reye_pose, lh, rh}, 1)
                       .view({B, J, 3});  // [B,55,3]

  // 3. Shape and expression blend; 4. joints (regressor folded into the bases, see from_arrays).
  auto v_shaped = v_template_.reshape({1, V * 3}).expand({B, V * 3});  // [B,V*3]
  auto joints = J_template_.reshape({1, J * 3}).expand({B, J * 3});    // [B,165]
  if (nb > 0) {
    v_shaped = v_shaped + torch::matmul(p.betas, shape_basis_.narrow(0, 0, nb));
    joints = joints + torch::matmul(p.betas, J_shape_basis_.narrow(0, 0, nb));
  }
  if (ne > 0) {
    v_shaped = v_shaped + torch::matmul(p.expression, expr_basis_.narrow(0, 0, ne));
    joints = joints + torch::matmul(p.expression, J_expr_basis_.narrow(0, 0, ne));
  }
  joints = joints.view({B, J, 3});

  // 5. Rotations and pose correctives: one [B,486] x [486,V*3] product for the whole batch.
  auto rot = axis_angle_to_matrix(full_pose);  // [B,55,3,3]
  torch::Tensor v_posed = v_shaped;             // [B,V*3]
  if (opt.pose_correctives) {
    auto feature = (rot.narrow(1, 1, J - 1) - torch::eye(3, rot.options())).reshape({B, (J - 1) * 9});
    v_posed = torch::addmm(v_shaped, feature, posedirs_);
  }
  v_posed = v_posed.view({B, V, 3});

  // 6-7. Kinematic chain and rest-relative transforms.
  auto chain = batch_rigid_transform(rot, joints, parents_);

  // 8. LBS: only the top 3 rows of each blended transform are needed, [B,V,12].
  auto A12 = chain.A.narrow(2, 0, 3).reshape({B, J, 12});
  auto T = torch::matmul(weights_, A12).view({B, V, 3, 4});
  auto verts = (T.narrow(3, 0, 3) * v_posed.unsqueeze(2)).sum(-1) + T.select(3, 3);  // [B,V,3]
  auto tr = p.transl.unsqueeze(1);                                                   // [B,1,3]
  verts = verts + tr;

  std::vector<torch::Tensor> all_joints = {chain.posed_joints + tr};
  if (extra_vertex_ids_.numel() > 0) all_joints.push_back(verts.index_select(1, extra_vertex_ids_));
  if (num_landmarks() > 0) {
    auto tri = verts.index_select(1, lmk_vertex_idx_.reshape({-1})).view({B, -1, 3, 3});  // [B,L,3 corners,3]
    all_joints.push_back((tri * lmk_bary_coords_.unsqueeze(0).unsqueeze(-1)).sum(2));
  }

  SmplxOutput out;
  out.vertices = verts;
  out.joints = all_joints.size() == 1 ? all_joints[0] : torch::cat(all_joints, 1);
  out.A = chain.A;
  out.rest_joints = joints;
  out.v_shaped = v_shaped.view({B, V, 3});
  return out;
}

std::vector<int> SmplxModel::hand_vertex_ids() const {
  std::vector<int> ids;
  for (size_t v = 0; v < vertex_parts_.size(); ++v)
    if (vertex_parts_[v] == 4 || vertex_parts_[v] == 5) ids.push_back(static_cast<int>(v));
  return ids;
}

std::vector<int> SmplxModel::face_vertex_ids() const {
  auto w = weights_.to(torch::kCPU);
  auto head = (w.select(1, 15) + w.select(1, 22) + w.select(1, 23) + w.select(1, 24)).contiguous();
  auto z = v_template_.to(torch::kCPU).select(1, 2).contiguous();
  const float head_z = J_template_.to(torch::kCPU)[15][2].item<float>();
  const float* hp = head.data_ptr<float>();
  const float* zp = z.data_ptr<float>();
  std::vector<int> ids;
  for (int64_t v = 0; v < num_vertices(); ++v)
    if (hp[v] >= 0.5f && zp[v] > head_z) ids.push_back(static_cast<int>(v));
  return ids;
}

std::vector<int> SmplxModel::eyeball_face_ids() const {
  auto w = weights_.to(torch::kCPU);
  auto eye = (w.select(1, 23) + w.select(1, 24)).contiguous();
  auto f = faces_.to(torch::kCPU).contiguous();
  const float* ep = eye.data_ptr<float>();
  const int64_t* fp = f.data_ptr<int64_t>();
  std::vector<int> ids;
  for (int64_t i = 0; i < num_faces(); ++i)
    if (ep[fp[3 * i]] >= 0.5f && ep[fp[3 * i + 1]] >= 0.5f && ep[fp[3 * i + 2]] >= 0.5f) ids.push_back(static_cast<int>(i));
  return ids;
}

Mesh SmplxModel::template_mesh() const {
  Mesh mesh;
  mesh.vertices = to_matx3f(v_template_);
  mesh.faces = to_matx3i(faces_);
  mesh.normals = per_vertex_normals(mesh.vertices, mesh.faces);
  mesh.labels.resize(num_vertices());
  for (int64_t v = 0; v < num_vertices(); ++v) mesh.labels[v] = vertex_parts_[v];
  return mesh;
}

}  // namespace spa::body
