// A body model's kinematic tree as read from its kintree_table (LibTorch-free).
#pragma once
#include <cstdint>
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

}  // namespace spa::body
