// Parents and tree levels from a kintree_table, without LibTorch (the `spa` front reads models too).
#include "spa/body/kintree.h"

#include "spa/core/error.h"

namespace spa::body {

std::vector<int> parents_from_kintree(const std::vector<int64_t>& table, int64_t num_joints,
                                      const std::string& source) {
  SPA_CHECK(static_cast<int64_t>(table.size()) == 2 * num_joints,
            "{}: key 'kintree_table' has {} values, expected 2 x {} joints", source, table.size(), num_joints);
  std::vector<int> parents(num_joints);
  for (int64_t j = 0; j < num_joints; ++j) {
    const int64_t p = table[j], id = table[num_joints + j];
    SPA_CHECK(id == j, "{}: key 'kintree_table' row 1 must be 0..{}, found {} at column {}", source,
              num_joints - 1, id, j);
    // The root is -1 in int files and 0xFFFFFFFF in the uint32 files of some releases.
    const bool root = p == -1 || p == 0xFFFFFFFFLL;
    if (j == 0) {
      SPA_CHECK(root, "{}: key 'kintree_table': joint 0 must be the root (-1 or 0xFFFFFFFF), found parent {}", source, p);
      parents[0] = -1;
      continue;
    }
    SPA_CHECK(!root, "{}: key 'kintree_table': joint {} is a second root; only joint 0 may be the root", source, j);
    SPA_CHECK(p >= 0 && p < j, "{}: key 'kintree_table': joint {} has parent {}, expected a joint in 0..{}", source, j,
              p, j - 1);
    parents[j] = static_cast<int>(p);
  }
  return parents;
}

std::vector<std::vector<int64_t>> joint_levels(const std::vector<int>& parents) {
  std::vector<int> depth(parents.size(), 0);
  std::vector<std::vector<int64_t>> levels;
  for (size_t j = 0; j < parents.size(); ++j) {
    depth[j] = parents[j] < 0 ? 0 : depth[parents[j]] + 1;
    if (static_cast<int>(levels.size()) <= depth[j]) levels.resize(depth[j] + 1);
    levels[depth[j]].push_back(static_cast<int64_t>(j));
  }
  return levels;
}

}  // namespace spa::body
