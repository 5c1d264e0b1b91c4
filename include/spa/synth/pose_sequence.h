// Smooth, plausible SMPL-X pose sequences for synthetic subjects (docs/METHOD.md section 11): each
// take blends pose archetypes (walk, arm raise, squat, reach, jumping jack) driven by a cycle
// phase, adds low-frequency sinusoids per joint, grasp-like finger curls, jaw motion, gaze and
// expression, and clamps to joint limits. Randomised per take from the seed; test takes use
// other archetype mixtures and phases, so their poses are not seen in training.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

namespace spa::synth {

// One frame in SMPL-X joint order (docs/METHOD.md section 12): axis-angle per joint.
struct PoseFrame {
  std::array<float, 3> global_orient{}, transl{};
  std::array<float, 63> body_pose{};  // joints 1..21
  std::array<float, 3> jaw_pose{}, leye_pose{}, reye_pose{};
  // ABSOLUTE finger rotations (flat-hand convention, joints 25..39 / 40..54); subtract the
  // model's hands_mean to get the X-Humans convention.
  std::array<float, 45> left_hand_pose{}, right_hand_pose{};
  std::vector<float> expression;  // [num_expression]
};

struct PoseSequenceOptions {
  uint64_t seed = 0;
  bool test = false;   // a held-out take (different archetype mixtures and random streams)
  int take = 0;        // take index within its split
  int frames = 24;
  double fps = 30;
  int num_expression = 10;
  double amplitude = 1.0;  // scales every motion (0 = the relaxed A-pose)
};

// frames x PoseFrame. transl is the root motion in the horizontal plane (y = 0); callers set the
// height so the feet touch the ground (make_subject does this with the posed body).
std::vector<PoseFrame> make_pose_sequence(const PoseSequenceOptions& options);

}  // namespace spa::synth
