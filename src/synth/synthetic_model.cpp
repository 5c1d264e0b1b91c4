// Assembly of the synthetic body model (spa/synth/synthetic_model.h): surface, skinning,
// regressor, blendshapes, hands and landmarks, and the conversion to the npz arrays.
#include "spa/synth/synthetic_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "spa/core/error.h"
#include "spa/core/log.h"
#include "synthetic_model_internal.h"

namespace spa::synth {

namespace {
// The design stands on y = 0; the real template's pelvis sits near the origin, so shift down.
constexpr double kYShift = -1.25;
// Half-mesh vertices per unit of sum(area / target_edge^2) after remeshing (measured).
constexpr double kRemeshDensity = 0.833;
}  // namespace

SyntheticBody build_synthetic_body(const SyntheticModelOptions& options) {
  using namespace bodygen;
  SPA_CHECK(options.layout == "v1.1" || options.layout == "v1.0",
            "make_synthetic_model: layout '{}' unknown, expected v1.1 or v1.0", options.layout);
  SPA_CHECK(options.target_vertices >= 1500 && options.target_vertices <= 200000,
            "make_synthetic_model: target_vertices {} out of range [1500, 200000]", options.target_vertices);
  auto t0 = std::chrono::steady_clock::now();
  auto stage = [&t0](const char* what) {
    auto t1 = std::chrono::steady_clock::now();
    log::debug("synthetic body model: {} {:.2f} s", what, std::chrono::duration<double>(t1 - t0).count());
    t0 = t1;
  };
  const BodyDesign d = make_design();
  // Density: s = 1 gives about 10k vertices; the grid is refined with it (fingers need ~3 mm).
  const double s0 = std::sqrt(10000.0 / double(options.target_vertices));
  const double h = 0.0032 * std::clamp(s0, 0.6, 1.35);
  HalfMesh half = march_half(d, h);
  stage("marching tetrahedra");
  double A = 0;
  for (const auto& f : half.F) {
    Vec3 c = (half.V[f[0]] + half.V[f[1]] + half.V[f[2]]) / 3;
    double e = target_edge(d, c, 1.0);
    A += 0.5 * (half.V[f[1]] - half.V[f[0]]).cross(half.V[f[2]] - half.V[f[0]]).norm() / (e * e);
  }
  const int eye_level = options.target_vertices >= 6000 ? 2 : 1;
  const int eye_vertices = 2 * (eye_level == 2 ? 162 : 42);
  const double half_target = std::max(500.0, 0.5 * double(options.target_vertices - eye_vertices));
  const double s = std::sqrt(A / (kRemeshDensity * half_target));
  remesh_half(d, half, s);
  FullMesh m = mirror_and_close(d, half, eye_level);
  stage("remesh");

  SyntheticBody out;
  const int V = int(m.V.size()), F = int(m.F.size());
  out.parents = smplx_parents();
  out.mirror = m.mirror;
  for (int v = 0; v < V; ++v)
    if (m.eyeball[v] >= 0) out.eyeball_vertices.push_back(v);
  out.weights = skinning_weights(d, m);
  stage("weights");
  std::array<Vec3, kJoints> joints;
  out.j_regressor = joint_regressor(d, m, out.weights, joints);
  stage("regressor");
  out.num_betas = options.layout == "v1.1" ? 300 : 10;
  out.num_expression = options.layout == "v1.1" ? 100 : 10;
  out.shapedirs = shape_directions(d, m, joints, out.weights, out.num_betas, out.num_expression, options.seed,
                                   out.face_vertices);
  out.posedirs = pose_directions(d, m, joints, out.weights, options.seed);
  stage("shape and pose directions");
  hand_pca(joints, options.seed, out.hands_components_l, out.hands_components_r, out.hands_mean_l, out.hands_mean_r);
  std::vector<Vec3> bary, dyn_bary;
  face_landmarks(d, m, out.lmk_faces_idx, bary, out.dynamic_lmk_faces_idx, dyn_bary);
  stage("hands and landmarks");
  out.lmk_bary_coords.resize(51, 3);
  for (int i = 0; i < 51; ++i) out.lmk_bary_coords.row(i) = bary[i].transpose();
  out.dynamic_lmk_bary_coords.resize(dyn_bary.size(), 3);
  for (size_t i = 0; i < dyn_bary.size(); ++i) out.dynamic_lmk_bary_coords.row(i) = dyn_bary[i].transpose();

  out.v_template.resize(V, 3);
  for (int v = 0; v < V; ++v) out.v_template.row(v) = (m.V[v] + Vec3(0, kYShift, 0)).transpose();
  out.faces.resize(F, 3);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) out.faces(f, k) = m.F[f][k];
  // Joints exactly as the regressor gives them (J_regressor @ v_template).
  out.joints = out.j_regressor * out.v_template;
  // Cylindrical texture coordinates (unused by the model, present in the real files).
  out.vt.resize(V, 2);
  const double ymin = out.v_template.col(1).minCoeff(), ymax = out.v_template.col(1).maxCoeff();
  for (int v = 0; v < V; ++v) {
    out.vt(v, 0) = std::atan2(out.v_template(v, 0), out.v_template(v, 2)) / (2 * M_PI) + 0.5;
    out.vt(v, 1) = (out.v_template(v, 1) - ymin) / (ymax - ymin);
  }
  log::debug("synthetic body model: V={} F={} (density {:.3f}, grid {:.4f} m)", V, F, s, h);
  return out;
}

