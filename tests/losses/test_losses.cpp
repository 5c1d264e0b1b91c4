#include <gtest/gtest.h>

#include "spa/geometry/emd.h"
#include "spa/losses/emd_loss.h"
#include "spa/losses/normal_loss.h"
#include "spa/losses/regularizers.h"

namespace spa::losses {
namespace {

// Central finite differences (double) against autograd for a scalar function.
void fd_check(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& x0) {
  auto x = x0.detach().clone().requires_grad_(true);
  f(x).backward();
  auto g = x.grad().reshape(-1);
  auto xf = x0.detach().clone().reshape(-1);
  const double h = 1e-6;
  for (int64_t i = 0; i < xf.numel(); ++i) {
    auto xp = xf.clone(), xm = xf.clone();
    xp[i] += h;
    xm[i] -= h;
    const double fd = (f(xp.reshape(x0.sizes())).item<double>() - f(xm.reshape(x0.sizes())).item<double>()) / (2 * h);
    EXPECT_NEAR(g[i].item<double>(), fd, 1e-6 * std::max(1.0, std::abs(fd))) << "component " << i;
  }
}

TEST(EmdLoss, ValueAndGradient) {
  torch::manual_seed(20);
  auto x = torch::rand({2, 8, 3}, torch::kFloat64), y = torch::rand({2, 8, 3}, torch::kFloat64);
  auto phi = geometry::emd_assignment(x, y);
  auto yp = torch::stack({y[0].index_select(0, phi[0]), y[1].index_select(0, phi[1])});
  auto d2 = (x - yp).pow(2).sum(-1);
  EXPECT_TRUE(torch::allclose(emd_loss(x, y, phi), d2.mean(1)));
  EXPECT_TRUE(torch::allclose(emd_loss(x, y, phi, {false, {}}), d2.sqrt().mean(1)));
  auto w = torch::rand({2, 8}, torch::kFloat64);
  EmdLossOptions wo{true, w};
  EXPECT_TRUE(torch::allclose(emd_loss(x, y, phi, wo), (d2 * torch::gather(w, 1, phi)).mean(1)));
  fd_check([&](const torch::Tensor& t) { return emd_loss(t, y, phi).sum(); }, x);
  fd_check([&](const torch::Tensor& t) { return emd_loss(t, y, phi, {false, w}).sum(); }, x);
  fd_check([&](const torch::Tensor& t) { return emd_loss(x, t, phi).sum(); }, y);
  EXPECT_THROW(emd_loss(x, y, phi.narrow(1, 0, 4)), std::exception);
  EXPECT_THROW(emd_loss(x, y, phi, {true, torch::ones({2, 3})}), std::exception);
}

TEST(NormalLoss, ValueAndGradient) {
  torch::manual_seed(21);
  auto nx = torch::randn({1, 10, 3}, torch::kFloat64), ny = torch::randn({1, 10, 3}, torch::kFloat64);
  auto phi = torch::randperm(10).unsqueeze(0);
  auto nyp = ny.index_select(1, phi[0]);
  auto cos = torch::cosine_similarity(nx, nyp, -1);
  EXPECT_TRUE(torch::allclose(normal_loss(nx, ny, phi), (1 - cos).mean(1)));
  EXPECT_TRUE(torch::allclose(normal_loss(nx, ny, phi, {true, {}}), (1 - cos.abs()).mean(1)));
  EXPECT_NEAR(normal_loss(nx, nx, torch::arange(10).unsqueeze(0)).item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(normal_loss(nx, -nx, torch::arange(10).unsqueeze(0)).item<double>(), 2.0, 1e-12);
  fd_check([&](const torch::Tensor& t) { return normal_loss(t, ny, phi).sum(); }, nx);
  auto w = torch::rand({1, 10}, torch::kFloat64) + 1;
  fd_check([&](const torch::Tensor& t) { return normal_loss(t, ny, phi, {false, w}).sum(); }, nx);
  fd_check([&](const torch::Tensor& t) { return normal_loss(t, ny, phi, {true, {}}).sum(); }, nx);
}

TEST(Regularizers, ValueAndGradient) {
  torch::manual_seed(22);
  auto pred = torch::softmax(torch::randn({2, 7, 5}, torch::kFloat64), -1);
  auto target = torch::softmax(torch::randn({7, 5}, torch::kFloat64), -1);
  EXPECT_NEAR(lbs_weight_regularizer(pred, target).item<double>(),
              (pred - target.unsqueeze(0)).pow(2).mean().item<double>(), 1e-12);
  fd_check([&](const torch::Tensor& t) { return lbs_weight_regularizer(t, target); }, pred);
  auto off = torch::randn({2, 6, 3}, torch::kFloat64);
  EXPECT_NEAR(offset_regularizer(off).item<double>(), off.pow(2).sum(-1).mean().item<double>(), 1e-12);
  fd_check([&](const torch::Tensor& t) { return offset_regularizer(t); }, off);
  EXPECT_THROW(lbs_weight_regularizer(pred, torch::zeros({7, 4})), std::exception);
  EXPECT_THROW(offset_regularizer(torch::zeros({2, 6, 2})), std::exception);
}

}  // namespace
}  // namespace spa::losses
