// Skinning of oriented points (docs/METHOD.md section 2): identities that hold for any bones, and a
// finite-difference check of the blend. The check against the body model's own forward pass is in
// test_avatar.cpp.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "spa/avatar/skinning.h"
#include "spa/core/error.h"

namespace spa::avatar {
namespace {

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

// Random rigid transforms [B,J,4,4].
torch::Tensor random_rigid(int64_t B, int64_t J, uint64_t seed) {
  torch::manual_seed(seed);
  auto q = std::get<0>(torch::linalg::qr(torch::randn({B, J, 3, 3})));
  auto det = torch::linalg::det(q).unsqueeze(-1).unsqueeze(-1);
  q = q * det.sign();  // proper rotations
  auto A = torch::eye(4).repeat({B, J, 1, 1});
  A.slice(2, 0, 3).slice(3, 0, 3).copy_(q);
  A.slice(2, 0, 3).select(3, 3).copy_(torch::randn({B, J, 3}));
  return A;
}

TEST(Skinning, IdentityBonesKeepPoints) {
  const int64_t N = 50, J = 55;
  auto x = torch::randn({N, 3});
  auto n = torch::nn::functional::normalize(torch::randn({N, 3}), torch::nn::functional::NormalizeFuncOptions().dim(1));
  auto w = torch::softmax(torch::randn({N, J}), 1);
  auto bones = torch::eye(4).expand({2, J, 4, 4}).contiguous();
  auto s = skin_points(x, n, w, bones);
  EXPECT_LT(max_abs(s.points[1], x), 1e-6);
  EXPECT_LT(max_abs(s.normals[0], n), 1e-6);
}

TEST(Skinning, RelativeTransformsCancelTheTemplate) {
  auto A = torch::randn({1, 55, 4, 4});
  A.select(2, 3).zero_();
  A.select(2, 3).select(2, 3).fill_(1);
  A.slice(2, 0, 3).slice(3, 0, 3) += 3 * torch::eye(3);  // well conditioned
  auto rel = relative_bone_transforms(A, A[0]);
  // float32 inverse-times-matrix: a few ulps of entries up to ~6 (3.05e-5 seen with another
  // BLAS threading); a wrong composition order is off by O(1).
  EXPECT_LT(max_abs(rel[0], torch::eye(4).expand({55, 4, 4})), 1e-4);
}

TEST(Skinning, SingleBoneIsARigidTransform) {
  // All weight on one bone: points move rigidly, normals rotate, lengths are kept.
  const int64_t N = 40, J = 55;
  auto bones = random_rigid(1, J, 7);
  auto x = torch::randn({N, 3});
  auto n = torch::nn::functional::normalize(torch::randn({N, 3}), torch::nn::functional::NormalizeFuncOptions().dim(1));
  auto w = torch::zeros({N, J});
  w.select(1, 12).fill_(1);
  auto s = skin_points(x, n, w, bones);
  auto R = bones[0][12].slice(0, 0, 3).slice(1, 0, 3), t = bones[0][12].slice(0, 0, 3).select(1, 3);
  EXPECT_LT(max_abs(s.points[0], torch::matmul(x, R.t()) + t), 1e-5);
  EXPECT_LT(max_abs(s.normals[0], torch::matmul(n, R.t())), 1e-5);
}

TEST(Skinning, BlendIsLinearInTheWeights) {
  const int64_t N = 30, J = 55;
  auto bones = random_rigid(2, J, 9);
  auto x = torch::randn({2, N, 3});
  auto w1 = torch::softmax(torch::randn({2, N, J}), 2), w2 = torch::softmax(torch::randn({2, N, J}), 2);
  auto a = skin_points(x, torch::Tensor(), w1, bones).points, b = skin_points(x, torch::Tensor(), w2, bones).points;
  auto m = skin_points(x, torch::Tensor(), 0.25 * w1 + 0.75 * w2, bones).points;
  EXPECT_LT(max_abs(m, 0.25 * a + 0.75 * b), 1e-5);
}

TEST(Skinning, GradientsReachPointsAndWeights) {
  const int64_t N = 8, J = 55;
  auto bones = random_rigid(1, J, 11).to(torch::kFloat64);
  auto x = torch::randn({1, N, 3}, torch::kFloat64).requires_grad_(true);
  auto w = torch::softmax(torch::randn({1, N, J}, torch::kFloat64), 2).detach().requires_grad_(true);
  auto loss = skin_points(x, torch::Tensor(), w, bones).points.pow(2).sum();
  loss.backward();
  // Finite differences on one coordinate of x and one weight.
  const double h = 1e-6;
  auto f = [&](const torch::Tensor& xx, const torch::Tensor& ww) {
    return skin_points(xx, torch::Tensor(), ww, bones).points.pow(2).sum().item<double>();
  };
  auto xp = x.detach().clone(), xm = x.detach().clone();
  xp[0][3][1] += h;
  xm[0][3][1] -= h;
  EXPECT_NEAR(x.grad()[0][3][1].item<double>(), (f(xp, w.detach()) - f(xm, w.detach())) / (2 * h), 1e-5);
  auto wp = w.detach().clone(), wm = w.detach().clone();
  wp[0][2][20] += h;
  wm[0][2][20] -= h;
  EXPECT_NEAR(w.grad()[0][2][20].item<double>(), (f(x.detach(), wp) - f(x.detach(), wm)) / (2 * h), 1e-5);
}

TEST(Skinning, BadShapesAreClearErrors) {
  auto bones = torch::eye(4).repeat({1, 55, 1, 1});
  EXPECT_THROW(skin_points(torch::zeros({5, 2}), torch::Tensor(), torch::zeros({5, 55}), bones), Error);
  EXPECT_THROW(skin_points(torch::zeros({5, 3}), torch::Tensor(), torch::zeros({5, 24}), bones), Error);
  EXPECT_THROW(relative_bone_transforms(torch::zeros({1, 55, 3, 4}), torch::zeros({55, 4, 4})), Error);
}

}  // namespace
}  // namespace spa::avatar
