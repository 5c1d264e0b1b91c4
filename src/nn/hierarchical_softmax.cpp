#include "spa/nn/hierarchical_softmax.h"

#include "spa/core/error.h"

namespace spa::nn {

HierarchicalSoftmax::HierarchicalSoftmax(const std::vector<int>& parents) : parents_(parents) {
  const int J = static_cast<int>(parents.size());
  SPA_CHECK(J >= 1, "HierarchicalSoftmax: empty parent table");
  children_.assign(J, {});
  int roots = 0;
  for (int j = 0; j < J; ++j) {
    const int p = parents[j];
    if (p < 0) {
      root_ = j;
      ++roots;
      continue;
    }
    SPA_CHECK(p < J && p != j, "HierarchicalSoftmax: parents[{}] = {} is not a joint in [0, {})", j, p, J);
    children_[p].push_back(j);
  }
  SPA_CHECK(roots == 1, "HierarchicalSoftmax: the parent table needs exactly one root (-1), found {}", roots);
  // Ancestor matrix: walk each joint's chain to the root (also rejects cycles).
  auto A = torch::zeros({J, J}, torch::kFloat32);
  auto acc = A.accessor<float, 2>();
  for (int j = 0; j < J; ++j) {
    int a = j, steps = 0;
    while (a != root_) {
      acc[a][j] = 1.0f;
      a = parents[a];
      SPA_CHECK(a >= 0 && ++steps <= J, "HierarchicalSoftmax: joint {} does not reach the root (cycle?)", j);
    }
  }
  ancestors_ = A;
  // Gates: a single child's own logit; the root's own logit; extra logits J, J+1, ... for the
  // other joints with several children, in joint order (SNARF: x[24] for SMPL's spine3).
  gate_.assign(J, -1);
  int extra = J;
  for (int j = 0; j < J; ++j) {
    if (children_[j].empty()) continue;
    if (children_[j].size() == 1)
      gate_[j] = children_[j][0];
    else
      gate_[j] = (j == root_) ? j : extra++;
  }
  num_logits_ = extra;
}

torch::Tensor HierarchicalSoftmax::forward(const torch::Tensor& logits) const {
  const int J = num_joints();
  SPA_CHECK(logits.dim() >= 1 && logits.size(-1) == num_logits_,
            "HierarchicalSoftmax: expected {} logits in the last dimension, got {}", num_logits_,
            logits.dim() ? logits.size(-1) : 0);
  const auto dev = logits.device();
  // log of the branch factor b_j of each non-root joint (mass its parent hands to it), in
  // joint order: single child sigmoid(z_j); siblings sigmoid(z_gate) softmax(z_C)_j.
  std::vector<int64_t> order;  // joint id of each column of `pieces`
  std::vector<torch::Tensor> pieces;
  std::vector<int64_t> single;
  for (int j = 0; j < J; ++j)
    if (j != root_ && children_[parents_[j]].size() == 1) single.push_back(j);
  auto opts = torch::TensorOptions().dtype(torch::kInt64).device(dev);
  if (!single.empty()) {
    pieces.push_back(torch::log_sigmoid(logits.index_select(-1, torch::tensor(single, opts))));
    order.insert(order.end(), single.begin(), single.end());
  }
  for (int p = 0; p < J; ++p) {
    if (children_[p].size() < 2) continue;
    std::vector<int64_t> c(children_[p].begin(), children_[p].end());
    auto gate = torch::log_sigmoid(logits.narrow(-1, gate_[p], 1));                       // [...,1]
    pieces.push_back(gate + torch::log_softmax(logits.index_select(-1, torch::tensor(c, opts)), -1));  // [...,|C|]
    order.insert(order.end(), c.begin(), c.end());
  }
  pieces.push_back(torch::zeros_like(logits.narrow(-1, 0, 1)));  // the root: b = 1
  order.push_back(root_);
  std::vector<int64_t> inverse(J);
  for (int64_t col = 0; col < J; ++col) inverse[order[col]] = col;
  auto log_b = torch::cat(pieces, -1).index_select(-1, torch::tensor(inverse, opts));  // [...,J]
  // log of what each joint keeps: 1 - sigmoid(z_gate) for inner joints, 1 for leaves.
  std::vector<int64_t> gate_idx(J);
  std::vector<float> inner(J);
  for (int j = 0; j < J; ++j) {
    gate_idx[j] = gate_[j] < 0 ? 0 : gate_[j];
    inner[j] = gate_[j] < 0 ? 0.0f : 1.0f;
  }
  auto keep_mask = torch::tensor(inner, torch::TensorOptions().dtype(logits.dtype()).device(dev));
  auto log_s = torch::log_sigmoid(-logits.index_select(-1, torch::tensor(gate_idx, opts))) * keep_mask;  // [...,J]
  // p_j = keep_j * prod of b over the path root -> j: one matmul with the ancestor matrix.
  auto A = ancestors_.to(dev, logits.scalar_type());
  return torch::exp(log_s + torch::matmul(log_b, A));
}

}  // namespace spa::nn
