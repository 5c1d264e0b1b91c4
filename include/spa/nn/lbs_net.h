// LBSNet f_s (docs/METHOD.md section 3): skinning weights of a template point. 5 x 128 hidden layers on
// the encoded position, one logit per joint plus the tree's gates (59 for SMPL-X), multiplied by
// the soft-blend factor 20, then the hierarchical softmax. ~78 k parameters at the defaults.
#pragma once
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <vector>

#include "spa/core/json.h"
#include "spa/nn/hierarchical_softmax.h"
#include "spa/nn/mlp.h"

namespace spa::nn {

struct LbsNetOptions {
  int width = 128;
  int depth = 5;
  double input_scale = 5.0;
  int frequencies = 4;
  std::vector<int> skip_layers;
  bool weight_norm = true;
  double soft_blend = 20.0;

  // Missing keys keep the defaults; unknown keys and wrong types throw, naming the key.
  static LbsNetOptions from_json(const Json& j);
  static LbsNetOptions from_json(const Json& j, const LbsNetOptions& defaults);
  Json to_json() const;
};

class LbsNetImpl : public torch::nn::Module {
 public:
  // parents: the body model's parent table (55 joints for SMPL-X) that the softmax walks.
  LbsNetImpl(const LbsNetOptions& options, const std::vector<int>& parents);
  torch::Tensor forward(const torch::Tensor& x);         // [B,N,3] -> weights [B,N,J], rows sum to 1
  torch::Tensor forward_logits(const torch::Tensor& x);  // [B,N,3] -> soft-blended logits [B,N,L]
  const LbsNetOptions& options() const { return options_; }
  const HierarchicalSoftmax& softmax() const { return softmax_; }

 private:
  LbsNetOptions options_;
  HierarchicalSoftmax softmax_;
  Mlp mlp_{nullptr};
};
TORCH_MODULE(LbsNet);

}  // namespace spa::nn
