// Hierarchical softmax over a kinematic tree (SNARF, extended to SMPL-X by X-Avatar; docs/METHOD.md
// section 3). Probability mass flows from the root down the tree: a joint j with one child c
// keeps p_j (1 - sigmoid(z_c)) and passes p_j sigmoid(z_c); a joint with children C and gate g
// passes p_j sigmoid(z_g) softmax(z_C) and keeps p_j (1 - sigmoid(z_g)). The root's gate is its
// own logit z_root; every other joint with several children gets an extra gate logit, numbered
// J, J+1, ... in increasing joint order. SMPL-X (55 joints): gates spine3, head, left wrist,
// right wrist -> 59 logits. SMPL (24 joints): spine3 only -> 25 logits, exactly SNARF's
// hand-unrolled version (its x[24] gates spine3 and x[0] the pelvis). Rows sum to 1.
#pragma once
#include <torch/types.h>

#include <vector>

namespace spa::nn {

class HierarchicalSoftmax {
 public:
  // parents[j] = parent of joint j, -1 for the single root (the body model's parent table).
  explicit HierarchicalSoftmax(const std::vector<int>& parents);
  // logits [...,L] (L = num_logits()) -> probabilities [...,J], differentiable. Evaluated in the
  // log domain (log-sigmoids and log-softmaxes summed along the path by one [J,J] matmul), so it
  // stays finite for the large logits of the soft blend (x 20).
  torch::Tensor forward(const torch::Tensor& logits) const;

  int num_joints() const { return static_cast<int>(parents_.size()); }
  int num_logits() const { return num_logits_; }
  const std::vector<int>& parents() const { return parents_; }
  // gate_logit(j): the logit index of joint j's gate (-1 for a leaf).
  int gate_logit(int j) const { return gate_[j]; }
  const std::vector<std::vector<int>>& children() const { return children_; }

 private:
  std::vector<int> parents_;
  std::vector<std::vector<int>> children_;
  std::vector<int> gate_;  // [J]
  int num_logits_ = 0;
  int root_ = 0;
  torch::Tensor ancestors_;  // [J,J] float: A[a][j] = 1 if a is j or an ancestor of j, a != root
};

}  // namespace spa::nn
