// Garment coupling (issue #21 section 2): how far a garment follows the limbs beneath it, fitted
// to the scans. Expected values come from the rule stated in garment_coupling.h (LBS is linear in
// its weights; the fit is the grid value whose posed points lie on the scans), on hand-made sheets.
#include <gtest/gtest.h>

#include <cmath>

#include "spa/avatar/skinning.h"
#include "spa/core/error.h"
#include "spa/train/garment_coupling.h"
#include "spa/train/garment_prior.h"
#include "hanging_sheet.h"

namespace spa::train {
namespace {

using test::hip_flex;

// The fit poses the garment with avatar::skin_points (tests/avatar/test_skinning.cpp); its blend of
// two bones, checked here by hand for the [N,J] weights and one frame's bones the fit passes it.
TEST(GarmentCoupling, SkinPointsIsLinearBlendSkinning) {
  // Bone 1 turns 90 degrees about z; half on it, (1, 0, 0) goes half-way to (0, 1, 0).
  auto bones = torch::eye(4).repeat({2, 1, 1});
  bones[1][0][0] = 0, bones[1][0][1] = -1, bones[1][1][0] = 1, bones[1][1][1] = 0;
  bones[1][2][3] = 0.2;  // and lifts by 20 cm
  const auto x = torch::tensor({{1.0f, 0.0f, 0.0f}});
  const auto w = torch::tensor({{0.5f, 0.5f}});
  const auto p = avatar::skin_points(x, torch::Tensor(), w, bones.unsqueeze(0)).points[0];
  EXPECT_NEAR(p[0][0].item<float>(), 0.5f, 1e-6);
  EXPECT_NEAR(p[0][1].item<float>(), 0.5f, 1e-6);
  EXPECT_NEAR(p[0][2].item<float>(), 0.1f, 1e-6);
}

// A 20 x 20 cm sheet hanging 30-50 cm below a hip at the origin (vertices on a 1 cm grid, two
// triangles a cell). Harmonic weights: all on the root (bone 0, fixed); diffused: all on the hip
// (bone 1). Three frames flex the hip by -25, 15 and 30 degrees, each scan the sheet posed with the
// blend 0.4: the fit must return 0.4, where the posed points lie on the scans.
TEST(GarmentCoupling, FitRecoversTheBlendTheScansWereMadeWith) {
  constexpr int n = test::kSheetN;
  MatX3f grid = test::hanging_sheet();
  const MatX3i faces = test::hanging_sheet_faces();
  const auto x = torch::from_blob(grid.data(), {n * n, 3}, torch::kFloat32).clone();
  const auto harmonic = torch::tensor({1.0f, 0.0f}).repeat({n * n, 1});
  const auto diffused = torch::tensor({0.0f, 1.0f}).repeat({n * n, 1});
  std::vector<torch::Tensor> bones;
  std::vector<Mesh> scans;
  for (const double deg : {-25.0, 15.0, 30.0}) {
    bones.push_back(torch::stack({torch::eye(4), hip_flex(deg * M_PI / 180)}));
    Mesh m;
    m.vertices = grid;
    for (int v = 0; v < n * n; ++v) {  // the blend's rule written out: p = 0.6 x + 0.4 R x
      const double a = deg * M_PI / 180, y = grid(v, 1), z = grid(v, 2);
      m.vertices(v, 1) = static_cast<float>(0.6 * y + 0.4 * (std::cos(a) * y - std::sin(a) * z));
      m.vertices(v, 2) = static_cast<float>(0.6 * z + 0.4 * (std::sin(a) * y + std::cos(a) * z));
    }
    m.faces = faces;
    scans.push_back(std::move(m));
  }
  std::vector<const Mesh*> ptrs;
  for (const auto& m : scans) ptrs.push_back(&m);
  const GarmentCoupling fit = fit_garment_coupling(x, harmonic, diffused, bones, ptrs);
  ASSERT_EQ(fit.betas.size(), 21u);
  EXPECT_NEAR(fit.beta, 0.4, 1e-9);
  EXPECT_LT(fit.distance_mm[8], 1e-3);  // beta 0.40: on the scans
  // Away from it the sheet leaves the scans: at 0 (the root alone) and 1 (the hip alone) by
  // millimetres, and the error grows with the distance from 0.4 on both sides.
  EXPECT_GT(fit.distance_mm.front(), 5.0);
  EXPECT_GT(fit.distance_mm.back(), 5.0);
  for (size_t i = 1; i <= 8; ++i) EXPECT_LT(fit.distance_mm[i], fit.distance_mm[i - 1]) << i;
  for (size_t i = 9; i < 21; ++i) EXPECT_GT(fit.distance_mm[i], fit.distance_mm[i - 1]) << i;
  // Bad input: a missing scan, mismatched weights.
  EXPECT_THROW(fit_garment_coupling(x, harmonic, diffused, bones, {ptrs[0]}), Error);
  EXPECT_THROW(fit_garment_coupling(x, harmonic.narrow(0, 0, 3), diffused, bones, ptrs), Error);
}

TEST(GarmentCoupling, CoupleGarmentBlendsTheTwoSkinnings) {
  GarmentPrior g;
  g.positions = torch::zeros({2, 3});
  g.harmonic = torch::zeros({2, 55});
  g.diffused = torch::zeros({2, 55});
  g.harmonic.select(1, 0).fill_(1);  // pelvis
  g.diffused.select(1, 4).fill_(1);  // left knee
  g.weights = g.harmonic.clone();
  couple_garment(g, 0.25);
  EXPECT_NEAR(g.weights[0][0].item<float>(), 0.75f, 1e-6);
  EXPECT_NEAR(g.weights[1][4].item<float>(), 0.25f, 1e-6);
  EXPECT_NEAR(g.weights.sum(1).sub(1).abs().max().item<float>(), 0.0f, 1e-6);
  ASSERT_EQ(g.labels.size(0), 2);
  const auto pelvis_label = g.labels[0].item<int64_t>();
  couple_garment(g, 1.0);
  EXPECT_NE(g.labels[0].item<int64_t>(), pelvis_label) << "labels follow the blended weights";
  EXPECT_THROW(couple_garment(g, 1.5), Error);
  GarmentPrior diffused_only;
  diffused_only.weights = g.weights;
  EXPECT_THROW(couple_garment(diffused_only, 0.5), Error);
}

}  // namespace
}  // namespace spa::train
