// SMPL-X loading, validation and the forward pass (docs/METHOD.md section 12).
#include "spa/body/smplx_model.h"

#include <torch/torch.h>

#include <cstring>

#include "spa/body/kinematic_tree.h"
#include "spa/body/parts.h"
#include "spa/body/rotation.h"
#include "spa/body/smplx_check.h"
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

// A view of t for the validator (smplx_check.h): t itself when it is contiguous and of a dtype
// the view reads, else a contiguous copy (float64 for half precision) that the view keeps alive.
ArrayView view_tensor(const torch::Tensor& t) {
  ArrayView v;
  v.shape.assign(t.sizes().begin(), t.sizes().end());
  torch::Tensor c = t.contiguous();
  switch (t.scalar_type()) {
    case torch::kFloat: v.kind = 'f', v.bytes = 4, v.dtype = "float32"; break;
    case torch::kDouble: v.kind = 'f', v.bytes = 8, v.dtype = "float64"; break;
    case torch::kHalf:
    case torch::kBFloat16: c = t.to(torch::kFloat64).contiguous(), v.kind = 'f', v.bytes = 8; break;
    case torch::kChar: v.kind = 'i', v.bytes = 1, v.dtype = "int8"; break;
    case torch::kShort: v.kind = 'i', v.bytes = 2, v.dtype = "int16"; break;
    case torch::kInt: v.kind = 'i', v.bytes = 4, v.dtype = "int32"; break;
    case torch::kLong: v.kind = 'i', v.bytes = 8, v.dtype = "int64"; break;
    case torch::kByte: v.kind = 'u', v.bytes = 1, v.dtype = "uint8"; break;
    case torch::kBool: v.kind = 'b', v.bytes = 1, v.dtype = "bool"; break;
    default: v.kind = '?';
  }
  if (v.dtype.empty()) v.dtype = std::string(c10::toString(t.scalar_type()));
  if (v.kind != '?') {
    v.data = c.data_ptr();
    v.keep = std::make_shared<torch::Tensor>(c);
  }
  return v;
}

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
  SmplxLayout layout;
  {
    ArrayViews views;
    for (const auto& [k, t] : arrays)
      if (t.defined()) views[k] = view_tensor(t);
    layout = check_smplx_arrays(views, source);
  }
  // Checked: only conversions from here on. Each array is released once converted, so that its
  // memory goes as soon as nothing else holds it.
  auto take = [&arrays](const char* key, torch::ScalarType type) {
    auto t = arrays.at(key).to(type).contiguous();
    arrays.erase(key);
    return t;
  };
  SmplxModel m;
  m.source_ = source;
  m.layout_ = layout.layout;
  m.parents_ = layout.parents;
  m.levels_ = joint_levels(m.parents_);
  m.num_betas_ = layout.num_betas;
  m.num_expression_ = layout.num_expression;
  const int64_t J = kNumSmplxJoints, V = layout.V, n = layout.components;

  auto vt = take("v_template", torch::kFloat64);  // [V,3]
  auto f = take("f", torch::kLong);
  {
    // posedirs as the smplx package multiplies them: [486, V*3] so that pose_feature @ posedirs.
    auto pd = take("posedirs", torch::kFloat64);
    m.posedirs_ = to_float32(pd.reshape({V * 3, 9 * (J - 1)}).t());
  }
  auto jr = take("J_regressor", torch::kFloat64);
  {
    // The shape and expression bases as multiplied, [n,V*3]; docs/METHOD.md section 12, step 4, J = J_regressor @
    // v_shaped, is linear in betas and expression: fold the regressor into the bases once,
    // J = J_template + betas @ J_shape_basis + expr @ J_expr_basis (products in float64).
    auto sd = take("shapedirs", torch::kFloat64);
    auto basis = sd.reshape({V * 3, n}).t();  // [n,V*3]
    m.shape_basis_ = to_float32(basis.narrow(0, 0, layout.ns));
    m.expr_basis_ = to_float32(basis.narrow(0, layout.nx_start, layout.nx));
    auto jdirs = regress(jr, sd.reshape({V, 3 * n})).view({J, 3, n}).permute({2, 0, 1}).reshape({n, J * 3});  // [n,165]
    m.J_shape_basis_ = to_float32(jdirs.narrow(0, 0, layout.ns));
    m.J_expr_basis_ = to_float32(jdirs.narrow(0, layout.nx_start, layout.nx));
  }
  if (arrays.count("lmk_faces_idx")) {
    m.lmk_faces_idx_ = take("lmk_faces_idx", torch::kLong);
    m.lmk_bary_coords_ = take("lmk_bary_coords", torch::kFloat32);
    m.lmk_vertex_idx_ = f.index_select(0, m.lmk_faces_idx_).contiguous();  // [L,3]
  }

  // Model tensors are float32; the products that fold J_regressor into the bases use float64.
  m.v_template_ = vt.to(torch::kFloat32);
  m.faces_ = f;
  m.weights_ = take("weights", torch::kFloat32);
  m.J_regressor_ = jr.to(torch::kFloat32);
  m.J_template_ = regress(jr, vt).to(torch::kFloat32);  // [55,3]
  m.hands_components_l_ = take("hands_componentsl", torch::kFloat32);
  m.hands_components_r_ = take("hands_componentsr", torch::kFloat32);
  m.hands_mean_l_ = take("hands_meanl", torch::kFloat32);
  m.hands_mean_r_ = take("hands_meanr", torch::kFloat32);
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

std::vector<int> SmplxModel::hand_vertex_ids() const { return body::hand_vertex_ids(vertex_parts_); }

std::vector<int> SmplxModel::face_vertex_ids() const {
  const auto w = weights_.to(torch::kCPU).contiguous();
  MatXf wm(num_vertices(), num_joints());
  std::memcpy(wm.data(), w.data_ptr<float>(), sizeof(float) * wm.size());
  return body::face_vertex_ids(wm, to_matx3f(v_template_.to(torch::kCPU)), J_template_.to(torch::kCPU)[15][2].item<float>());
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
