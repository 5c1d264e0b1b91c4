#include <gtest/gtest.h>

#include <random>

#include "eval/shapes.h"
#include "spa/core/error.h"
#include "spa/eval/surface_metrics.h"
#include "spa/mesh/mesh_checks.h"

using namespace spa;
using spa::test::make_box;
using spa::test::make_sphere;

TEST(SurfaceMetrics, ConcentricSpheresGiveCdEqualToGap) {
  const float r = 0.5f, d = 0.01f;  // 10 mm gap
  const Mesh inner = make_sphere(r), outer = make_sphere(r + d);
  eval::MetricOptions o;
  o.iou_grid = 96;
  const auto m = eval::compare_meshes(inner, outer, o);
  EXPECT_NEAR(m.cd_mm, 10.0, 0.2);
  EXPECT_NEAR(m.cd_pred_to_gt_mm, 10.0, 0.3);
  EXPECT_NEAR(m.cd_gt_to_pred_mm, 10.0, 0.3);
  EXPECT_NEAR(m.cd_max_mm, 10.0, 0.7);
  EXPECT_GT(m.nc, 0.995);
  EXPECT_NEAR(m.iou, std::pow(r / (r + d), 3), 0.01);
  EXPECT_EQ(m.pred_samples, 10000);
  EXPECT_EQ(m.gt_samples, 10000);
  EXPECT_EQ(m.iou_cells, 96 * 96 * 96);
}

TEST(SurfaceMetrics, CubesOffsetByHalfWidthGiveIouOneThird) {
  const Mesh a = make_box({0, 0, 0}, {1, 1, 1}), b = make_box({0.5f, 0, 0}, {1.5f, 1, 1});
  eval::MetricOptions o;
  o.samples = 2000;
  const auto m = eval::compare_meshes(a, b, o);
  EXPECT_NEAR(m.iou, 1.0 / 3.0, 0.01);
  EXPECT_NEAR(m.bbox_iou, 1.0 / 3.0, 1e-6);
}

TEST(SurfaceMetrics, IdenticalMeshesArePerfect) {
  const Mesh a = make_sphere(0.3f, {0.2f, 1.0f, -0.1f}, 24, 48);
  eval::MetricOptions o;
  o.samples = 3000;
  o.iou_grid = 64;
  const auto m = eval::compare_meshes(a, a, o);
  EXPECT_LT(m.cd_mm, 1e-3);
  EXPECT_LT(m.cd_max_mm, 1e-2);
  EXPECT_GT(m.nc, 0.9999);
  EXPECT_DOUBLE_EQ(m.iou, 1.0);
  EXPECT_DOUBLE_EQ(m.bbox_iou, 1.0);
}

TEST(SurfaceMetrics, SeededAndReproducible) {
  const Mesh a = make_sphere(0.3f, Eigen::Vector3f::Zero(), 16, 32), b = make_box({-0.3f, -0.3f, -0.3f}, {0.3f, 0.3f, 0.3f});
  eval::MetricOptions o;
  o.samples = 1000;
  o.iou_grid = 32;
  const auto m1 = eval::compare_meshes(a, b, o), m2 = eval::compare_meshes(a, b, o);
  EXPECT_EQ(m1.cd_mm, m2.cd_mm);
  EXPECT_EQ(m1.cd_max_mm, m2.cd_max_mm);
  EXPECT_EQ(m1.nc, m2.nc);
  EXPECT_EQ(m1.iou, m2.iou);
  o.seed = 7;
  const auto m3 = eval::compare_meshes(a, b, o);
  EXPECT_NE(m1.cd_mm, m3.cd_mm);
  EXPECT_NEAR(m1.cd_mm, m3.cd_mm, 0.1 * m1.cd_mm);
}

