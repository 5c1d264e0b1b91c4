// The 8 semantic body parts of the paper (docs/METHOD.md section 12, "The 8 semantic parts"): part(v) = argmax over
// parts of the summed LBS weights of that part's joints.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/types.h"

namespace spa::body {

constexpr int kNumParts = 8;
constexpr int kNumSmplxJoints = 55;

// "head", "body", "left_arm", "right_arm", "left_hand", "right_hand", "left_leg", "right_leg".
const char* part_name(int part);
// Part id 0..7 of SMPL-X joint j (0..54); throws for other j.
int part_of_joint(int j);
// "head,left_hand" -> {0, 4}; an unknown name throws listing the valid ones.
std::vector<int> parse_part_names(const std::string& csv);
// weights: [V,55] LBS weights -> [V] part ids (ties go to the lower part id).
std::vector<int> vertex_parts_from_weights(const MatXf& weights);
// Vertices of parts 4 and 5 (left and right hand).
std::vector<int> hand_vertex_ids(const std::vector<int>& vertex_parts);
// Face vertices of a model: the summed weight [V,55] of head, jaw and eyes (joints 15, 22, 23,
// 24) is at least 0.5 and the rest vertex lies in front of the head joint (z > head_z = J_15.z).
std::vector<int> face_vertex_ids(const MatXf& weights, const MatX3f& v_template, float head_z);
// A distinct display colour per part (RGB), for --color-parts and label renders.
std::array<uint8_t, 3> part_color(int part);

// SMPL-X joint names (docs/METHOD.md section 12, "Joints"), e.g. joint_name(20) = "left_wrist".
const char* joint_name(int j);
// The mirror joint (left <-> right; centre joints map to themselves), for symmetry checks.
int mirror_joint(int j);

}  // namespace spa::body
