// Tests of the avatar area: skinning against the body model's own LBS, the avatar file format
// (round trip, unknown versions, corrupt arrays, mismatched body models), posing, and the
// semantic samples.
#include <gtest/gtest.h>

#include "spa/avatar/avatar.h"
#include "spa/avatar/body_correctives.h"
#include "spa/avatar/body_skinning.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/avatar/semantic_samples.h"
#include "spa/avatar/skinning.h"
#include "spa/body/parts.h"
#include "spa/synth/synthetic_model.h"
#include "spa/core/error.h"
#include "spa/core/mesh.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/closest_point.h"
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

// hand_skinning "body" (issue #16): with DeltaNet at zero, the avatar's hand points posed to any
// pose lie on the posed body model (up to LBS's second-order term inside a face, well under
// 0.1 mm); LBSNet's random weights put them centimetres off; the other points are unchanged.
TEST(PoseAvatar, BodyHandSkinningPutsHandPointsOnThePosedBody) {
  auto a = make_avatar(3000, 8);
  {
    torch::NoGradGuard ng;
    for (auto& kv : a.delta_net->named_parameters())
      if (kv.key().find("weight_v") == std::string::npos) kv.value().zero_();
  }
  auto p = random_pose(1, 9);
  p.betas.zero_();  // the avatar's mean shape
  auto rest = body::SmplxParams::zeros(1, model().num_betas(), model().num_expression());
  a.A_template = subject_bone_transforms(model(), rest, a.mean_betas)[0];
  {
    // The template points where training puts them: on the body in the template pose (which
    // curls the fingers by the hand mean).
    body::SmplxForwardOptions no_correctives;
    no_correctives.pose_correctives = false;
    const auto tv = model().forward(rest, no_correctives).vertices[0];
    const auto corners = model().faces().index_select(0, a.face_ids);  // [N,3]
    a.points = (tv.index_select(0, corners.reshape({-1})).reshape({-1, 3, 3}) * a.barycentrics.unsqueeze(-1)).sum(1);
  }
  const auto lbsnet = pose_avatar(a, model(), p);
  a.config["hand_skinning"] = "body";
  ASSERT_TRUE(a.body_hand_skinning());
  const auto body = pose_avatar(a, model(), p);

  body::SmplxForwardOptions fo;
  fo.pose_correctives = false;  // the avatar's skinning has none
  const auto posed_body = model().forward(p, fo);
  const geometry::ClosestPointQuery surface(to_matx3f(posed_body.vertices[0]), to_matx3i(model().faces()));
  const auto fixed = hand_skinning_of_points(model(), a.face_ids, a.barycentrics);
  int64_t hands = 0;
  double worst_body = 0, sum_body = 0, mean_lbsnet = 0;
  for (int64_t i = 0; i < a.num_points(); ++i) {
    const Eigen::Vector3f q(body.points[0][i][0].item<float>(), body.points[0][i][1].item<float>(),
                            body.points[0][i][2].item<float>());
    if (fixed.mask[i].item<float>() > 0) {
      ++hands;
      const double dq = surface.query(q).distance;
      worst_body = std::max(worst_body, dq);
      sum_body += dq;
      const Eigen::Vector3f r(lbsnet.points[0][i][0].item<float>(), lbsnet.points[0][i][1].item<float>(),
                              lbsnet.points[0][i][2].item<float>());
      mean_lbsnet += surface.query(r).distance;
    } else {
      EXPECT_LT(max_abs(body.points[0][i], lbsnet.points[0][i]), 1e-6) << "point " << i << " is not on a hand";
    }
  }
  ASSERT_GT(hands, 100);  // the synthetic model's hands are about a quarter of its vertices
  // Skinning a point inside a face with the face's interpolated weights differs from
  // interpolating the skinned corners by a second-order term: about 1 mm at a knuckle bent by
  // this random pose, 0.06 mm on average (measured).
  EXPECT_LT(worst_body, 2e-3);
  EXPECT_LT(sum_body / hands, 1e-4);
  EXPECT_GT(mean_lbsnet / hands, 1e-2);
}