io::NpzMap to_npz(const SyntheticBody& b) {
  const int64_t V = b.v_template.rows(), F = b.faces.rows(), C = b.shapedirs.cols(), P = b.posedirs.cols();
  io::NpzMap z;
  z["v_template"] = io::make_npy<double>({V, 3}, b.v_template.data());
  std::vector<uint32_t> f(F * 3);
  for (int64_t i = 0; i < F; ++i)
    for (int k = 0; k < 3; ++k) f[3 * i + k] = uint32_t(b.faces(i, k));
  z["f"] = io::make_npy<uint32_t>({F, 3}, f.data());
  z["ft"] = io::make_npy<uint32_t>({F, 3}, f.data());
  // [3V, C] -> (V, 3, C) row-major.
  auto dirs = [&](const Eigen::MatrixXd& D, int64_t cols) {
    std::vector<double> a(V * 3 * cols);
    for (int64_t r = 0; r < 3 * V; ++r)
      for (int64_t c = 0; c < cols; ++c) a[r * cols + c] = D(r, c);
    return io::make_npy<double>({V, 3, cols}, a.data());
  };
  z["shapedirs"] = dirs(b.shapedirs, C);
  z["posedirs"] = dirs(b.posedirs, P);
  auto dense = [](const Eigen::MatrixXd& M) {
    std::vector<double> a(M.rows() * M.cols());
    for (int64_t r = 0; r < M.rows(); ++r)
      for (int64_t c = 0; c < M.cols(); ++c) a[r * M.cols() + c] = M(r, c);
    return io::make_npy<double>({int64_t(M.rows()), int64_t(M.cols())}, a.data());
  };
  z["J_regressor"] = dense(b.j_regressor);
  z["weights"] = dense(b.weights);
  std::vector<uint32_t> kt(2 * bodygen::kJoints);
  for (int j = 0; j < bodygen::kJoints; ++j) {
    kt[j] = b.parents[j] < 0 ? 0xFFFFFFFFu : uint32_t(b.parents[j]);
    kt[bodygen::kJoints + j] = uint32_t(j);
  }
  z["kintree_table"] = io::make_npy<uint32_t>({2, bodygen::kJoints}, kt.data());
  z["hands_componentsl"] = dense(b.hands_components_l);
  z["hands_componentsr"] = dense(b.hands_components_r);
  z["hands_meanl"] = io::make_npy<double>({45}, b.hands_mean_l.data());
  z["hands_meanr"] = io::make_npy<double>({45}, b.hands_mean_r.data());
  z["lmk_faces_idx"] = io::make_npy<int64_t>({51}, b.lmk_faces_idx.data());
  z["lmk_bary_coords"] = io::make_npy<double>({51, 3}, b.lmk_bary_coords.data());
  z["dynamic_lmk_faces_idx"] = io::make_npy<int64_t>({79, 17}, b.dynamic_lmk_faces_idx.data());
  z["dynamic_lmk_bary_coords"] = io::make_npy<double>({79, 17, 3}, b.dynamic_lmk_bary_coords.data());
  z["vt"] = io::make_npy<double>({V, 2}, b.vt.data());
  return z;
}

io::NpzMap make_synthetic_model(const SyntheticModelOptions& options) {
  return to_npz(build_synthetic_body(options));
}

}  // namespace spa::synth
