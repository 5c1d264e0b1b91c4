// The SMPL-X forward pass: docs/METHOD.md section 12 invariants, batching, PCA hands, gradients, parts.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

#include "body_test_model.h"
#include "spa/body/kinematic_tree.h"
#include "spa/body/parts.h"
#include "spa/body/rotation.h"
#include "spa/body/smplx_model.h"
#include "spa/core/error.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxForwardOptions;
using body::SmplxModel;
using body::SmplxParams;

Eigen::MatrixXd to_eigen(const torch::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t rows = c.dim() == 1 ? c.size(0) : c.size(0), cols = c.numel() / std::max<int64_t>(rows, 1);
  Eigen::MatrixXd m(rows, cols);
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t k = 0; k < cols; ++k) m(r, k) = c.data_ptr<double>()[r * cols + k];
  return m;
}

const SmplxModel& model() {
  static const SmplxModel m = SmplxModel::from_arrays(make_test_model().arrays, "test-model");
  return m;
}

TEST(SmplxForward, LoadsTestModel) {
  const auto& m = model();
  EXPECT_EQ(m.num_joints(), 55);
  EXPECT_EQ(m.layout(), "v1.1");
  EXPECT_EQ(m.num_shape_components(), 300);
  EXPECT_EQ(m.num_expression_components(), 100);
  EXPECT_EQ(m.num_betas(), 10);
  EXPECT_EQ(m.num_expression(), 10);
  EXPECT_EQ(m.num_landmarks(), 5);
  EXPECT_EQ(m.num_extra_vertex_joints(), 0);  // not the real 10475-vertex topology
  EXPECT_EQ(m.parents()[0], -1);
  EXPECT_EQ(m.parents()[54], 53);
  EXPECT_EQ(m.parents()[22], 15);
}

TEST(SmplxForward, V10LayoutAndUint32Root) {
  TestModelOptions o;
  o.components = 20;
  o.uint32_root = true;
  auto m = SmplxModel::from_arrays(make_test_model(o).arrays, "v10");
  EXPECT_EQ(m.layout(), "v1.0");
  EXPECT_EQ(m.num_shape_components(), 10);
  EXPECT_EQ(m.num_expression_components(), 10);
  EXPECT_EQ(m.parents()[0], -1);
  auto out = m.forward(random_params(2, 10, 10, 0.3, 3));
  EXPECT_EQ(out.vertices.size(1), m.num_vertices());
  EXPECT_THROW(m.forward(random_params(1, 11, 10, 0.3, 3)), Error);  // v1.0 has only 10 betas
}

TEST(SmplxForward, ZeroPoseAndShapeGiveTemplate) {
  const auto& m = model();
  SmplxForwardOptions opt;
  opt.flat_hand_mean = true;  // zero absolute hand pose
  auto out = m.forward(SmplxParams::zeros(2, 10, 10), opt);
  for (int b = 0; b < 2; ++b) EXPECT_TRUE(all_close(to_eigen(out.vertices[b]), to_eigen(m.v_template()), 0, 1e-6));
  // Rest joints are the regressed template joints and A is the identity.
  EXPECT_TRUE(all_close(to_eigen(out.rest_joints[0]), to_eigen(torch::matmul(m.J_regressor(), m.v_template())), 0, 1e-5));
  EXPECT_TRUE(all_close(to_eigen(out.A[1].reshape({55, 16})), to_eigen(torch::eye(4).reshape({1, 16}).expand({55, 16})), 0, 1e-6));
  // Without flat_hand_mean, a zero relative hand pose is the mean hand: fingers move.
  auto mean_hand = m.forward(SmplxParams::zeros(1, 10, 10));
  EXPECT_GT((mean_hand.vertices[0] - m.v_template()).abs().max().item<float>(), 1e-3);
}

