// The kinematic chain of a skinned body model (parents: kintree.h): the per-joint global and
// rest-relative transforms (docs/METHOD.md section 12, steps 6 and 7).
#pragma once
#include <torch/types.h>

#include <vector>

#include "spa/body/kintree.h"

namespace spa::body {

struct ChainResult {
  torch::Tensor posed_joints;  // [B,J,3] G_j translation
  torch::Tensor A;             // [B,J,4,4] rest-relative transforms [R^g_j | t^g_j - R^g_j J_j]
};

// G_0 = [R_0 | J_0], G_j = G_parent(j) [R_j | J_j - J_parent(j)] (docs/METHOD.md section 12, step 6).
// rot_mats: [B,J,3,3] local rotations; joints: [B,J,3] rest joints. Differentiable in both.
ChainResult batch_rigid_transform(const torch::Tensor& rot_mats, const torch::Tensor& joints,
                                  const std::vector<int>& parents);

}  // namespace spa::body
