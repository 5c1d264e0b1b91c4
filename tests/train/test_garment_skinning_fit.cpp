// Garment skinning fitted point by point (issue #21 section 2). Expected values come from the rule
// the scans are made with, written out by hand here (p = (1 - w) x + w R x for a point of hip
// weight w under a hip rotation R), not from the fit's own posing.
#include <gtest/gtest.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/train/garment_skinning_fit.h"
#include "hanging_sheet.h"

namespace spa::train {
namespace {

constexpr int kN = test::kSheetN;  // hanging_sheet.h: 20 x 20 cm, 30-50 cm below the hip
// The cut the scans show: the hip's weight grows from 0.1 at the top row to 0.5 at the hem.
float true_hip_weight(int row) { return 0.1f + 0.4f * static_cast<float>(row) / (kN - 1); }

// Bones: 0 the root (fixed), 1 the hip, flexed by `deg` about the x axis through the origin.
torch::Tensor bones_at(double deg) { return torch::stack({torch::eye(4), test::hip_flex(deg * M_PI / 180)}); }

// The sheet as a scan at flexion `deg`, each vertex posed by the rule with its true weight.
Mesh scan_at(double deg) {
  const double a = deg * M_PI / 180;
  Mesh m;
  m.vertices = test::hanging_sheet();
  for (int v = 0; v < kN * kN; ++v) {
    const double w = true_hip_weight(v / kN), y = m.vertices(v, 1), z = m.vertices(v, 2);
    m.vertices(v, 1) = static_cast<float>((1 - w) * y + w * (std::cos(a) * y - std::sin(a) * z));
    m.vertices(v, 2) = static_cast<float>((1 - w) * z + w * (std::sin(a) * y + std::cos(a) * z));
  }
  m.faces = test::hanging_sheet_faces();
  return m;
}

MatX3f up_normals() {
  MatX3f n = MatX3f::Zero(kN * kN, 3);
  n.col(2).setOnes();
  return n;
}

// Start: every point on the root (a harmonic guess from the waist); reach: on the hip.
MatXf on_bone(int bone) {
  MatXf w = MatXf::Zero(kN * kN, 2);
  w.col(bone).setOnes();
  return w;
}

// Mean distance (mm) of points to the sheet of the 60-degree crouch, by the rule: the sheet is
// uniform in x, so its cross-section, sampled 10x finer than the grid, is enough.
double distance_to_crouch_mm(const MatX3f& points) {
  const double a = 60.0 * M_PI / 180;
  double sum = 0;
  for (int64_t v = 0; v < points.rows(); ++v) {
    double best = 1e9;
    for (int i = 0; i <= 10 * (kN - 1); ++i) {
      const double w = 0.1 + 0.4 * i / (10.0 * (kN - 1)), y = -0.3 - 0.001 * i;
      const double py = (1 - w) * y + w * std::cos(a) * y, pz = w * std::sin(a) * y;
      best = std::min(best, std::hypot(points(v, 1) - py, points(v, 2) - pz));
    }
    sum += best;
  }
  return 1e3 * sum / static_cast<double>(points.rows());
}

TEST(GarmentSkinningFit, RecoversTheWeightsTheScansWereMadeWithAndExtrapolates) {
  std::vector<torch::Tensor> bones;
  std::vector<Mesh> scans;
  for (const double deg : {-20.0, 10.0, 25.0}) bones.push_back(bones_at(deg)), scans.push_back(scan_at(deg));
  std::vector<const Mesh*> ptrs;
  for (const auto& m : scans) ptrs.push_back(&m);
  GarmentSkinningFitOptions o;
  o.iterations = 6;
  const GarmentSkinningFit fit = fit_garment_skinning(test::hanging_sheet(), up_normals(), on_bone(0), on_bone(1), bones, ptrs, o);
  ASSERT_EQ(fit.bones, (std::vector<int>{0, 1}));
  ASSERT_EQ(fit.distance_mm.size(), 7u);
  EXPECT_GT(fit.distance_mm.front(), 10.0);  // on the root alone the sheet misses the scans by centimetres
  EXPECT_LT(fit.distance_mm.back(), 0.3);
  EXPECT_GT(fit.matched, 0.9);
  double worst = 0;
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < kN; ++j) {
      const int v = i * kN + j;
      EXPECT_NEAR(fit.weights.row(v).sum(), 1.0f, 1e-5);
      EXPECT_GE(fit.weights.row(v).minCoeff(), 0.0f);
      worst = std::max(worst, std::abs(static_cast<double>(fit.weights(v, 1) - true_hip_weight(i))));
    }
  EXPECT_LT(worst, 0.05);
  // A crouch: 60 degrees, twice the largest training flexion. Posed by the rule with the fitted
  // weights, the sheet stays on that frame's scan; with the start weights it is far off.
  auto pose = [&](const MatXf& w) {
    const double a = 60.0 * M_PI / 180;
    MatX3f p = test::hanging_sheet();
    for (int v = 0; v < kN * kN; ++v) {
      const double h = w(v, 1), y = p(v, 1);
      p(v, 1) = static_cast<float>((1 - h) * y + h * std::cos(a) * y);
      p(v, 2) = static_cast<float>(h * std::sin(a) * y);
    }
    return p;
  };
  EXPECT_LT(distance_to_crouch_mm(pose(fit.weights)), 1.5);
  EXPECT_GT(distance_to_crouch_mm(pose(on_bone(0))), 20.0);
}

// One bone: nothing to blend, the start comes back unchanged with its distance.
TEST(GarmentSkinningFit, OneBoneKeepsTheStart) {
  const std::vector<torch::Tensor> bones = {bones_at(0.0).narrow(0, 0, 1)};
  const Mesh flat = scan_at(0.0);
  const MatXf w = MatXf::Ones(kN * kN, 1);
  const GarmentSkinningFit fit = fit_garment_skinning(test::hanging_sheet(), up_normals(), w, w, bones, {&flat});
  EXPECT_EQ(fit.bones, (std::vector<int>{0}));
  EXPECT_TRUE(fit.weights.isApprox(w));
  ASSERT_EQ(fit.distance_mm.size(), 1u);
  EXPECT_LT(fit.distance_mm[0], 1e-3);
}

TEST(GarmentSkinningFit, BadShapesAreNamed) {
  const Mesh flat = scan_at(0.0);
  const std::vector<torch::Tensor> bones = {bones_at(0.0)};
  try {
    fit_garment_skinning(test::hanging_sheet(), up_normals(), on_bone(0), MatXf::Zero(3, 2), bones, {&flat});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reach [3,2]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_garment_skinning(test::hanging_sheet(), up_normals(), on_bone(0), on_bone(1), {torch::eye(4).unsqueeze(0)}, {&flat}),
               Error);  // [1,4,4] bones for 2 joints
}

}  // namespace
}  // namespace spa::train
