#include <gtest/gtest.h>

#include <cmath>

#include "spa/synth/pose_sequence.h"

namespace spa::synth {
namespace {

double body_distance(const PoseFrame& a, const PoseFrame& b) {
  double d = 0;
  for (size_t i = 0; i < a.body_pose.size(); ++i) d += std::pow(a.body_pose[i] - b.body_pose[i], 2);
  return std::sqrt(d);
}

TEST(PoseSequence, SmoothWithinLimitsAndDeterministic) {
  PoseSequenceOptions o;
  o.seed = 3;
  o.frames = 48;
  const auto seq = make_pose_sequence(o), again = make_pose_sequence(o);
  ASSERT_EQ(seq.size(), 48u);
  for (size_t f = 0; f < seq.size(); ++f) {
    EXPECT_EQ(seq[f].body_pose, again[f].body_pose);
    ASSERT_EQ(seq[f].expression.size(), 10u);
    // Knees never bend backwards; elbows only one way (body_pose index (j - 1) * 3).
    EXPECT_GE(seq[f].body_pose[(4 - 1) * 3], 0.0f);
    EXPECT_GE(seq[f].body_pose[(5 - 1) * 3], 0.0f);
    EXPECT_LE(seq[f].body_pose[(18 - 1) * 3 + 1], 0.0f);
    EXPECT_GE(seq[f].body_pose[(19 - 1) * 3 + 1], 0.0f);
    EXPECT_GE(seq[f].jaw_pose[0], 0.0f);
    for (float v : seq[f].body_pose) EXPECT_LE(std::abs(v), 2.31f);
    if (f > 0) EXPECT_LT(body_distance(seq[f], seq[f - 1]), 0.6) << "jump at frame " << f;
  }
  // Something moves: hands curl, the face and the body change over the take.
  double hand_range = 0, expr_range = 0;
  for (const auto& fr : seq) {
    hand_range = std::max(hand_range, static_cast<double>(std::abs(fr.left_hand_pose[2] - seq[0].left_hand_pose[2])));
    expr_range = std::max(expr_range, static_cast<double>(std::abs(fr.expression[0] - seq[0].expression[0])));
  }
  EXPECT_GT(hand_range, 0.05);
  EXPECT_GT(expr_range, 0.05);
  EXPECT_GT(body_distance(seq.front(), seq.back()) + body_distance(seq.front(), seq[24]), 0.2);
  o.seed = 4;
  EXPECT_NE(make_pose_sequence(o)[10].body_pose, seq[10].body_pose);
}

TEST(PoseSequence, TestTakesAreNotSeenInTraining) {
  std::vector<PoseFrame> train, test;
  for (int t = 0; t < 4; ++t) {
    PoseSequenceOptions o;
    o.seed = 11;
    o.take = t;
    auto s = make_pose_sequence(o);
    train.insert(train.end(), s.begin(), s.end());
  }
  for (int t = 0; t < 2; ++t) {
    PoseSequenceOptions o;
    o.seed = 11;
    o.take = t;
    o.test = true;
    auto s = make_pose_sequence(o);
    test.insert(test.end(), s.begin(), s.end());
  }
  double closest = 1e9;
  for (const auto& a : test)
    for (const auto& b : train) closest = std::min(closest, body_distance(a, b));
  EXPECT_GT(closest, 0.05) << "a test frame repeats a training pose";
}

TEST(PoseSequence, ZeroAmplitudeIsTheRelaxedPose) {
  PoseSequenceOptions o;
  o.amplitude = 0;
  o.frames = 3;
  const auto seq = make_pose_sequence(o);
  EXPECT_EQ(seq[0].body_pose, seq[2].body_pose);
  EXPECT_FLOAT_EQ(seq[0].body_pose[(16 - 1) * 3 + 2], -0.85f);  // left arm lowered
}

}  // namespace
}  // namespace spa::synth
