// The kinematic chain of a skinned body model: parents from kintree_table, and the per-joint
// global and rest-relative transforms (SMPLX.md steps 6 and 7).
#pragma once
#include <torch/types.h>

#include <string>
#include <vector>

namespace spa::body {

// Parents from row 0 of a kintree_table ([2,J] as int64 values). The root may be stored as -1 or
// as 0xFFFFFFFF (uint32 files); it becomes -1. Requires exactly one root at index 0, row 1 equal
// to 0..J-1 and parents[j] < j (the order the chain is evaluated in). Errors name `source`.
std::vector<int> parents_from_kintree(const std::vector<int64_t>& table, int64_t num_joints,
                                      const std::string& source);

// Joints grouped by depth in the tree (level 0 = {root}); every joint's parent is in an earlier
// level, so one level can be composed in a single batched matmul.
std::vector<std::vector<int64_t>> joint_levels(const std::vector<int>& parents);

struct ChainResult {
  torch::Tensor posed_joints;  // [B,J,3] G_j translation
  torch::Tensor A;             // [B,J,4,4] rest-relative transforms [R^g_j | t^g_j - R^g_j J_j]
};

// G_0 = [R_0 | J_0], G_j = G_parent(j) [R_j | J_j - J_parent(j)] (SMPLX.md step 6).
// rot_mats: [B,J,3,3] local rotations; joints: [B,J,3] rest joints. Differentiable in both.
ChainResult batch_rigid_transform(const torch::Tensor& rot_mats, const torch::Tensor& joints,
                                  const std::vector<int>& parents);

}  // namespace spa::body
