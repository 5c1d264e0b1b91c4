#include "spa/nn/lbs_net.h"

#include "spa/core/error.h"

namespace spa::nn {

LbsNetOptions LbsNetOptions::from_json(const Json& j) { return from_json(j, LbsNetOptions{}); }

LbsNetOptions LbsNetOptions::from_json(const Json& j, const LbsNetOptions& d) {
  check_json_keys(j, {"width", "depth", "input_scale", "frequencies", "skip_layers", "weight_norm", "soft_blend"},
                  "lbs_net options");
  LbsNetOptions o = d;
  o.width = json_get(j, "width", d.width);
  o.depth = json_get(j, "depth", d.depth);
  o.input_scale = json_get(j, "input_scale", d.input_scale);
  o.frequencies = json_get(j, "frequencies", d.frequencies);
  o.skip_layers = json_get(j, "skip_layers", d.skip_layers);
  o.weight_norm = json_get(j, "weight_norm", d.weight_norm);
  o.soft_blend = json_get(j, "soft_blend", d.soft_blend);
  return o;
}

Json LbsNetOptions::to_json() const {
  return Json{{"width", width},         {"depth", depth},
              {"input_scale", input_scale}, {"frequencies", frequencies},
              {"skip_layers", skip_layers}, {"weight_norm", weight_norm},
              {"soft_blend", soft_blend}};
}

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