TEST(SurfaceMetrics, HandMaskSelectsTheRightSamples) {
  // Left "hand" (x < 0) identical in both meshes; right one 50 mm bigger in the ground truth.
  const Mesh pred = test::concat(make_sphere(0.3f, {-1, 0, 0}, 24, 48), make_sphere(0.3f, {1, 0, 0}, 24, 48));
  const Mesh gt = test::concat(make_sphere(0.3f, {-1, 0, 0}, 24, 48), make_sphere(0.35f, {1, 0, 0}, 24, 48));
  MatX3f body(2, 3);
  body << -1, 0, 0, 1, 0, 0;
  const eval::SampleMask left = eval::nearest_vertex_mask(body, {true, false});
  const eval::SampleMask right = eval::nearest_vertex_mask(body, {false, true});
  EXPECT_TRUE(left(Eigen::Vector3f(-0.9f, 0.2f, 0)));
  EXPECT_FALSE(left(Eigen::Vector3f(0.1f, 0, 0)));
  eval::MetricOptions o;
  o.samples = 4000;
  o.iou_grid = 64;
  const auto all = eval::compare_meshes(pred, gt, o);
  const auto l = eval::compare_meshes(pred, gt, o, &left);
  const auto rr = eval::compare_meshes(pred, gt, o, &right);
  EXPECT_LT(l.cd_mm, 1e-3);
  EXPECT_DOUBLE_EQ(l.iou, 1.0);
  EXPECT_NEAR(rr.cd_mm, 50.0, 1.5);
  EXPECT_NEAR(rr.iou, std::pow(0.3 / 0.35, 3), 0.02);
  EXPECT_GT(all.cd_mm, l.cd_mm);
  EXPECT_LT(all.cd_mm, rr.cd_mm);
  // Area-weighted: half of pred's samples are on each sphere; gt's split 0.3^2 : 0.35^2.
  EXPECT_NEAR(l.pred_samples, 2000, 150);
  EXPECT_EQ(l.pred_samples + rr.pred_samples, 4000);
  EXPECT_NEAR(l.gt_samples, 4000 * 0.09 / (0.09 + 0.1225), 150);
  EXPECT_EQ(l.gt_samples + rr.gt_samples, 4000);
}

TEST(MeshChecks, DetachedPiecesCountsWhatIsNotTheLargestPieceInTheRegion) {
  // A body (big sphere at the origin), one small piece beside it in the "hand" region (x > 0.5)
  // and two in the other region; the body itself straddles both and never counts.
  Mesh m = test::concat(make_sphere(0.5f, {0, 0, 0}), make_sphere(0.02f, {0.8f, 0, 0}, 8, 16));
  m = test::concat(m, make_sphere(0.02f, {-0.8f, 0, 0}, 8, 16));
  m = test::concat(m, make_sphere(0.03f, {-0.9f, 0.3f, 0}, 8, 16));
  const eval::SampleMask hand = [](const Eigen::Vector3f& p) { return p.x() > 0.5f; };
  const eval::SampleMask body = [](const Eigen::Vector3f& p) { return p.x() <= 0.5f; };
  EXPECT_EQ(mesh::detached_pieces(m), 3);
  EXPECT_EQ(mesh::detached_pieces(m, hand), 1);
  EXPECT_EQ(mesh::detached_pieces(m, body), 2);
  EXPECT_EQ(mesh::detached_pieces(make_sphere(0.5f)), 0);
  EXPECT_EQ(mesh::detached_pieces(Mesh{}), 0);
}

TEST(SurfaceMetrics, BadInputsGiveClearErrors) {
  Mesh empty;
  empty.vertices.resize(3, 3);
  empty.vertices.setZero();
  const Mesh a = make_box({0, 0, 0}, {1, 1, 1});
  try {
    eval::compare_meshes(empty, a, {});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("predicted mesh has no faces"), std::string::npos) << e.what();
  }
  MatX3f body(1, 3);
  body << 0, 0, 0;
  EXPECT_THROW(eval::nearest_vertex_mask(body, {true, false}), Error);
  const eval::SampleMask none = eval::nearest_vertex_mask(body, {false});
  EXPECT_THROW(eval::compare_meshes(a, a, {}, &none), Error);
}