TEST(SmplxForward, GlobalRotationKeepsPelvisFixed) {
  const auto& m = model();
  auto p = SmplxParams::zeros(3, 10, 10);
  p.betas = torch::randn({3, 10});
  p.global_orient = torch::tensor({{0.0f, 1.2f, 0.0f}, {0.7f, -0.3f, 0.4f}, {-2.5f, 0.1f, 0.9f}});
  auto out = m.forward(p);
  EXPECT_TRUE(all_close(to_eigen(out.joints.select(1, 0)), to_eigen(out.rest_joints.select(1, 0)), 0, 1e-5));
  // ... but the rest of the body moves.
  EXPECT_GT((out.joints.select(1, 15) - out.rest_joints.select(1, 15)).abs().max().item<float>(), 0.05);
}

TEST(SmplxForward, MirroredPoseGivesMirroredMesh) {
  TestModel tm = make_test_model();
  auto m = SmplxModel::from_arrays(tm.arrays, "mirror");
  auto p = random_params(2, 10, 10, 0.4, 7);
  auto a = m.forward(p);
  auto b = m.forward(mirror_params(p));
  auto mirror = torch::tensor(tm.mirror, torch::kLong);
  auto expected = a.vertices.index_select(1, mirror) * torch::tensor({-1.0f, 1.0f, 1.0f});
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(all_close(to_eigen(b.vertices[i]), to_eigen(expected[i]), 0, 1e-5));
  // A broken mirror (no y/z flip) must not match: the check can fail.
  auto bad = p;
  bad.body_pose = p.body_pose.flip({1});
  EXPECT_GT((m.forward(bad).vertices - expected).abs().max().item<float>(), 1e-2);
}

TEST(SmplxForward, ExpressionMovesOnlyFaceVertices) {
  TestModel tm = make_test_model();
  auto m = SmplxModel::from_arrays(tm.arrays, "expr");
  auto p = random_params(2, 10, 10, 0.3, 11);
  auto q = p;
  q.expression = torch::randn({2, 10}) * 2;
  auto moved = ((m.forward(p).vertices - m.forward(q).vertices).norm(2, -1) > 1e-6).any(0);  // [V]
  const auto face = m.face_vertex_ids();
  const std::set<int> face_set(face.begin(), face.end());
  int64_t count = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v)
    if (moved[v].item<bool>()) {
      ++count;
      EXPECT_TRUE(face_set.count(static_cast<int>(v))) << "vertex " << v << " moved under expression, not a face vertex";
    }
  EXPECT_GT(count, 10);
  EXPECT_LT(face.size(), static_cast<size_t>(m.num_vertices() / 4));
}

TEST(SmplxForward, WeightsRowsSumToOneAndParts) {
  TestModel tm = make_test_model();
  auto m = SmplxModel::from_arrays(tm.arrays, "parts");
  EXPECT_LT((m.lbs_weights().sum(1) - 1).abs().max().item<float>(), 1e-6);
  ASSERT_EQ(m.vertex_parts().size(), static_cast<size_t>(m.num_vertices()));
  for (int64_t v = 0; v < m.num_vertices(); ++v)
    ASSERT_EQ(m.vertex_parts()[v], body::part_of_joint(tm.owner[v])) << "vertex " << v;
  for (int v : m.hand_vertex_ids()) EXPECT_TRUE(tm.owner[v] == 20 || tm.owner[v] == 21 || tm.owner[v] >= 25);
  const auto eyes = m.eyeball_face_ids();
  EXPECT_FALSE(eyes.empty());
  auto f = m.faces();
  for (int i : eyes)
    for (int c = 0; c < 3; ++c) {
      const int o = tm.owner[f[i][c].item<int64_t>()];
      EXPECT_TRUE(o == 23 || o == 24);
    }
  auto mesh = m.template_mesh();
  EXPECT_EQ(mesh.num_vertices(), m.num_vertices());
  EXPECT_EQ(mesh.num_faces(), m.num_faces());
  EXPECT_TRUE(mesh.has_labels());
}

