#include <gtest/gtest.h>

#include "data_fixtures.h"
#include "spa/body/rotation.h"
#include "spa/core/error.h"
#include "spa/data/amass.h"
#include "spa/synth/pose_sequence.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"

namespace spa::data {
namespace {

using test::tiny_model;

body::SmplxParams some_params(int64_t T) {
  synth::PoseSequenceOptions o;
  o.frames = static_cast<int>(T);
  o.seed = 5;
  const auto seq = synth::make_pose_sequence(o);
  const body::SmplxModel& m = tiny_model();
  body::SmplxParams p = body::SmplxParams::zeros(T, m.num_betas(), m.num_expression());
  for (int64_t t = 0; t < T; ++t) {
    const synth::PoseFrame& f = seq[static_cast<size_t>(t)];
    p.global_orient[t].copy_(torch::tensor(std::vector<float>(f.global_orient.begin(), f.global_orient.end())));
    p.body_pose[t].copy_(torch::tensor(std::vector<float>(f.body_pose.begin(), f.body_pose.end())));
    p.left_hand_pose[t].copy_(torch::tensor(std::vector<float>(f.left_hand_pose.begin(), f.left_hand_pose.end())));
    p.transl[t].copy_(torch::tensor({0.3f, 0.9f, -0.2f + 0.1f * t}));
  }
  p.betas.fill_(0.5f);
  p.expression.select(1, 0).fill_(1.0f);
  return p;
}

TEST(Amass, WriteReadRoundTripAndZUpGeometry) {
  const body::SmplxModel& m = tiny_model();
  spa::test::TempDir dir("spa_amass");
  const body::SmplxParams p = some_params(4);
  const fs::path f = dir / "seq_stageii.npz";
  write_amass_npz(f, p, m, 60);
  const body::SmplxParams q = read_amass_sequence(f, m);
  ASSERT_EQ(q.batch(), 4);
  const auto pf = p.fields();
  const auto qf = q.fields();
  for (size_t i = 0; i < pf.size(); ++i)
    EXPECT_TRUE(torch::allclose(*pf[i].second, *qf[i].second, 1e-4, 1e-5)) << pf[i].first;
  // The raw file is Z-up with absolute hands: posing it and rotating the mesh by -90 degrees
  // about x gives our Y-up mesh (this checks the pelvis pivot in the transl conversion).
  const io::NpzMap z = io::read_npz(f);
  body::SmplxParams raw = p;
  for (auto& [name, t] : raw.fields()) *t = t->clone();
  raw.global_orient = io::npy_to_tensor(z.at("root_orient")).to(torch::kFloat);
  raw.transl = io::npy_to_tensor(z.at("trans")).to(torch::kFloat);
  const torch::Tensor hands = io::npy_to_tensor(z.at("pose_hand")).to(torch::kFloat);
  EXPECT_TRUE(torch::allclose(hands.slice(1, 0, 45), p.left_hand_pose + m.hands_mean_l().to(torch::kFloat), 1e-4, 1e-5));
  torch::NoGradGuard ng;
  const torch::Tensor vz = m.forward(raw).vertices, vy = m.forward(q).vertices;  // [T,V,3]
  const torch::Tensor Q = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, -1.0f, 0.0f}).view({3, 3});
  EXPECT_LT((torch::matmul(vz, Q.t()) - vy).abs().max().item<float>(), 1e-4f);
  // Per-frame form and frames produced by the body model.
  const auto frames = read_amass_npz(f, m);
  ASSERT_EQ(frames.size(), 4u);
  const ScanFrame sf = body_model_frame(frames[2], m, "seq", "00003");
  EXPECT_EQ(sf.scan.num_vertices(), m.num_vertices());
  EXPECT_LT((torch::from_blob(const_cast<float*>(sf.scan.vertices.data()), {m.num_vertices(), 3}) - vy[2]).abs().max().item<float>(),
            1e-5f);
}

TEST(Amass, ReadsNumpyWrittenFilesWithPosesOnly) {
  SPA_REQUIRE_NUMPY();
  const body::SmplxModel& m = tiny_model();
  spa::test::TempDir dir("spa_amass_np");
  write_amass_npz(dir / "ours.npz", some_params(3), m);
  // numpy rewrites it AMASS-style: float64, only poses/trans, 16 betas, a string gender.
  std::string out;
  ASSERT_EQ(spa::test::run_python("import numpy as np, sys\n"
                                  "z = np.load(sys.argv[1])\n"
                                  "b = np.zeros(16); b[:len(z['betas'])] = z['betas']\n"
                                  "np.savez(sys.argv[2], poses=z['poses'].astype(np.float64), trans=z['trans'].astype(np.float64),\n"
                                  "         betas=b, gender=np.array('neutral'), mocap_frame_rate=np.array(120.0))\n",
                                  {(dir / "ours.npz").string(), (dir / "np.npz").string()}, &out),
            0)
      << out;
  const body::SmplxParams a = read_amass_sequence(dir / "ours.npz", m), b = read_amass_sequence(dir / "np.npz", m);
  EXPECT_TRUE(torch::allclose(a.global_orient, b.global_orient, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a.transl, b.transl, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a.right_hand_pose, b.right_hand_pose, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a.betas, b.betas, 1e-5, 1e-6));
}

TEST(Amass, BadFilesNameTheKey) {
  const body::SmplxModel& m = tiny_model();
  spa::test::TempDir dir("spa_amass_bad");
  io::NpzMap z;
  const std::vector<float> t(6, 0.0f), body(2 * 60, 0.0f);
  z["trans"] = io::make_npy<float>({2, 3}, t.data());
  z["root_orient"] = io::make_npy<float>({2, 3}, t.data());
  z["pose_body"] = io::make_npy<float>({2, 60}, body.data());
  io::write_npz(dir / "bad.npz", z);
  try {
    read_amass_sequence(dir / "bad.npz", m);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'pose_body' has shape (2, 60)"), std::string::npos) << e.what();
  }
  z.erase("trans");
  io::write_npz(dir / "bad2.npz", z);
  EXPECT_THROW(read_amass_sequence(dir / "bad2.npz", m), Error);
}

}  // namespace
}  // namespace spa::data
