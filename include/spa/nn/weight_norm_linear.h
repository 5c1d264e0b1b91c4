// Linear layer with weight normalisation as a parametrisation (Salimans & Kingma; PyTorch's
// weight_norm with dim = 0): w = g * v / ||v|| per output row. The stored parameters are
// weight_v [out,in], weight_g [out,1] and bias [out], the names torch.nn.utils.weight_norm uses.
#pragma once
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

namespace spa::nn {

class WnLinearImpl : public torch::nn::Module {
 public:
  // PyTorch-default init (uniform +-1/sqrt(in) for v and the bias), g = ||v|| so that w = v
  // at the start. weight_norm = false stores a plain `weight` [out,in] instead.
  WnLinearImpl(int64_t in_features, int64_t out_features, bool weight_norm = true);
  torch::Tensor forward(const torch::Tensor& x);  // [...,in] -> [...,out]
  torch::Tensor weight() const;                   // the effective [out,in] weight

 private:
  int64_t in_, out_;
  bool weight_norm_;
  torch::Tensor v_, g_, w_, bias_;
};
TORCH_MODULE(WnLinear);

}  // namespace spa::nn
