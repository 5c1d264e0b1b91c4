// Pose novelty (body/pose_distance.h): the mean geodesic angle over the body joints, with expected
// values stated from the rotations themselves.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "spa/body/pose_distance.h"
#include "spa/core/error.h"

namespace spa::test {
namespace {

constexpr int64_t kJoints = 21;

// A body pose [1,63] that is zero except joint j's axis-angle.
torch::Tensor pose_with(int64_t j, float x, float y, float z) {
  auto p = torch::zeros({1, 3 * kJoints});
  p[0][3 * j] = x;
  p[0][3 * j + 1] = y;
  p[0][3 * j + 2] = z;
  return p;
}

TEST(PoseDistance, MeanGeodesicAngleOverTheBodyJoints) {
  const auto zero = torch::zeros({1, 3 * kJoints});
  EXPECT_NEAR(body::body_pose_distance(zero, zero).item<double>(), 0.0, 1e-6);
  // One knee bent by 90 degrees, the other 20 joints equal: (pi/2) / 21.
  const auto knee = pose_with(4, static_cast<float>(M_PI / 2), 0, 0);
  EXPECT_NEAR(body::body_pose_distance(knee, zero).item<double>(), M_PI / 2 / kJoints, 1e-5);
  EXPECT_NEAR(body::body_pose_distance(zero, knee).item<double>(), M_PI / 2 / kJoints, 1e-5);
  // 0.3 and 0.5 rad about the same axis: 0.2 rad apart; about perpendicular axes: the angle of
  // Rz(0.3)^T Rx(0.4), acos((cos 0.3 + cos 0.4 + cos 0.3 cos 0.4 - 1) / 2).
  EXPECT_NEAR(body::body_pose_distance(pose_with(7, 0, 0, 0.3f), pose_with(7, 0, 0, 0.5f)).item<double>(), 0.2 / kJoints,
              1e-5);
  const double c3 = std::cos(0.3), c4 = std::cos(0.4);
  EXPECT_NEAR(body::body_pose_distance(pose_with(7, 0, 0, 0.3f), pose_with(7, 0.4f, 0, 0)).item<double>(),
              std::acos((c3 + c4 + c3 * c4 - 1) / 2) / kJoints, 1e-5);
  // The same rotation written two ways (2 pi - 0.1 about +x is -0.1 about +x): distance 0, where a
  // plain difference of axis-angle vectors would say 2 pi.
  EXPECT_NEAR(body::body_pose_distance(pose_with(2, static_cast<float>(2 * M_PI - 0.1), 0, 0), pose_with(2, -0.1f, 0, 0))
                  .item<double>(),
              0.0, 1e-5);
}

TEST(PoseDistance, NearestPoseIsTheClosestOfTheSetAndShapesAreChecked) {
  const auto refs = torch::cat({pose_with(4, 1.0f, 0, 0), pose_with(4, 0.2f, 0, 0), pose_with(9, 0, 0.5f, 0)});
  const auto queries = torch::cat({pose_with(4, 0.25f, 0, 0), pose_with(9, 0, 0.5f, 0)});
  const auto d = body::nearest_pose_distance(queries, refs);
  ASSERT_EQ(d.sizes(), torch::IntArrayRef({2}));
  EXPECT_NEAR(d[0].item<double>(), 0.05 / kJoints, 1e-5);
  EXPECT_NEAR(d[1].item<double>(), 0.0, 1e-5);
  EXPECT_EQ(body::body_pose_distance(queries, refs).sizes(), torch::IntArrayRef({2, 3}));
  EXPECT_THROW(body::body_pose_distance(torch::zeros({1, 63}), torch::zeros({1, 60})), Error);
  EXPECT_THROW(body::body_pose_distance(torch::zeros({1, 64}), torch::zeros({1, 64})), Error);
  EXPECT_THROW(body::nearest_pose_distance(torch::zeros({1, 63}), torch::zeros({0, 63})), Error);
}

}  // namespace
}  // namespace spa::test
