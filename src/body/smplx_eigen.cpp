// SmplxEigen: the SMPL-X forward pass on Eigen (smplx_eigen.h). Each step mirrors
// SmplxModel::forward (smplx_model.cpp) in float32; the J_regressor folds use float64 as there.
#include "spa/body/smplx_eigen.h"

#include <algorithm>
#include <cmath>

#include "spa/body/parts.h"
#include "spa/body/smplx_file.h"
#include "spa/core/error.h"
#include "spa/core/huge_pages.h"

namespace spa::body {

namespace {

// Calls f with the elements of a checked floating array as const float* or const double*.
template <class F>
void with_floats(const ArrayView& a, F&& f) {
  if (a.bytes == 4) f(static_cast<const float*>(a.data));
  else f(static_cast<const double*>(a.data));
}

// Columns [c0, c0 + nc) of an array read as [rows, cols], as float32 (column-major). Blocks of
// rows keep both the row-major reads and the column-major writes within cache.
MatXf columns(const ArrayView& a, int64_t rows, int64_t cols, int64_t c0, int64_t nc) {
  MatXf out(rows, nc);
  advise_huge_pages(out.data(), sizeof(float) * static_cast<size_t>(out.size()));
  constexpr int64_t kBlock = 256;
  with_floats(a, [&](const auto* p) {
    for (int64_t r0 = 0; r0 < rows; r0 += kBlock) {
      const int64_t r1 = std::min(rows, r0 + kBlock);
      for (int64_t c = 0; c < nc; ++c)
        for (int64_t r = r0; r < r1; ++r) out(r, c) = static_cast<float>(p[r * cols + c0 + c]);
    }
  });
  return out;
}

// J_regressor [55,V] @ x, x read as [V, cols] (float64 sums over the regressor's non-zeros), as
// [55 * cols / 3 ...]: out(j * 3 + c, k) = sum_v jr(j, v) x(v, c * n + k) for cols = 3 n.
MatXf regress(const ArrayView& jr, const ArrayView& x, int64_t V, int64_t n) {
  Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(kNumSmplxJoints * 3, n);
  with_floats(x, [&](const auto* xp) {
    for (int64_t j = 0; j < kNumSmplxJoints; ++j)
      for (int64_t v = 0; v < V; ++v) {
        const double w = jr.at(j * V + v);
        if (w == 0) continue;
        for (int64_t c = 0; c < 3; ++c)
          for (int64_t k = 0; k < n; ++k) acc(j * 3 + c, k) += w * static_cast<double>(xp[(v * 3 + c) * n + k]);
      }
  });
  return acc.cast<float>();
}

// smplx's batch_rodrigues in float32, as rotation.cpp (the 1e-8 offset included).
Eigen::Matrix3f rodrigues(const float* aa) {
  const float x = aa[0] + 1e-8f, y = aa[1] + 1e-8f, z = aa[2] + 1e-8f;
  const float angle = std::sqrt(x * x + y * y + z * z);
  const float rx = aa[0] / angle, ry = aa[1] / angle, rz = aa[2] / angle;
  const float c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix3f K;
  K << 0, -rz, ry, rz, 0, -rx, -ry, rx, 0;
  return Eigen::Matrix3f::Identity() + s * K + (1 - c) * (K * K);
}

}  // namespace

FrameParams frame_params(const CheckedParams& params, int64_t row) {
  FrameParams out;
  for (int k = 0; k < kNumParamKeys; ++k) {
    const CheckedParam& a = params.keys[k];
    if (a.rows == 0) continue;
    SPA_CHECK(row >= 0 && row < a.rows, "frame_params: row {} of {} frames", row, a.rows);
    out[k].resize(a.width);
    for (int64_t i = 0; i < a.width; ++i) out[k][i] = static_cast<float>((*a.values)[row * a.width + i]);
  }
  return out;
}

SmplxEigen SmplxEigen::load(const fs::path& path, bool blend_shapes) {
  return from_arrays(read_smplx_file(path), path.string(), blend_shapes);
}

SmplxEigen SmplxEigen::from_arrays(io::NpzMap&& arrays, const std::string& source, bool blend_shapes) {
  ArrayViews views;
  for (const auto& [k, a] : arrays) views[k] = view_npy(a);
  SmplxEigen m;
  m.source_ = source;
  m.layout_ = check_smplx_arrays(views, source);
  m.blend_shapes_ = blend_shapes;
  auto release = [&](const char* key) {
    views.erase(key);
    arrays.erase(key);
  };
  const int64_t V = m.layout_.V, F = m.layout_.F, J = kNumSmplxJoints, n = m.layout_.components;
  const ArrayView& vt = views.at("v_template");
  const ArrayView& jr = views.at("J_regressor");
  m.v_template_ = columns(vt, V, 3, 0, 3);
  m.J_template_ = regress(jr, vt, V, 1).reshaped<Eigen::RowMajor>(J, 3);
  m.faces_.resize(F, 3);
  const ArrayView& f = views.at("f");
  for (int64_t i = 0; i < 3 * F; ++i) m.faces_.data()[i] = static_cast<int32_t>(f.index_at(i));
  m.weights_ = columns(views.at("weights"), V, J, 0, J);
  m.vertex_parts_ = vertex_parts_from_weights(m.weights_);
  if (blend_shapes) {
    const ArrayView& sd = views.at("shapedirs");
    const MatXf jdirs = regress(jr, sd, V, n);  // [165,n]
    m.J_shape_basis_ = jdirs.leftCols(m.layout_.ns);
    m.J_expr_basis_ = jdirs.middleCols(m.layout_.nx_start, m.layout_.nx);
    m.shape_basis_ = columns(sd, V * 3, n, 0, m.layout_.ns);
    m.expr_basis_ = columns(sd, V * 3, n, m.layout_.nx_start, m.layout_.nx);
    release("shapedirs");
    m.posedirs_ = columns(views.at("posedirs"), V * 3, 9 * (J - 1), 0, 9 * (J - 1));
    release("posedirs");
    const char* hand_keys[2][2] = {{"hands_componentsl", "hands_meanl"}, {"hands_componentsr", "hands_meanr"}};
    for (int s = 0; s < 2; ++s) {
      m.hands_components_[s] = columns(views.at(hand_keys[s][0]), m.layout_.hand_components, 45, 0, 45);
      m.hands_mean_[s] = columns(views.at(hand_keys[s][1]), 1, 45, 0, 45);
    }
    if (m.layout_.L > 0) {
      const ArrayView& li = views.at("lmk_faces_idx");
      m.lmk_vertex_idx_.resize(m.layout_.L, 3);
      for (int64_t l = 0; l < m.layout_.L; ++l) m.lmk_vertex_idx_.row(l) = m.faces_.row(li.index_at(l));
      m.lmk_bary_coords_ = columns(views.at("lmk_bary_coords"), m.layout_.L, 3, 0, 3);
    }
  }
  if (V == kRealSmplxVertices) m.extra_vertex_ids_ = kExtraVertexIds;
  return m;
}

ModelInfo SmplxEigen::model_info() const {
  ModelInfo info;
  info.layout = layout_.layout;
  info.vertices = layout_.V, info.faces = layout_.F;
  info.joints = kNumSmplxJoints, info.extra_vertex_joints = static_cast<int64_t>(extra_vertex_ids_.size());
  info.landmarks = layout_.L;
  info.shape_components = layout_.ns, info.betas = layout_.num_betas;
  info.expression_components = layout_.nx, info.expression = layout_.num_expression;
  info.hand_components = layout_.hand_components;
  info.hand_vertices = static_cast<int64_t>(hand_vertex_ids(vertex_parts_).size());
  info.face_vertices = static_cast<int64_t>(face_vertex_ids(weights_, v_template_, J_template_(15, 2)).size());
  return info;
}

SmplxEigenOutput SmplxEigen::forward(const FrameParams& p, const SmplxForwardOptions& opt) const {
  SPA_CHECK(blend_shapes_, "SmplxEigen::forward: {} was loaded without its blend shapes", source_);
  const int64_t V = layout_.V, J = kNumSmplxJoints;
  const int nh = opt.num_pca_comps;
  SPA_CHECK(nh >= 0 && nh <= layout_.hand_components,
            "SmplxEigen::forward: num_pca_comps = {}, the model has {} hand components", nh, layout_.hand_components);
  const int64_t hand_width = nh > 0 ? nh : 45;
  const int64_t hi[kNumParamKeys] = {layout_.ns, layout_.nx, 3, 63, 3, 3, 3, hand_width, hand_width, 3};
  for (int k = 0; k < kNumParamKeys; ++k) {
    const auto w = static_cast<int64_t>(p[k].size());
    SPA_CHECK(w == 0 || (k < 2 ? w <= hi[k] : w == hi[k]), "SmplxEigen::forward: params.{} has {} values, expected {}",
              kParamKeys[k], w, k < 2 ? fmt::format("0..{}", hi[k]) : std::to_string(hi[k]));
  }
  auto vec = [&](int k) { return Eigen::Map<const Eigen::VectorXf>(p[k].data(), static_cast<int64_t>(p[k].size())); };

  // 1. Hands: PCA coefficients -> axis-angle; data sets store poses relative to hands_mean.
  float pose[kNumSmplxJoints * 3] = {};
  const int offset[kNumParamKeys] = {-1, -1, 0, 3, 66, 69, 72, 75, 120, -1};
  for (int k = 2; k < 7; ++k)
    for (size_t i = 0; i < p[k].size(); ++i) pose[offset[k] + i] = p[k][i];
  for (int s = 0; s < 2; ++s) {
    Eigen::RowVectorXf h = Eigen::RowVectorXf::Zero(45);
    if (!p[7 + s].empty()) h = nh > 0 ? Eigen::RowVectorXf(vec(7 + s).transpose() * hands_components_[s].topRows(nh))
                                      : Eigen::RowVectorXf(vec(7 + s).transpose());
    if (!opt.flat_hand_mean) h += hands_mean_[s];
    for (int i = 0; i < 45; ++i) pose[offset[7 + s] + i] = h[i];
  }

  // 3. Shape and expression blend; 4. joints (regressor folded into the bases at load).
  Eigen::VectorXf v = Eigen::Map<const Eigen::VectorXf>(v_template_.data(), V * 3);  // [V*3]
  Eigen::VectorXf jt = Eigen::Map<const Eigen::VectorXf>(J_template_.data(), J * 3);  // [165]
  for (int k = 0; k < 2; ++k) {
    const int64_t w = static_cast<int64_t>(p[k].size());
    if (w == 0) continue;
    v += (k == 0 ? shape_basis_ : expr_basis_).leftCols(w) * vec(k);
    jt += (k == 0 ? J_shape_basis_ : J_expr_basis_).leftCols(w) * vec(k);
  }

  // 5. Rotations and pose correctives.
  std::vector<Eigen::Matrix3f> R(J);
  for (int64_t j = 0; j < J; ++j) R[j] = rodrigues(pose + 3 * j);
  if (opt.pose_correctives) {
    Eigen::VectorXf feature(9 * (J - 1));
    for (int64_t j = 1; j < J; ++j)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) feature[(j - 1) * 9 + r * 3 + c] = R[j](r, c) - (r == c ? 1.f : 0.f);
    v += posedirs_ * feature;
  }

