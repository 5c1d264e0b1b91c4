// Tests of the avatar area: skinning against the body model's own LBS, the avatar file format
// (round trip, unknown versions, corrupt arrays, mismatched body models), posing, and the
// semantic samples.
#include <gtest/gtest.h>

#include "spa/avatar/avatar.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/avatar/semantic_samples.h"
#include "spa/avatar/skinning.h"
#include "spa/body/parts.h"
#include "spa/synth/synthetic_model.h"
#include "spa/core/error.h"
#include "spa/io/npz.h"
#include "test_util.h"

namespace spa::avatar {
namespace {

using spa::test::TempDir;

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

const body::SmplxModel& model() {
  static const body::SmplxModel m = body::SmplxModel::from_npz(synth::make_synthetic_model({}), "synthetic");
  return m;
}

body::SmplxParams random_pose(int64_t B, uint64_t seed, double scale = 0.4) {
  torch::manual_seed(seed);
  auto p = body::SmplxParams::zeros(B, model().num_betas(), model().num_expression());
  p.global_orient = torch::randn({B, 3}) * scale;
  p.body_pose = torch::randn({B, 63}) * scale;
  p.jaw_pose = torch::randn({B, 3}) * 0.1;
  p.left_hand_pose = torch::randn({B, 45}) * scale;
  p.right_hand_pose = torch::randn({B, 45}) * scale;
  p.expression = torch::randn({B, model().num_expression()}) * 0.5;
  p.betas = torch::randn({B, model().num_betas()}) * 0.5;
  p.transl = torch::randn({B, 3});
  return p;
}

// With the body model's own weights, skinning the rest-shape vertices from the zero pose must
// reproduce the model's forward pass (without pose correctives, which the avatar does not use).
TEST(Skinning, MatchesBodyModelForward) {
  const auto& m = model();
  auto p = random_pose(2, 3);
  auto rest = body::SmplxParams::zeros(1, m.num_betas(), m.num_expression());
  rest.betas = p.betas.slice(0, 0, 1);
  rest.expression = p.expression.slice(0, 0, 1);
  rest.jaw_pose = torch::zeros({1, 3});
  body::SmplxForwardOptions fo;
  fo.pose_correctives = false;
  fo.flat_hand_mean = true;
  auto pr = body::SmplxParams::cat({p.index(0), p.index(0)});  // same shape for both: one template
  auto out = m.forward(pr, fo);
  auto rest_out = m.forward(rest, fo);
  auto bones = relative_bone_transforms(out.A, rest_out.A[0]);
  auto s = skin_points(rest_out.vertices[0], torch::Tensor(), m.lbs_weights().to(torch::kFloat32), bones);
  auto expect = out.vertices - pr.transl.unsqueeze(1);
  EXPECT_LT(max_abs(s.points, expect), 1e-4);
}

Avatar make_avatar(int64_t N, uint64_t seed) {
  torch::manual_seed(seed);
  const auto& m = model();
  Avatar a;
  a.delta_net_options.width = 32;
  a.delta_net_options.depth = 4;
  a.delta_net_options.cond_in_dim = static_cast<int>(63 + m.num_expression());
  a.lbs_net_options.width = 16;
  a.lbs_net_options.depth = 3;
  a.color_options.width = 16;
  a.lbs_parents = m.parents();
  a.delta_net = nn::DeltaNet(a.delta_net_options);
  a.lbs_net = nn::LbsNet(a.lbs_net_options, a.lbs_parents);
  a.color_decoder = nn::ColorDecoder(a.color_options);
  SemanticSampleOptions so;
  so.n = N;
  auto s = semantic_samples(m, m.v_template().to(torch::kFloat32), so);
  a.points = s.positions;
  a.normals = torch::nn::functional::normalize(torch::randn({N, 3}), torch::nn::functional::NormalizeFuncOptions().dim(1));
  a.labels = s.labels;
  a.face_ids = s.face_ids;
  a.barycentrics = s.barycentrics;
  a.features = torch::randn({N, a.color_options.feature_dim});
  a.A_template = torch::eye(4).expand({55, 4, 4}).contiguous();
  a.mean_betas = torch::zeros({m.num_betas()});
  a.template_expression = torch::zeros({m.num_expression()});
  a.template_body_pose = torch::zeros({63});
  a.body = BodyFingerprint::of(m);
  a.config = Json{{"preset", "test"}};
  a.provenance = Provenance::current();
  a.provenance.seed = seed;
  return a;
}

TEST(AvatarFile, RoundTrips) {
  TempDir dir("avatar_rt");
  auto a = make_avatar(300, 1);
  a.save(dir / "av");
  auto b = Avatar::load(dir / "av");
  EXPECT_EQ(b.num_points(), 300);
  EXPECT_EQ(max_abs(a.points, b.points), 0);
  EXPECT_EQ(max_abs(a.features, b.features), 0);
  EXPECT_TRUE(torch::equal(a.labels, b.labels));
  EXPECT_TRUE(torch::equal(a.face_ids, b.face_ids));
  EXPECT_EQ(b.config.at("preset"), "test");
  EXPECT_EQ(b.provenance.git_commit, a.provenance.git_commit);
  EXPECT_FALSE(b.provenance.git_commit.empty());
  // The networks come back with the same weights: posing gives the same points and colours.
  auto p = random_pose(2, 5);
  auto pa = pose_avatar(a, model(), p), pb = pose_avatar(b, model(), p);
  EXPECT_LT(max_abs(pa.points, pb.points), 1e-6);
  EXPECT_LT(max_abs(pa.normals, pb.normals), 1e-6);
  EXPECT_LT(max_abs(pa.colors, pb.colors), 1e-6);
  EXPECT_EQ(pa.points.sizes(), (std::vector<int64_t>{2, 300, 3}));
  // numpy reads the arrays.
  SPA_REQUIRE_NUMPY();
  std::string out;
  ASSERT_EQ(spa::test::run_python("import numpy as np,sys; z=np.load(sys.argv[1]); print(z['points'].shape, z['labels'].dtype)",
                                  {(dir / "av" / "avatar.npz").string()}, &out),
            0);
  EXPECT_NE(out.find("(300, 3) int64"), std::string::npos) << out;
}

TEST(AvatarFile, UnknownVersionIsAClearError) {
  TempDir dir("avatar_ver");
  make_avatar(64, 2).save(dir / "av");
  auto j = read_json_file(dir / "av" / "avatar.json");
  j["version"] = 99;
  write_json_file(dir / "av" / "avatar.json", j);
  try {
    Avatar::load(dir / "av");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("version 99"), std::string::npos) << e.what();
  }
}

TEST(AvatarFile, CorruptOrMissingArraysAreDetected) {
  TempDir dir("avatar_bad");
  make_avatar(64, 3).save(dir / "av");
  auto bytes = read_file_bytes(dir / "av" / "avatar.npz");
  bytes[bytes.size() / 2] ^= 0xff;
  write_bytes_atomic(dir / "av" / "avatar.npz", bytes.data(), bytes.size());
  EXPECT_THROW(Avatar::load(dir / "av"), Error);
  EXPECT_THROW(Avatar::load(dir / "nothing"), Error);
}

TEST(AvatarFile, MismatchedBodyModelIsRejected) {
  auto a = make_avatar(64, 4);
  a.body.v_template_hash = "0000000000000000";
  try {
    pose_avatar(a, model(), random_pose(1, 1));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("v_template hash"), std::string::npos) << e.what();
  }
}