TEST(SmplxForward, BatchEqualsSingles) {
  const auto& m = model();
  auto p = random_params(4, 10, 10, 0.5, 5);
  auto all = m.forward(p);
  for (int b = 0; b < 4; ++b) {
    auto one = m.forward(p.index(b));
    EXPECT_TRUE(all_close(to_eigen(one.vertices[0]), to_eigen(all.vertices[b]), 0, 1e-5));
    EXPECT_TRUE(all_close(to_eigen(one.joints[0]), to_eigen(all.joints[b]), 0, 1e-5));
  }
  auto cat = SmplxParams::cat({p.index(2), p.index(0)});
  EXPECT_EQ(cat.batch(), 2);
  EXPECT_TRUE(all_close(to_eigen(m.forward(cat).vertices[1]), to_eigen(all.vertices[0]), 0, 1e-5));
  EXPECT_EQ(all.joints.size(1), 55 + m.num_landmarks());
}

TEST(SmplxForward, PcaHandsMatchFullPose) {
  const auto& m = model();
  auto p = random_params(2, 10, 10, 0.3, 9, 12);  // 12 PCA coefficients per hand
  SmplxForwardOptions pca;
  pca.num_pca_comps = 12;
  auto a = m.forward(p, pca);
  auto full = p;
  full.left_hand_pose = torch::matmul(p.left_hand_pose, m.hands_components_l().narrow(0, 0, 12));
  full.right_hand_pose = torch::matmul(p.right_hand_pose, m.hands_components_r().narrow(0, 0, 12));
  auto b = m.forward(full);
  EXPECT_TRUE(all_close(to_eigen(a.vertices[1]), to_eigen(b.vertices[1]), 0, 1e-5));
  EXPECT_THROW(m.forward(p), Error);  // 12-wide hands without PCA
}

TEST(SmplxForward, TransformsMapRestJointsToPosedJoints) {
  const auto& m = model();
  auto p = random_params(2, 10, 10, 0.6, 13);
  auto out = m.forward(p);
  auto Jh = torch::cat({out.rest_joints, torch::ones({2, 55, 1})}, -1).unsqueeze(-1);
  auto posed = torch::matmul(out.A, Jh).squeeze(-1).narrow(-1, 0, 3) + p.transl.unsqueeze(1);
  EXPECT_TRUE(all_close(to_eigen(posed[1]), to_eigen(out.joints[1].narrow(0, 0, 55)), 0, 1e-5));
  // Without correctives, LBS with A reproduces the vertices from v_shaped.
  SmplxForwardOptions nc;
  nc.pose_correctives = false;
  auto o2 = m.forward(p, nc);
  auto T = torch::einsum("vj,bjkl->bvkl", {m.lbs_weights(), o2.A});
  auto vh = torch::cat({o2.v_shaped, torch::ones({2, m.num_vertices(), 1})}, -1).unsqueeze(-1);
  auto v = torch::matmul(T, vh).squeeze(-1).narrow(-1, 0, 3) + p.transl.unsqueeze(1);
  EXPECT_TRUE(all_close(to_eigen(v[0]), to_eigen(o2.vertices[0]), 0, 1e-5));
  EXPECT_GT((o2.vertices - out.vertices).abs().max().item<float>(), 1e-4);  // correctives matter
}

TEST(SmplxForward, GradientsReachEveryInput) {
  const auto& m = model();
  auto p = random_params(2, 10, 10, 0.3, 17);
  p.requires_grad_();
  auto out = m.forward(p);
  torch::manual_seed(0);
  auto loss = (out.vertices * torch::randn_like(out.vertices)).sum() + (out.joints * torch::randn_like(out.joints)).sum();
  loss.backward();
  for (const auto& [name, t] : p.fields()) {
    ASSERT_TRUE(t->grad().defined()) << name;
    EXPECT_TRUE(torch::isfinite(t->grad()).all().item<bool>()) << name;
    EXPECT_GT(t->grad().abs().min().item<float>(), 0.0f) << name << " has a zero gradient entry";
  }
}

TEST(SmplxForward, GradientsAtZeroPoseAreFinite) {
  const auto& m = model();
  auto p = SmplxParams::zeros(1, 10, 10);
  p.requires_grad_();
  auto out = m.forward(p);
  out.vertices.pow(2).sum().backward();
  for (const auto& [name, t] : p.fields()) EXPECT_TRUE(torch::isfinite(t->grad()).all().item<bool>()) << name;
}