// body_correctives (avatar/body_correctives.h): an avatar trained with them has every body point
// moved, after skinning, by the body's corrective at its face (forward with them minus without,
// relative to the rest template here), garment points far from the body not at all; at the
// template pose nothing moves. Older avatars (no key) pose as before.
TEST(PoseAvatar, BodyCorrectivesMovePointsByTheBodysCorrectiveAtTheirFace) {
  auto a = make_avatar(2000, 12);
  // Two garment points: one 1 cm off the body (full weight), one 10 cm off (none).
  const int64_t N = a.num_points();
  a.face_ids[N - 1] = -1;
  a.face_ids[N - 2] = -1;
  const auto tv = model().forward(body::SmplxParams::zeros(1, model().num_betas(), model().num_expression())).vertices[0];
  // The front of the left knee: where the knee's bulge sits (between the thigh's and the shin's
  // weights), facing forward (+z), away from the other leg.
  const auto vn = to_tensor(per_vertex_normals(to_matx3f(tv), to_matx3i(model().faces())));
  const auto W = model().lbs_weights();
  const int64_t knee_vertex = (W.select(1, 4) * W.select(1, 1) * (vn.select(1, 2) > 0.7)).argmax().item<int64_t>();
  const auto knee_normal = vn[knee_vertex];
  a.points[N - 2] = tv[knee_vertex] + 0.01 * knee_normal;
  a.points[N - 1] = tv[knee_vertex] + 0.10 * knee_normal;
  auto p = random_pose(1, 13);
  p.betas.zero_();
  p.body_pose.select(1, 9).fill_(1.6);  // the left knee bent about 90 degrees
  const auto plain = pose_avatar(a, model(), p);
  a.config["body_correctives"] = true;
  ASSERT_TRUE(uses_body_correctives(a));
  const auto with = pose_avatar(a, model(), p);

  auto q = p;
  q.transl.zero_();
  body::SmplxForwardOptions off;
  off.pose_correctives = false;
  const auto field = model().forward(q).vertices[0] - model().forward(q, off).vertices[0];  // [V,3]
  const auto corners = model().faces().index_select(0, a.face_ids.slice(0, 0, N - 2));
  const auto expected = (field.index_select(0, corners.reshape({-1})).reshape({-1, 3, 3}) *
                         a.barycentrics.slice(0, 0, N - 2).unsqueeze(-1)).sum(1);
  const auto moved = (with.points - plain.points)[0];
  EXPECT_LT(max_abs(moved.slice(0, 0, N - 2), expected), 1e-5);
  EXPECT_GT(expected.norm(2, -1).max().item<double>(), 3e-3);  // the bent knee's bulge is in the test
  EXPECT_LT((moved[N - 2] - field[knee_vertex]).norm().item<double>(), 0.2 * field[knee_vertex].norm().item<double>());
  EXPECT_GT(field[knee_vertex].norm().item<double>(), 1e-3);
  EXPECT_EQ(moved[N - 1].abs().max().item<double>(), 0.0);
  EXPECT_GT((with.normals - plain.normals).abs().max().item<double>(), 1e-3);  // normals turn with the bulge

  auto rest = body::SmplxParams::zeros(1, model().num_betas(), model().num_expression());
  EXPECT_LT(max_abs(pose_avatar(a, model(), rest).points, [&] {
              a.config.erase("body_correctives");
              return pose_avatar(a, model(), rest).points;
            }()),
            1e-6);
}

TEST(BodySkinning, InterpolatesOnlyOnSelectedFacesAndClosestWeightsAreExactAtVertices) {
  MatX3i faces(2, 3);
  faces << 0, 1, 2, 1, 3, 2;
  const auto W = torch::tensor({{1.f, 0.f}, {0.f, 1.f}, {0.5f, 0.5f}, {0.f, 1.f}});
  VecXi ids(3);
  ids << 0, 1, -1;
  MatX3f bary(3, 3);
  bary << 0.5f, 0.5f, 0.f, 0.2f, 0.3f, 0.5f, 1.f, 0.f, 0.f;
  const auto s = interpolate_skinning(W, faces, {1, 0}, ids, bary);
  EXPECT_FLOAT_EQ(s.mask[0].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(s.mask[1].item<float>(), 0.f);  // face 1 not selected
  EXPECT_FLOAT_EQ(s.mask[2].item<float>(), 0.f);  // on no face
  EXPECT_FLOAT_EQ(s.weights[0][0].item<float>(), 0.5f);
  EXPECT_FLOAT_EQ(s.weights[0][1].item<float>(), 0.5f);
  ids << 0, 2, 0;
  EXPECT_THROW(interpolate_skinning(W, faces, {1, 1}, ids, bary), Error);

  // At the body's own vertices the closest point is the vertex: its weights come back, but for
  // the 4 % of the synthetic model's vertices that share their position with another vertex (the
  // fingers' seams), which may return the other's (weights 0.01-0.1 apart).
  const MatX3f v = to_matx3f(model().v_template());
  const auto w = closest_body_weights(v, v, model());
  const auto err = (w - model().lbs_weights().to(torch::kFloat32)).abs().amax(1);
  EXPECT_LT(err.gt(1e-4).sum().item<int64_t>(), v.rows() / 20) << "of " << v.rows();
  EXPECT_LT(err.median().item<float>(), 1e-6);
  EXPECT_LT(err.max().item<float>(), 0.15);
}

// hand_skinning "auto" decides on this: the body's own hand vertices are on it (0), the same
// hands pushed 5 mm out along their normals (a glove) are 5 mm away, and no vertices give 0.
TEST(BodySkinning, MedianDistanceToBodyTellsBareHandsFromGloves) {
  const auto& m = model();
  const MatX3f v = to_matx3f(m.v_template());
  const MatX3i faces = to_matx3i(m.faces());
  const auto hand = hand_faces(m);
  std::vector<uint8_t> on(static_cast<size_t>(v.rows()), 0);
  for (int64_t f = 0; f < faces.rows(); ++f)
    if (hand[static_cast<size_t>(f)]) for (int c = 0; c < 3; ++c) on[static_cast<size_t>(faces(f, c))] = 1;
  const MatX3f normals = per_vertex_normals(v, faces);
  std::vector<int64_t> ids;
  for (int64_t i = 0; i < v.rows(); ++i)
    if (on[static_cast<size_t>(i)] && normals.row(i).norm() > 0) ids.push_back(i);
  ASSERT_GT(ids.size(), 500u);
  MatX3f bare(static_cast<int64_t>(ids.size()), 3), gloved(static_cast<int64_t>(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) {
    bare.row(static_cast<int64_t>(k)) = v.row(ids[k]);
    gloved.row(static_cast<int64_t>(k)) = v.row(ids[k]) + 0.005f * normals.row(ids[k]);
  }
  EXPECT_LT(median_distance_to_body(bare, v, faces), 1e-6);
  // Between fingers 5 mm apart a pushed-out vertex may come closer to the next finger.
  const double glove = median_distance_to_body(gloved, v, faces);
  EXPECT_GT(glove, 3.5e-3) << glove * 1e3 << " mm";
  EXPECT_LT(glove, 5.01e-3) << glove * 1e3 << " mm";
  EXPECT_EQ(median_distance_to_body(MatX3f(0, 3), v, faces), 0.0);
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