TEST(PoseAvatar, ZeroNetworksAtTemplatePoseGiveTheTemplate) {
  // With DeltaNet's offsets at zero and the target pose equal to the template pose, posing is the
  // identity (plus translation).
  auto a = make_avatar(200, 6);
  {
    torch::NoGradGuard ng;
    // Zero the gains and biases, not the weight-norm directions v (0 / ||0|| is NaN).
    for (auto& kv : a.delta_net->named_parameters())
      if (kv.key().find("weight_v") == std::string::npos) kv.value().zero_();
  }
  auto p = body::SmplxParams::zeros(1, model().num_betas(), model().num_expression());
  p.transl = torch::tensor({{0.5f, 1.0f, -2.0f}});
  a.A_template = subject_bone_transforms(model(), p, a.mean_betas)[0];
  auto posed = pose_avatar(a, model(), p);
  EXPECT_LT(max_abs(posed.points[0] - p.transl, a.points), 1e-5);
}

TEST(SemanticSamples, DeterministicLabelledAndOnTheSurface) {
  const auto& m = model();
  SemanticSampleOptions o;
  o.n = 4000;
  auto a = semantic_samples(m, m.v_template().to(torch::kFloat32), o);
  auto b = semantic_samples(m, m.v_template().to(torch::kFloat32) * 2, o);
  EXPECT_TRUE(torch::equal(a.face_ids, b.face_ids));  // independent of where the body is
  EXPECT_LT(max_abs(a.positions * 2, b.positions), 1e-5);
  const auto parts = face_parts(m);
  const auto eyes = m.eyeball_face_ids();
  std::set<int64_t> eye_set(eyes.begin(), eyes.end());
  std::set<int64_t> seen_parts;
  for (int64_t i = 0; i < o.n; ++i) {
    const int64_t f = a.face_ids[i].item<int64_t>();
    ASSERT_EQ(eye_set.count(f), 0u) << "sample " << i << " on eyeball face " << f;
    ASSERT_EQ(a.labels[i].item<int64_t>(), parts[f]);
    seen_parts.insert(parts[f]);
  }
  EXPECT_EQ(seen_parts.size(), 8u);
  EXPECT_LT((a.barycentrics.sum(1) - 1).abs().max().item<double>(), 1e-5);
  EXPECT_GE(a.barycentrics.min().item<double>(), 0.0);
}

}  // namespace
}  // namespace spa::avatar
