#include "spa/nn/lbs_net.h"

#include "spa/core/error.h"

namespace spa::nn {

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_LBS_NET_FIELDS(X)                                                                 \
  X(width) X(depth) X(input_scale) X(frequencies) X(skip_layers) X(weight_norm) X(soft_blend)

SPA_JSON_OPTIONS(LbsNetOptions, SPA_LBS_NET_FIELDS, "lbs_net options")

LbsNetImpl::LbsNetImpl(const LbsNetOptions& o, const std::vector<int>& parents) : options_(o), softmax_(parents) {
  MlpOptions m;
  m.in_dim = 3;
  m.out_dim = softmax_.num_logits();  // 59 for SMPL-X: 55 joints + 4 gates
  m.width = o.width;
  m.depth = o.depth;
  m.input_scale = o.input_scale;
  m.frequencies = o.frequencies;
  m.skip_layers = o.skip_layers;
  m.weight_norm = o.weight_norm;
  mlp_ = register_module("mlp", Mlp(m));
}

torch::Tensor LbsNetImpl::forward_logits(const torch::Tensor& x) {
  SPA_CHECK(x.dim() == 3 && x.size(2) == 3, "LbsNet: x must be [B,N,3], got {}", c10::str(x.sizes()));
  return mlp_->forward(x) * options_.soft_blend;  // "soft blend" (ref) x 20
}

torch::Tensor LbsNetImpl::forward(const torch::Tensor& x) { return softmax_.forward(forward_logits(x)); }

}  // namespace spa::nn
