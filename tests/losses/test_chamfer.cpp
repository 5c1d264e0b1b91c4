#include <gtest/gtest.h>

#include "spa/losses/chamfer.h"

namespace spa::losses {
namespace {

// Central finite differences of a scalar function of x (double) compared with autograd.
void check_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& f, torch::Tensor x, double h = 1e-6,
                    double tol = 1e-5) {
  x = x.detach().clone().requires_grad_(true);
  auto y = f(x);
  y.backward();
  auto g = x.grad().clone();
  auto xf = x.detach().clone().reshape(-1);
  auto gf = g.reshape(-1);
  for (int64_t i = 0; i < xf.numel(); ++i) {
    auto xp = xf.clone(), xm = xf.clone();
    xp[i] += h;
    xm[i] -= h;
    double fp = f(xp.reshape(x.sizes())).item<double>(), fm = f(xm.reshape(x.sizes())).item<double>();
    double fd = (fp - fm) / (2 * h);
    EXPECT_NEAR(gf[i].item<double>(), fd, tol * std::max(1.0, std::abs(fd))) << "component " << i;
  }
}

TEST(Chamfer, MatchesBruteForceKaolinSemantics) {
  torch::manual_seed(3);
  auto p1 = torch::rand({2, 400, 3}, torch::kFloat64);
  auto p2 = torch::rand({2, 300, 3}, torch::kFloat64);
  auto ours = chamfer_distance(p1, p2, 1.0, 1.0);
  auto ref = chamfer_distance_brute_force(p1, p2);
  ASSERT_EQ(ours.sizes(), (std::vector<int64_t>{2}));
  EXPECT_TRUE(torch::allclose(ours, ref, 1e-9, 1e-12)) << ours << ref;
  // Kaolin: squared, mean per direction, summed, weights after the means.
  auto d = torch::cdist(p1, p2).pow(2);
  auto want = 0.5 * std::get<0>(d.min(2)).mean(1) + 2.0 * std::get<0>(d.min(1)).mean(1);
  EXPECT_TRUE(torch::allclose(chamfer_distance(p1, p2, 0.5, 2.0), want, 1e-9, 1e-12));
  // identical clouds give zero
  EXPECT_NEAR(chamfer_distance(p1, p1).sum().item<double>(), 0.0, 1e-15);
}

TEST(Chamfer, GradientsToBothClouds) {
  torch::manual_seed(4);
  auto p1 = torch::rand({1, 12, 3}, torch::kFloat64);
  auto p2 = torch::rand({1, 9, 3}, torch::kFloat64);
  check_gradient([&](const torch::Tensor& x) { return chamfer_distance(x, p2, 1.0, 0.7).sum(); }, p1);
  check_gradient([&](const torch::Tensor& y) { return chamfer_distance(p1, y, 0.3, 1.0).sum(); }, p2);
}

TEST(Chamfer, PerPointTargetWeights) {
  torch::manual_seed(5);
  auto p1 = torch::rand({2, 50, 3}, torch::kFloat64);
  auto p2 = torch::rand({2, 40, 3}, torch::kFloat64);
  auto w2 = torch::rand({2, 40}, torch::kFloat64) + 0.5;
  ChamferOptions o;
  o.weights2 = w2;
  auto r = chamfer_distance(p1, p2, o);
  auto d = torch::cdist(p1, p2).pow(2);
  auto [d12, i12] = d.min(2);
  auto [d21, i21] = d.min(1);
  auto want = (d12 * torch::gather(w2, 1, i12)).mean(1) + (d21 * w2).mean(1);
  EXPECT_TRUE(torch::allclose(r.loss, want, 1e-9, 1e-12));
  EXPECT_EQ(r.idx12.ne(i12).sum().item<int64_t>(), 0);
  check_gradient([&](const torch::Tensor& x) { return chamfer_distance(x, p2, o).loss.sum(); }, p1.narrow(1, 0, 10).clone());
  EXPECT_THROW(chamfer_distance(p1, p2, ChamferOptions{1, 1, torch::ones({2, 3})}), std::exception);
}

TEST(Chamfer, MaskDropsPointsWithoutPartners) {
  // A point with mask 0 (an avatar point over a scan's hole) adds nothing to the p1 -> p2 term
  // and gets no gradient from it; the p2 -> p1 term still sees it.
  torch::manual_seed(6);
  auto p1 = torch::rand({2, 30, 3}, torch::kFloat64);
  auto p2 = torch::rand({2, 20, 3}, torch::kFloat64);
  auto m1 = (torch::rand({2, 30}, torch::kFloat64) > 0.3).to(torch::kFloat64);
  ChamferOptions o;
  o.mask1 = m1;
  auto d = torch::cdist(p1, p2).pow(2);
  auto [d12, i12] = d.min(2);
  auto [d21, i21] = d.min(1);
  EXPECT_TRUE(torch::allclose(chamfer_distance(p1, p2, o).loss, (d12 * m1).mean(1) + d21.mean(1), 1e-9, 1e-12));
  auto x = p1.clone().requires_grad_(true);
  ChamferOptions one_way = o;
  one_way.w2 = 0;
  chamfer_distance(x, p2, one_way).loss.sum().backward();
  EXPECT_EQ(x.grad().abs().sum(-1).masked_select(m1.eq(0)).sum().item<double>(), 0.0);
  EXPECT_GT(x.grad().abs().sum(-1).masked_select(m1.eq(1)).min().item<double>(), 0.0);
  o.mask1 = torch::ones({2, 29}, torch::kFloat64);
  EXPECT_THROW(chamfer_distance(p1, p2, o), std::exception);
}

}  // namespace
}  // namespace spa::losses
