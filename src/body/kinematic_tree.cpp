#include "spa/body/kinematic_tree.h"

#include <torch/torch.h>

#include "spa/core/error.h"

namespace spa::body {

namespace F = torch::indexing;

ChainResult batch_rigid_transform(const torch::Tensor& rot_mats, const torch::Tensor& joints,
                                  const std::vector<int>& parents) {
  const int64_t B = rot_mats.size(0), J = rot_mats.size(1);
  SPA_CHECK(static_cast<int64_t>(parents.size()) == J && joints.size(1) == J,
            "batch_rigid_transform: {} rotations, {} joints, {} parents", J, joints.size(1), parents.size());
  std::vector<int64_t> par(J);
  for (int64_t j = 0; j < J; ++j) par[j] = parents[j] < 0 ? 0 : parents[j];
  auto opts_i = torch::TensorOptions().dtype(torch::kLong).device(joints.device());
  auto par_t = torch::tensor(par, torch::kLong).to(joints.device());
  // Joint offsets from the parent; the root keeps its absolute position.
  auto rel = joints - joints.index_select(1, par_t);                            // [B,J,3]
  rel = torch::cat({joints.index({F::Slice(), F::Slice(0, 1)}), rel.index({F::Slice(), F::Slice(1)})}, 1);
  auto bottom = torch::tensor({0.0, 0.0, 0.0, 1.0}, joints.options()).expand({B, J, 1, 4});
  auto local = torch::cat({torch::cat({rot_mats, rel.unsqueeze(-1)}, -1), bottom}, -2);  // [B,J,4,4]
  // Compose level by level: one batched matmul per tree depth instead of one per joint.
  auto G = local;
  const auto levels = joint_levels(parents);
  for (size_t l = 1; l < levels.size(); ++l) {
    std::vector<int64_t> lp;
    for (int64_t j : levels[l]) lp.push_back(parents[j]);
    auto idx = torch::tensor(levels[l], opts_i.device(torch::kCPU)).to(joints.device());
    auto pidx = torch::tensor(lp, opts_i.device(torch::kCPU)).to(joints.device());
    auto g = torch::matmul(G.index_select(1, pidx), local.index_select(1, idx));  // [B,n,4,4]
    G = G.index_copy(1, idx, g);
  }
  ChainResult out;
  auto R = G.index({F::Ellipsis, F::Slice(0, 3), F::Slice(0, 3)});  // [B,J,3,3]
  auto t = G.index({F::Ellipsis, F::Slice(0, 3), 3});               // [B,J,3]
  out.posed_joints = t;
  // docs/METHOD.md section 12, step 7: A_j = [R^g_j | t^g_j - R^g_j J_j], so A_j maps a rest point to its posed place.
  auto t_rest = t - torch::matmul(R, joints.unsqueeze(-1)).squeeze(-1);
  out.A = torch::cat({torch::cat({R, t_rest.unsqueeze(-1)}, -1), bottom}, -2);
  return out;
}

}  // namespace spa::body