  // 6-7. Kinematic chain, G_j = G_parent [R_j | J_j - J_parent], and A_j = [R^g_j | t^g_j - R^g_j J_j].
  const auto& parents = layout_.parents;
  std::vector<Eigen::Matrix4f> G(J);
  Eigen::Matrix<float, Eigen::Dynamic, 12, Eigen::RowMajor> A12(J, 12);
  for (int64_t j = 0; j < J; ++j) {
    const Eigen::Vector3f Jj = jt.segment<3>(3 * j);
    Eigen::Matrix4f local = Eigen::Matrix4f::Identity();
    local.topLeftCorner<3, 3>() = R[j];
    local.topRightCorner<3, 1>() = parents[j] < 0 ? Jj : Eigen::Vector3f(Jj - jt.segment<3>(3 * parents[j]));
    G[j] = parents[j] < 0 ? local : Eigen::Matrix4f(G[parents[j]] * local);
    const Eigen::Matrix3f Rg = G[j].topLeftCorner<3, 3>();
    const Eigen::Vector3f t = G[j].topRightCorner<3, 1>() - Rg * Jj;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) A12(j, r * 4 + c) = Rg(r, c);
      A12(j, r * 4 + 3) = t[r];
    }
  }

  // 8. LBS with the blended top 3 rows of each transform, + transl.
  const Eigen::Matrix<float, Eigen::Dynamic, 12, Eigen::RowMajor> T = weights_ * A12;  // [V,12]
  float tr[3] = {};
  for (size_t i = 0; i < p[9].size(); ++i) tr[i] = p[9][i];
  SmplxEigenOutput out;
  out.vertices.resize(V, 3);
  for (int64_t i = 0; i < V; ++i)
    for (int r = 0; r < 3; ++r)
      out.vertices(i, r) = T(i, r * 4) * v[3 * i] + T(i, r * 4 + 1) * v[3 * i + 1] + T(i, r * 4 + 2) * v[3 * i + 2] +
                           T(i, r * 4 + 3) + tr[r];

  const int64_t E = static_cast<int64_t>(extra_vertex_ids_.size()), L = layout_.L;
  out.joints.resize(J + E + L, 3);
  for (int64_t j = 0; j < J; ++j)
    for (int r = 0; r < 3; ++r) out.joints(j, r) = G[j](r, 3) + tr[r];
  for (int64_t e = 0; e < E; ++e) out.joints.row(J + e) = out.vertices.row(extra_vertex_ids_[e]);
  for (int64_t l = 0; l < L; ++l)
    for (int r = 0; r < 3; ++r)
      out.joints(J + E + l, r) = out.vertices(lmk_vertex_idx_(l, 0), r) * lmk_bary_coords_(l, 0) +
                                 out.vertices(lmk_vertex_idx_(l, 1), r) * lmk_bary_coords_(l, 1) +
                                 out.vertices(lmk_vertex_idx_(l, 2), r) * lmk_bary_coords_(l, 2);
  return out;
}

}  // namespace spa::body
