#include <gtest/gtest.h>
#include <torch/optim/adam.h>

#include <sstream>

#include "spa/nn/color_autoencoder.h"
#include "spa/nn/delta_net.h"
#include "spa/nn/hierarchical_softmax.h"
#include "spa/nn/lbs_net.h"
#include "spa/nn/mlp.h"
#include "spa/nn/module_io.h"
#include "spa/nn/positional_encoding.h"

namespace spa::nn {
namespace {

const std::vector<int> kSmplxParents = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                                        17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                                        37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
const std::vector<int> kSmplParents = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};

// docs/METHOD.md section 3 transcribed literally: walk joints from the root, split each joint's mass
// among its children with the rule of its child count, in place, on [R,L] logits.
torch::Tensor direct_formula(const std::vector<int>& parents, const torch::Tensor& z, int root_gate_extra_start) {
  const int J = static_cast<int>(parents.size());
  std::vector<std::vector<int>> children(J);
  for (int j = 1; j < J; ++j) children[parents[j]].push_back(j);
  auto p = torch::ones({z.size(0), J}, z.options());
  std::vector<torch::Tensor> col(J);
  for (int j = 0; j < J; ++j) col[j] = p.select(1, j).clone();
  int extra = root_gate_extra_start;
  std::vector<int> queue = {0};
  for (size_t qi = 0; qi < queue.size(); ++qi) {
    int j = queue[qi];
    const auto& c = children[j];
    if (c.size() == 1) {
      auto s = torch::sigmoid(z.select(1, c[0]));
      col[c[0]] = col[j] * s;
      col[j] = col[j] * (1 - s);
    } else if (c.size() > 1) {
      int g = (j == 0) ? 0 : -1;
      if (j != 0) {
        // the extra gates are numbered in joint order; the BFS visits multi-child joints in joint order here
        g = extra++;
      }
      auto sg = torch::sigmoid(z.select(1, g));
      std::vector<int64_t> ci(c.begin(), c.end());
      auto sm = torch::softmax(z.index_select(1, torch::tensor(ci)), 1);
      for (size_t k = 0; k < c.size(); ++k) col[c[k]] = col[j] * sg * sm.select(1, k);
      col[j] = col[j] * (1 - sg);
    }
    for (int ch : c) queue.push_back(ch);
  }
  return torch::stack(col, 1);
}

TEST(HierarchicalSoftmax, SmplxMatchesFormula) {
  HierarchicalSoftmax hs(kSmplxParents);
  EXPECT_EQ(hs.num_logits(), 59);
  EXPECT_EQ(hs.gate_logit(0), 0);
  EXPECT_EQ(hs.gate_logit(9), 55);
  EXPECT_EQ(hs.gate_logit(15), 56);
  EXPECT_EQ(hs.gate_logit(20), 57);
  EXPECT_EQ(hs.gate_logit(21), 58);
  torch::manual_seed(6);
  auto z = torch::randn({64, 59}, torch::kFloat64) * 3;
  auto p = hs.forward(z);
  ASSERT_EQ(p.sizes(), (std::vector<int64_t>{64, 55}));
  auto want = direct_formula(kSmplxParents, z, 55);
  EXPECT_TRUE(torch::allclose(p, want, 1e-10, 1e-12)) << (p - want).abs().max();
  EXPECT_TRUE(torch::allclose(p.sum(-1), torch::ones({64}, torch::kFloat64), 1e-12, 1e-12));
  // batched shape [B,N,59] and float32 with soft-blend sized logits stays finite and normalised
  auto zf = torch::randn({2, 10, 59}) * 20;
  auto pf = hs.forward(zf);
  EXPECT_EQ(pf.sizes(), (std::vector<int64_t>{2, 10, 55}));
  EXPECT_TRUE(torch::isfinite(pf).all().item<bool>());
  EXPECT_TRUE(torch::allclose(pf.sum(-1), torch::ones({2, 10}), 1e-4, 1e-5));
}

TEST(HierarchicalSoftmax, SmplMatchesSnarf) {
  HierarchicalSoftmax hs(kSmplParents);
  EXPECT_EQ(hs.num_logits(), 25);  // SNARF: 24 + x[24] for spine3
  EXPECT_EQ(hs.gate_logit(9), 24);
  torch::manual_seed(7);
  auto x = torch::randn({32, 25}, torch::kFloat64);
  // SNARF's hand-unrolled hierarchical_softmax, first lines (pelvis and spine3 groups, one chain)
  auto s = [&](int i) { return torch::sigmoid(x.select(1, i)); };
  auto p = hs.forward(x);
  auto sm0 = torch::softmax(x.index_select(1, torch::tensor({1, 2, 3})), 1);
  auto p1 = s(0) * sm0.select(1, 0);               // left hip before its split
  EXPECT_TRUE(torch::allclose(p.select(1, 0), 1 - s(0)));
  EXPECT_TRUE(torch::allclose(p.select(1, 1), p1 * (1 - s(4))));
  auto p3 = s(0) * sm0.select(1, 2);
  auto p9 = p3 * s(6) * s(9);                       // spine3 mass before its split
  EXPECT_TRUE(torch::allclose(p.select(1, 9), p9 * (1 - s(24))));
  auto sm9 = torch::softmax(x.index_select(1, torch::tensor({12, 13, 14})), 1);
  EXPECT_TRUE(torch::allclose(p.select(1, 12), p9 * s(24) * sm9.select(1, 0) * (1 - s(15))));
  EXPECT_TRUE(torch::allclose(p, direct_formula(kSmplParents, x, 24), 1e-10, 1e-12));
}

TEST(HierarchicalSoftmax, RejectsBadTrees) {
  EXPECT_THROW(HierarchicalSoftmax({0, 0}), std::exception);       // no root
  EXPECT_THROW(HierarchicalSoftmax({-1, -1}), std::exception);     // two roots
  EXPECT_THROW(HierarchicalSoftmax({-1, 2, 1}), std::exception);   // cycle
  HierarchicalSoftmax hs(kSmplParents);
  EXPECT_THROW(hs.forward(torch::zeros({3, 24})), std::exception);
}

TEST(PositionalEncoding, LayoutWithoutPi) {
  auto x = torch::tensor({{0.1, -0.2, 0.3}}, torch::kFloat64);
  auto e = positional_encoding(x, 4);
  ASSERT_EQ(e.size(1), 27);
  EXPECT_EQ(encoded_dim(3, 4), 27);
  EXPECT_TRUE(torch::allclose(e.narrow(1, 0, 3), x));
  EXPECT_TRUE(torch::allclose(e.narrow(1, 3, 3), torch::sin(x)));
  EXPECT_TRUE(torch::allclose(e.narrow(1, 6, 3), torch::cos(x)));
  EXPECT_TRUE(torch::allclose(e.narrow(1, 21, 3), torch::sin(8 * x)));
  EXPECT_TRUE(torch::allclose(e.narrow(1, 24, 3), torch::cos(8 * x)));
}

TEST(WeightNorm, EffectiveWeightAndGradient) {
  WnLinear lin(5, 4);
  auto params = lin->named_parameters();
  ASSERT_TRUE(params.contains("weight_v") && params.contains("weight_g") && params.contains("bias"));
  EXPECT_EQ(params["weight_g"].sizes(), (std::vector<int64_t>{4, 1}));
  {
    torch::NoGradGuard ng;
    params["weight_g"].mul_(2.0);
  }
  auto v = params["weight_v"];
  auto w = lin->weight();
  EXPECT_TRUE(torch::allclose(w.norm(2, {1}), params["weight_g"].squeeze(1), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(w, 2 * v, 1e-5, 1e-6));  // direction of v, g = 2 ||v||
  auto x = torch::randn({3, 5});
  EXPECT_TRUE(torch::allclose(lin->forward(x), torch::addmm(params["bias"], x, w.t()), 1e-5, 1e-6));
  lin->forward(x).sum().backward();
  EXPECT_TRUE(params["weight_v"].grad().defined() && params["weight_g"].grad().defined());
}

TEST(Networks, ParameterCountsMatchReference) {
  // Reference counts: X-Avatar / SPA ImplicitNetwork layouts with torch weight_norm.
  DeltaNet delta;
  const int64_t nd = count_parameters(*delta);
  EXPECT_EQ(nd, 1863798);
  EXPECT_NEAR(nd / 1.86e6, 1.0, 0.03);
  LbsNet lbs(LbsNetOptions{}, kSmplxParents);
  const int64_t nl = count_parameters(*lbs);
  EXPECT_EQ(nl, 77942);
  EXPECT_NEAR(nl / 78e3, 1.0, 0.03);
  ColorEncoder enc;
  ColorDecoder dec;
  EXPECT_NEAR(count_parameters(*enc) / 204e3, 1.0, 0.03);
  EXPECT_NEAR(count_parameters(*dec) / 204e3, 1.0, 0.03);
}

TEST(Networks, OutputShapes) {
  torch::manual_seed(8);
  DeltaNetOptions o;
  o.width = 32;
  o.depth = 6;
  DeltaNet delta(o);
  auto x = torch::rand({2, 100, 3});
  auto cond = delta_condition(torch::randn({2, 63}), torch::randn({2, 10}));
  ASSERT_EQ(cond.sizes(), (std::vector<int64_t>{2, 73}));
  auto out = delta->forward(x, cond);
  EXPECT_EQ(out.offset.sizes(), (std::vector<int64_t>{2, 100, 3}));
  EXPECT_EQ(out.rotation.sizes(), (std::vector<int64_t>{2, 100, 3}));
  // the condition reaches the output
  auto out2 = delta->forward(x, cond * 2);
  EXPECT_GT((out2.offset - out.offset).abs().max().item<float>(), 0);
  EXPECT_THROW(delta->forward(x, torch::zeros({2, 72})), std::exception);
  LbsNetOptions lo;
  lo.width = 16;
  LbsNet lbs(lo, kSmplxParents);
  auto w = lbs->forward(x);
  EXPECT_EQ(w.sizes(), (std::vector<int64_t>{2, 100, 55}));
  EXPECT_TRUE(torch::allclose(w.sum(-1), torch::ones({2, 100}), 1e-4, 1e-5));
  ColorAutoencoderOptions co;
  co.width = 16;
  ColorEncoder enc(co);
  ColorDecoder dec(co);
  auto f = enc->forward(torch::rand({7, 3}));
  EXPECT_EQ(f.sizes(), (std::vector<int64_t>{7, 16}));
  auto rgb = dec->forward(f);
  EXPECT_EQ(rgb.sizes(), (std::vector<int64_t>{7, 3}));
  EXPECT_TRUE((rgb >= 0).all().item<bool>() && (rgb <= 1).all().item<bool>());
}

// Attention of one point whose skinning is `w` (bone -> weight), by the rule of delta_net.h.
std::vector<float> attention_of(const std::vector<std::pair<int, float>>& w) {
  auto weights = torch::zeros({55});
  for (auto [k, v] : w) weights[k] = v;
  auto a = skinning_pose_attention(weights, kSmplxParents);
  EXPECT_EQ(a.sizes(), (std::vector<int64_t>{21}));
  return std::vector<float>(a.data_ptr<float>(), a.data_ptr<float>() + 21);
}

// Pose joints (1..21) with a given attention, all others 0.
std::vector<float> expected_attention(const std::vector<std::pair<int, float>>& joints) {
  std::vector<float> e(21, 0.0f);
  for (auto [j, v] : joints) e[static_cast<size_t>(j - 1)] = v;
  return e;
}

TEST(PoseAttention, FollowsTheKinematicTree) {
  // SMPL-X's tree: 1 L hip (parent pelvis 0), 4 L knee (parent 1), 7 L ankle (parent 4); 18 L
  // elbow -> 20 L wrist -> 25 L index1 -> 26 L index2; 12 neck -> 15 head -> 22 jaw.
  EXPECT_EQ(attention_of({{4, 1}}), expected_attention({{1, 1}, {4, 1}, {7, 1}}));    // shin: hip, knee, ankle
  EXPECT_EQ(attention_of({{0, 1}}), expected_attention({{1, 1}, {2, 1}, {3, 1}}));    // pelvis: its three children
  EXPECT_EQ(attention_of({{26, 1}}), expected_attention({{18, 1}, {20, 1}}));         // a finger stands for the wrist
  EXPECT_EQ(attention_of({{22, 1}}), expected_attention({{12, 1}, {15, 1}}));         // the jaw for the head
  // Half thigh, half shin: the hip and the knee fully seen (1/2 + 1/2), the ankle by the shin's half,
  // the pelvis's other children (right hip, spine) not at all.
  EXPECT_EQ(attention_of({{1, 0.5f}, {4, 0.5f}}), expected_attention({{1, 1}, {4, 1}, {7, 0.5f}}));
  // Batched shapes keep their leading dimensions.
  auto w = torch::softmax(torch::randn({2, 7, 55}), -1);
  auto a = skinning_pose_attention(w, kSmplxParents);
  EXPECT_EQ(a.sizes(), (std::vector<int64_t>{2, 7, 21}));
  EXPECT_TRUE((a >= 0).all().item<bool>() && (a <= 1).all().item<bool>());
  EXPECT_THROW(skinning_pose_attention(torch::zeros({3, 54}), kSmplxParents), std::exception);
}

TEST(PoseAttention, DeltaNetSeesOnlyTheAttendedJoints) {
  torch::manual_seed(3);
  DeltaNetOptions o;
  o.width = 32;
  o.depth = 4;
  DeltaNet global(o);
  o.pose_attention = "skinning";
  DeltaNet local(o);
  {
    torch::NoGradGuard no_grad;
    for (auto& kv : global->named_parameters()) local->named_parameters()[kv.key()].copy_(kv.value());
  }
  auto x = torch::rand({2, 3, 3});
  auto pose = torch::randn({2, 63});
  auto expr = torch::randn({2, 10});
  auto cond = delta_condition(pose, expr);
  // Point 0 sees every joint, point 1 none, point 2 only the left knee (joint 4, entries 9..11).
  auto att = torch::zeros({3, 21});
  att[0].fill_(1);
  att[2][3] = 1;
  auto out = local->forward(x, cond, att);
  auto full = global->forward(x, cond);
  auto no_pose = global->forward(x, delta_condition(torch::zeros({2, 63}), expr));
  auto knee_pose = torch::zeros({2, 63});
  knee_pose.narrow(1, 9, 3).copy_(pose.narrow(1, 9, 3));
  auto knee = global->forward(x, delta_condition(knee_pose, expr));
  auto row = [](const torch::Tensor& t, int n) { return t.select(1, n); };
  EXPECT_TRUE(torch::allclose(row(out.offset, 0), row(full.offset, 0), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(row(out.offset, 1), row(no_pose.offset, 1), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(row(out.offset, 2), row(knee.offset, 2), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(row(out.rotation, 2), row(knee.rotation, 2), 1e-5, 1e-6));
  // [B,N,P] attention gives the same; a missing or mis-shaped one is refused.
  auto out_b = local->forward(x, cond, att.unsqueeze(0).expand({2, 3, 21}));
  EXPECT_TRUE(torch::allclose(out_b.offset, out.offset, 1e-6, 1e-7));
  EXPECT_THROW(local->forward(x, cond), std::exception);
  EXPECT_THROW(local->forward(x, cond, torch::ones({3, 20})), std::exception);
  EXPECT_THROW(local->forward(x, cond, torch::ones({4, 21})), std::exception);
  // Options: the two values only, and the pose must be in the condition.
  EXPECT_EQ(DeltaNetOptions::from_json(Json{{"pose_attention", "skinning"}}).pose_attention, "skinning");
  EXPECT_EQ(DeltaNetOptions::from_json(Json::object()).pose_attention, "global");  // older avatars
  EXPECT_THROW(DeltaNetOptions::from_json(Json{{"pose_attention", "local"}}), std::exception);
  EXPECT_THROW(DeltaNetOptions::from_json(Json{{"pose_attention", "skinning"}, {"cond_in_dim", 0}}), std::exception);
}

TEST(Networks, OptionsJsonRoundTrip) {
  DeltaNetOptions o;
  o.width = 64;
  o.skip_layers = {2};
  auto j = o.to_json();
  auto back = DeltaNetOptions::from_json(j);
  EXPECT_EQ(back.to_json(), j);
  EXPECT_EQ(DeltaNetOptions::from_json(Json{{"depth", 4}}).depth, 4);
  EXPECT_EQ(DeltaNetOptions::from_json(Json{{"depth", 4}}).width, 512);
  EXPECT_THROW(DeltaNetOptions::from_json(Json{{"widht", 4}}), std::exception);
  EXPECT_THROW(DeltaNetOptions::from_json(Json{{"width", "big"}}), std::exception);
  EXPECT_EQ(LbsNetOptions::from_json(LbsNetOptions{}.to_json()).to_json(), LbsNetOptions{}.to_json());
  EXPECT_EQ(ColorAutoencoderOptions::from_json(Json{{"feature_dim", 8}}).feature_dim, 8);
  EXPECT_EQ(MlpOptions::from_json(MlpOptions{}.to_json()).to_json(), MlpOptions{}.to_json());
}

TEST(Networks, SaveLoadState) {
  LbsNetOptions lo;
  lo.width = 16;
  LbsNet a(lo, kSmplxParents), b(lo, kSmplxParents);
  std::stringstream ss;
  save_module_state(*a, ss);
  ss << "trailing data";
  load_module_state(*b, ss, "mem");
  auto x = torch::rand({1, 5, 3});
  EXPECT_TRUE(torch::equal(a->forward(x), b->forward(x)));
  auto state = module_state(*a);
  EXPECT_TRUE(state.count("mlp.lin0.weight_v"));
  auto bad = state;
  bad["mlp.lin0.weight_v"] = torch::zeros({3, 3});
  try {
    load_module_state(*b, bad, "avatar.spa");
    FAIL() << "expected a shape error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("mlp.lin0.weight_v"), std::string::npos) << e.what();
  }
  auto missing = state;
  missing.erase("mlp.lin1.bias");
  EXPECT_THROW(load_module_state(*b, missing, "x"), std::exception);
  auto extra = state;
  extra["foo"] = torch::zeros({1});
  EXPECT_THROW(load_module_state(*b, extra, "x"), std::exception);
  std::stringstream junk("not a state");
  EXPECT_THROW(load_module_state(*b, junk, "junk"), std::exception);
}

TEST(Networks, TinyNetworkOverfits) {
  // Smoke test of the whole autograd path: a tiny conditioned DeltaNet fits a fixed target.
  torch::manual_seed(9);
  DeltaNetOptions o;
  o.width = 32;
  o.depth = 4;
  o.skip_layers = {2};
  o.cond_layers = {0, 2};
  o.cond_in_dim = 5;
  o.cond_dim = 4;
  DeltaNet net(o);
  auto x = torch::rand({1, 64, 3}) - 0.5;
  auto cond = torch::randn({1, 5});
  auto target = 0.05 * torch::sin(3 * x);  // [1,64,3]
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(3e-3));
  double first = 0, last = 0;
  for (int it = 0; it < 600; ++it) {
    auto loss = (net->forward(x, cond).offset - target).pow(2).mean();
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (it == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  EXPECT_LT(last, first / 100) << "first " << first << " last " << last;
}

}  // namespace
}  // namespace spa::nn
