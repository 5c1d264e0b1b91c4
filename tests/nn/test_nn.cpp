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

// METHOD.md section 3 transcribed literally: walk joints from the root, split each joint's mass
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
