// SmplxEigen (the LibTorch-free model of the `spa` front) against SmplxModel: the same file gives
// the same posed vertices and joints (1e-5 m), the same model-info and the same errors.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <functional>

#include "body_test_model.h"
#include "spa/body/params_io.h"
#include "spa/body/smplx_eigen.h"
#include "spa/body/smplx_model.h"
#include "spa/core/error.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxEigen;
using body::SmplxModel;

fs::path write_model(const TempDir& dir, const body::SmplxArrays& arrays, const std::string& name) {
  io::NpzMap npz;
  for (const auto& [k, t] : arrays) npz[k] = io::tensor_to_npy(t.contiguous());
  const fs::path path = dir / name;
  io::write_npz(path, npz);
  return path;
}

// The test model grown to the real SMPL-X vertex count with copies of vertex 0 (no regressor
// weight on them), so that the 21 extra vertex joints are part of the output.
body::SmplxArrays real_vertex_count(body::SmplxArrays a) {
  const int64_t V = a.at("v_template").size(0), extra = body::kRealSmplxVertices - V;
  for (const char* key : {"v_template", "shapedirs", "posedirs", "weights"}) {
    auto& t = a.at(key);
    auto sizes = t.sizes().vec();
    sizes[0] = extra;
    t = torch::cat({t, t.narrow(0, 0, 1).expand(sizes)}, 0);
  }
  a.at("J_regressor") = torch::cat({a.at("J_regressor"), torch::zeros({55, extra}, torch::kFloat64)}, 1);
  return a;
}

body::FrameParams frame_of(const body::SmplxParams& p) {
  body::FrameParams out;
  const auto fields = p.fields();
  for (int k = 0; k < body::kNumParamKeys; ++k) {
    const auto t = fields[k].second->contiguous();
    out[k].assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  }
  return out;
}

Eigen::MatrixXd rows_of(const torch::Tensor& t) {
  const auto c = t.to(torch::kFloat64).contiguous();
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(c.data_ptr<double>(), c.size(0), 3);
}

void expect_same_forward(const fs::path& path) {
  const auto tm = SmplxModel::load(path);
  const auto em = SmplxEigen::load(path);
  struct Case {
    const char* name;
    int hand_width;
    body::SmplxForwardOptions options;
  };
  const Case cases[] = {{"axis-angle hands", 45, {}},
                        {"PCA hands (6)", 6, {true, false, 6}},
                        {"flat hand mean, no correctives", 45, {false, true, 0}}};
  for (const auto& c : cases) {
    auto p = random_params(1, tm.num_betas(), tm.num_expression(), 0.4, 7, c.hand_width);
    p.transl.fill_(0.25);
    const auto ref = tm.forward(p, c.options);
    const auto got = em.forward(frame_of(p), c.options);
    EXPECT_TRUE(all_close(got.vertices.cast<double>(), rows_of(ref.vertices[0]), 0, 1e-5)) << c.name;
    EXPECT_TRUE(all_close(got.joints.cast<double>(), rows_of(ref.joints[0]), 0, 1e-5)) << c.name;
  }
}

TEST(SmplxEigen, SameForwardAsLibTorchBothLayouts) {
  TempDir dir;
  TestModelOptions v10;
  v10.components = 20;
  expect_same_forward(write_model(dir, make_test_model().arrays, "v11.npz"));
  expect_same_forward(write_model(dir, make_test_model(v10).arrays, "v10.npz"));
  // float32 arrays with int32 indices (as some releases store them), and the real vertex count.
  auto a = make_test_model().arrays;
  for (auto& [k, t] : a) t = t.is_floating_point() ? t.to(torch::kFloat32) : t.to(torch::kInt);
  expect_same_forward(write_model(dir, a, "f32.npz"));
  const auto real = write_model(dir, real_vertex_count(make_test_model().arrays), "real.npz");
  EXPECT_EQ(SmplxEigen::load(real).forward({}).joints.rows(), 55 + 21 + SmplxModel::load(real).num_landmarks());
  expect_same_forward(real);
}

TEST(SmplxEigen, SameModelInfo) {
  TempDir dir;
  const auto path = write_model(dir, make_test_model().arrays, "m.npz");
  const auto tm = SmplxModel::load(path);
  const auto info = SmplxEigen::load(path, false).model_info();
  EXPECT_EQ(info.layout, tm.layout());
  EXPECT_EQ(info.vertices, tm.num_vertices());
  EXPECT_EQ(info.faces, tm.num_faces());
  EXPECT_EQ(info.landmarks, tm.num_landmarks());
  EXPECT_EQ(info.shape_components, tm.num_shape_components());
  EXPECT_EQ(info.expression_components, tm.num_expression_components());
  EXPECT_EQ(info.hand_components, tm.num_hand_components());
  EXPECT_EQ(info.hand_vertices, static_cast<int64_t>(tm.hand_vertex_ids().size()));
  EXPECT_EQ(info.face_vertices, static_cast<int64_t>(tm.face_vertex_ids().size()));
  EXPECT_GT(info.face_vertices, 0);
  EXPECT_THROW(SmplxEigen::load(path, false).forward({}), Error);  // loaded without blend shapes
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(SmplxEigen, SameErrorsAsLibTorch) {
  TempDir dir;
  const auto good = make_test_model().arrays;
  std::vector<body::SmplxArrays> bad(4, good);
  bad[0].erase("J_regressor");
  bad[1]["shapedirs"] = torch::zeros({3, 3, 400}, torch::kFloat64);
  bad[2]["weights"] = good.at("weights") * 1.1;
  bad[3]["f"] = good.at("f").to(torch::kFloat32);
  for (size_t i = 0; i < bad.size(); ++i) {
    const auto path = write_model(dir, bad[i], "bad" + std::to_string(i) + ".npz");
    const std::string msg = error_of([&] { SmplxModel::load(path); });
    EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
    EXPECT_EQ(error_of([&] { SmplxEigen::load(path); }), msg);
  }
  // Params: the one reader and check behind both.
  const auto path = write_model(dir, good, "m.npz");
  const auto tm = SmplxModel::load(path);
  body::ParamArrays arrays;
  arrays["body_pose"] = {{1, 60}, std::vector<double>(60, 0.0)};
  const std::string msg = error_of([&] { body::params_from_arrays(arrays, "p.json", tm); });
  EXPECT_NE(msg.find("'body_pose'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(1, 60)"), std::string::npos) << msg;
  EXPECT_EQ(error_of([&] { body::check_param_arrays(arrays, "p.json", 300, 100); }), msg);
}

}  // namespace
}  // namespace spa::test
