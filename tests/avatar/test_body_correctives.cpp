// The body model's pose correctives carried to points (avatar/body_correctives.h): the field
// against the body model's own forward pass (itself checked against the smplx package in
// tests/body), zero at the template pose, the normals' turn, and the anchors on hand-made
// triangles with values stated from their rules.
#include <gtest/gtest.h>

#include "spa/avatar/body_anchors.h"
#include "spa/avatar/body_correctives.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/core/error.h"
#include "spa/core/mesh.h"
#include "spa/core/torch_eigen.h"
#include "spa/synth/synthetic_model.h"

namespace spa::avatar {
namespace {

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

const body::SmplxModel& model() {
  static const body::SmplxModel m = body::SmplxModel::from_npz(synth::make_synthetic_model({}), "synthetic");
  return m;
}

body::SmplxParams bent_pose(uint64_t seed) {
  torch::manual_seed(seed);
  const auto& m = model();
  auto p = body::SmplxParams::zeros(2, m.num_betas(), m.num_expression());
  p.body_pose = torch::randn({2, 63}) * 0.4;
  p.body_pose.select(1, 3 * 3).fill_(1.6);  // left knee (joint 4) bent about 90 degrees
  p.left_hand_pose = torch::randn({2, 45}) * 0.3;
  p.expression = torch::randn({2, m.num_expression()}) * 0.5;
  p.betas = torch::randn({2, m.num_betas()});  // replaced by the mean betas
  p.transl = torch::randn({2, 3});             // removed
  return p;
}

const torch::Tensor rest_bones() { return torch::eye(4).expand({55, 4, 4}).contiguous(); }

// Relative to the rest pose (P = 0 there), the field is exactly what the correctives add to the
// posed body: forward with them minus forward without.
TEST(BodyCorrectives, FieldIsWhatTheBodyModelsCorrectivesAddToThePosedBody) {
  const auto& m = model();
  auto p = bent_pose(1);
  const auto mean_betas = torch::randn({m.num_betas()}) * 0.5;
  const auto f = corrective_field(m, p, mean_betas, rest_bones());
  auto q = p;
  q.betas = mean_betas.unsqueeze(0).expand({2, -1}).contiguous();
  q.transl.zero_();
  body::SmplxForwardOptions off;
  off.pose_correctives = false;
  const auto expected = m.forward(q).vertices - m.forward(q, off).vertices;
  ASSERT_EQ(f.offset.sizes(), expected.sizes());
  EXPECT_LT(max_abs(f.offset, expected), 2e-6);
  // The synthetic model bulges a knee bent 90 degrees by about 1 cm (10 mm x (1 - cos)): the test
  // has something to measure.
  EXPECT_GT(expected.norm(2, -1).max().item<double>(), 5e-3);

  // The turn takes the posed body's vertex normals without the correctives to those with them.
  const MatX3i faces = to_matx3i(m.faces());
  const auto with = to_tensor(per_vertex_normals(to_matx3f(m.forward(q).vertices[0]), faces)).unsqueeze(0);
  auto normals = to_tensor(per_vertex_normals(to_matx3f(m.forward(q, off).vertices[0]), faces)).unsqueeze(0);
  auto points = m.forward(q, off).vertices.narrow(0, 0, 1);
  apply_correctives({f.offset.narrow(0, 0, 1), f.turn.narrow(0, 0, 1)}, points, normals);
  EXPECT_LT(max_abs(points, m.forward(q).vertices.narrow(0, 0, 1)), 2e-6);
  const auto valid = with.norm(2, -1) > 0.5;  // vertices with a normal (not isolated)
  const auto cos = (normals * with).sum(-1).masked_select(valid);
  EXPECT_GT(cos.min().item<double>(), 0.99999);
  const auto before = (to_tensor(per_vertex_normals(to_matx3f(m.forward(q, off).vertices[0]), faces)).unsqueeze(0) * with)
                          .sum(-1)
                          .masked_select(valid);
  EXPECT_LT(before.min().item<double>(), 0.999);  // some vertex normals turn by over 2.5 degrees
}

// At the template pose the avatar's canonical points already hold that pose's correctives: the
// field relative to it is zero there, and the same relative to the rest pose is not.
TEST(BodyCorrectives, FieldVanishesAtTheTemplatePose) {
  const auto& m = model();
  auto p = bent_pose(2).index(0);
  const auto mean_betas = torch::zeros({m.num_betas()});
  const auto A_template = subject_bone_transforms(m, p, mean_betas)[0];
  const auto f = corrective_field(m, p, mean_betas, A_template);
  EXPECT_LT(f.offset.abs().max().item<double>(), 1e-6);
  EXPECT_LT(f.turn.abs().max().item<double>(), 1e-6);
  EXPECT_GT(corrective_field(m, p, mean_betas, rest_bones()).offset.abs().max().item<double>(), 1e-3);
  EXPECT_THROW(corrective_field(m, p, mean_betas, torch::eye(4)), Error);
  EXPECT_THROW(rest_correctives(m, torch::eye(4).expand({1, 24, 4, 4})), Error);
}

// Two triangles: (0,0,0) (1,0,0) (0,1,0) and (1,0,0) (1,1,0) (0,1,0), in the z = 0 plane.
struct Square {
  MatX3f v{4, 3};
  MatX3i f{2, 3};
  Square() {
    v << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
    f << 0, 1, 2, 1, 3, 2;
  }
};

TEST(BodyAnchors, FadeWithDistanceAndComposeThroughAMesh) {
  const Square s;
  MatX3f pts(4, 3);
  pts << 0.25f, 0.25f, 0.01f,  // above face 0 at 1 cm: full weight (near = 2 cm)
      0.25f, 0.25f, 0.03f,     // 3 cm: halfway between near and far (4 cm)
      0.25f, 0.25f, 0.05f,     // beyond far: no weight
      0.75f, 0.75f, -0.01f;    // above face 1, below the plane
  const auto a = anchors_by_distance(pts, s.v, s.f, 0.02f, 0.04f);
  ASSERT_EQ(a.vertices.sizes(), (torch::IntArrayRef{4, 3}));
  // Barycentrics of (0.25, 0.25) in face 0: 1 - 0.25 - 0.25 on vertex 0, 0.25 on 1 and on 2.
  EXPECT_LT(max_abs(a.weights[0], torch::tensor({0.5f, 0.25f, 0.25f})), 1e-6);
  EXPECT_LT(max_abs(a.weights[1], torch::tensor({0.25f, 0.125f, 0.125f})), 1e-6);
  EXPECT_EQ(a.weights[2].abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(a.vertices[3][1].item<int64_t>(), 3);  // face 1: (1,0,0) (1,1,0) (0,1,0)
  EXPECT_NEAR(a.weights[3][1].item<float>(), 0.5f, 1e-6);

  // A field [1,V,1] = vertex id: gathered, it is the interpolated id.
  const auto field = torch::arange(4, torch::kFloat32).view({1, 4, 1});
  EXPECT_NEAR(a.gather(field)[0][0][0].item<float>(), 0.25f * 1 + 0.25f * 2, 1e-6);
  EXPECT_NEAR(a.gather(field)[0][3][0].item<float>(), 0.25f * 1 + 0.5f * 3 + 0.25f * 2, 1e-6);

  // Samples on a second mesh whose vertices are the four points: the sample at the middle of its
  // edge 0-3 takes half of each corner's anchors.
  MatX3i faces2(1, 3);
  faces2 << 0, 3, 1;
  VecXi ids(1);
  ids << 0;
  MatX3f bary(1, 3);
  bary << 0.5f, 0.5f, 0.0f;
  const auto c = anchors_of_samples(a, faces2, ids, bary);
  ASSERT_EQ(c.vertices.sizes(), (torch::IntArrayRef{1, 9}));
  EXPECT_NEAR(c.gather(field)[0][0][0].item<float>(), 0.5f * 0.75f + 0.5f * 2.25f, 1e-6);
  ids << 2;
  EXPECT_THROW(anchors_of_samples(a, faces2, ids, bary), Error);
  EXPECT_THROW(anchors_by_distance(pts, s.v, s.f, 0.04f, 0.02f), Error);

  // Points on faces keep their barycentrics; face -1 (a garment point) has no weight.
  VecXi on(2);
  on << 1, -1;
  MatX3f ob(2, 3);
  ob << 0.2f, 0.3f, 0.5f, 1, 0, 0;
  const auto o = anchors_on_faces(s.f, on, ob);
  EXPECT_LT(max_abs(o.weights[0], torch::tensor({0.2f, 0.3f, 0.5f})), 1e-6);
  EXPECT_EQ(o.vertices[0][2].item<int64_t>(), 2);
  EXPECT_EQ(o.weights[1].abs().sum().item<float>(), 0.0f);
  on << 2, -1;
  EXPECT_THROW(anchors_on_faces(s.f, on, ob), Error);
}

}  // namespace
}  // namespace spa::avatar