TEST(SmplxForward, ParamErrorsNameTheField) {
  const auto& m = model();
  auto p = SmplxParams::zeros(2, 10, 10);
  p.body_pose = torch::zeros({2, 60});
  try {
    m.forward(p);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("body_pose"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("63"), std::string::npos) << e.what();
  }
  p = SmplxParams::zeros(2, 10, 10);
  p.transl = torch::zeros({3, 3});
  EXPECT_THROW(m.forward(p), Error);
  p = SmplxParams::zeros(2, 10, 10);
  p.jaw_pose = p.jaw_pose.to(torch::kFloat64);
  EXPECT_THROW(m.forward(p), Error);
}

TEST(Rotation, RoundTripAndOrthonormal) {
  torch::manual_seed(3);
  auto aa = torch::randn({200, 3}, torch::kFloat64);
  aa = aa / aa.norm(2, -1, true) * torch::rand({200, 1}, torch::kFloat64) * 3.1;
  aa[0] = torch::zeros({3}, torch::kFloat64);
  aa[1] = torch::tensor({3.14159, 0.0, 0.0}, torch::kFloat64);
  aa[2] = torch::tensor({0.0, -1e-7, 2e-7}, torch::kFloat64);
  auto R = body::axis_angle_to_matrix(aa);
  auto I = torch::matmul(R, R.transpose(-1, -2)) - torch::eye(3, torch::kFloat64);
  // The 1e-8 offset of SMPL-X's Rodrigues (docs/METHOD.md section 12, step 5) leaves axes unit only to ~1e-8.
  EXPECT_LT(I.abs().max().item<double>(), 1e-7);
  EXPECT_GT(torch::det(R).min().item<double>(), 0.999999);
  auto back = body::matrix_to_axis_angle(R);
  auto R2 = body::axis_angle_to_matrix(back);
  EXPECT_LT((R2 - R).abs().max().item<double>(), 1e-7);
  EXPECT_LT((back.narrow(0, 3, 197) - aa.narrow(0, 3, 197)).abs().max().item<double>(), 1e-7);
  // Known value: 90 degrees about z maps x to y.
  auto Rz = body::axis_angle_to_matrix(torch::tensor({0.0, 0.0, M_PI / 2}, torch::kFloat64));
  EXPECT_NEAR(Rz[1][0].item<double>(), 1.0, 1e-7);
}

TEST(KinematicTree, LevelsAndErrors) {
  std::vector<int64_t> table(110);
  const int parents[55] = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                           17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                           37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
  for (int j = 0; j < 55; ++j) table[j] = parents[j], table[55 + j] = j;
  auto p = body::parents_from_kintree(table, 55, "t");
  EXPECT_EQ(p[40], 21);
  auto levels = body::joint_levels(p);
  size_t total = 0;
  for (const auto& l : levels) total += l.size();
  EXPECT_EQ(total, 55u);
  EXPECT_LT(levels.size(), 20u);
  auto bad = table;
  bad[5] = 7;  // parent after child
  EXPECT_THROW(body::parents_from_kintree(bad, 55, "t"), Error);
  bad = table;
  bad[3] = -1;  // second root
  EXPECT_THROW(body::parents_from_kintree(bad, 55, "t"), Error);
}

TEST(Parts, NamesAndParsing) {
  EXPECT_STREQ(body::part_name(4), "left_hand");
  EXPECT_EQ(body::part_of_joint(22), 0);
  EXPECT_EQ(body::part_of_joint(13), 1);
  EXPECT_EQ(body::part_of_joint(54), 5);
  EXPECT_EQ(body::parse_part_names("head, right_leg"), (std::vector<int>{0, 7}));
  try {
    body::parse_part_names("head,tail");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("left_arm"), std::string::npos);
  }
  for (int j = 0; j < 55; ++j) EXPECT_EQ(body::mirror_joint(body::mirror_joint(j)), j);
}

}  // namespace
}  // namespace spa::test
