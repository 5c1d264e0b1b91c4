#include "spa/nn/delta_net.h"

#include <cmath>

#include "spa/core/error.h"

namespace spa::nn {

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_DELTA_NET_FIELDS(X)                                                                \
  X(width) X(depth) X(input_scale) X(frequencies) X(skip_layers) X(cond_layers) X(cond_in_dim) \
  X(cond_dim) X(weight_norm) X(rotation) X(output_init_scale)

DeltaNetOptions DeltaNetOptions::from_json(const Json& j) { return from_json(j, DeltaNetOptions{}); }

DeltaNetOptions DeltaNetOptions::from_json(const Json& j, const DeltaNetOptions& d) {
  check_json_keys(j, SPA_JSON_KEYS(SPA_DELTA_NET_FIELDS), "delta_net options");
  DeltaNetOptions o = d;
  SPA_JSON_READ(SPA_DELTA_NET_FIELDS, j, o, "delta_net options");
  SPA_CHECK(o.output_init_scale > 0, "delta_net options: key 'output_init_scale' must be > 0, got {}", o.output_init_scale);
  SPA_CHECK(o.rotation == "axis_angle" || o.rotation == "euler",
            "delta_net options: key 'rotation' must be \"axis_angle\" or \"euler\", got \"{}\"", o.rotation);
  return o;
}

Json DeltaNetOptions::to_json() const {
  Json j = Json::object();
  SPA_JSON_WRITE(SPA_DELTA_NET_FIELDS, *this, j);
  return j;
}

MlpOptions DeltaNetOptions::mlp_options() const {
  MlpOptions m;
  m.in_dim = 3;
  m.out_dim = 6;  // offset (3) + rotation (3)
  m.width = width;
  m.depth = depth;
  m.input_scale = input_scale;
  m.frequencies = frequencies;
  m.skip_layers = skip_layers;
  m.weight_norm = weight_norm;
  if (cond_in_dim > 0) {
    m.cond_layers = cond_layers;
    m.cond_dim = cond_dim;
  }
  return m;
}

torch::Tensor delta_condition(const torch::Tensor& body_pose, const torch::Tensor& expression) {
  SPA_CHECK(body_pose.dim() == 2 && body_pose.size(1) == 63, "delta_condition: body_pose must be [B,63], got {}",
            c10::str(body_pose.sizes()));
  SPA_CHECK(expression.dim() == 2 && expression.size(0) == body_pose.size(0),
            "delta_condition: expression must be [B,ne] with B = {}, got {}", body_pose.size(0), c10::str(expression.sizes()));
  return torch::cat({body_pose / M_PI, expression.to(body_pose.dtype())}, 1);  // (ref): pose / pi
}

DeltaNetImpl::DeltaNetImpl(const DeltaNetOptions& o) : options_(o) {
  if (o.cond_in_dim > 0) {
    SPA_CHECK(o.cond_dim > 0, "DeltaNet: cond_dim must be > 0 when cond_in_dim = {}", o.cond_in_dim);
    cond_encoder_ = register_module("cond_encoder", torch::nn::Linear(o.cond_in_dim, o.cond_dim));
  }
  mlp_ = register_module("mlp", Mlp(o.mlp_options()));
  if (o.output_init_scale != 1.0) {
    // The output layer is the last "linK" module; its gain (weight norm) or weight, and its bias.
    const std::string last = "lin" + std::to_string(o.depth) + ".";
    torch::NoGradGuard no_grad;
    int scaled = 0;
    for (auto& kv : mlp_->named_parameters()) {
      const std::string& name = kv.key();
      if (name.rfind(last, 0) != 0 || name == last + "weight_v") continue;
      kv.value().mul_(o.output_init_scale);
      ++scaled;
    }
    SPA_CHECK(scaled >= 2, "DeltaNet: output layer '{}' not found (internal)", last);
  }
}

DeltaOutput DeltaNetImpl::forward(const torch::Tensor& x, const torch::Tensor& cond) {
  SPA_CHECK(x.dim() == 3 && x.size(2) == 3, "DeltaNet: x must be [B,N,3], got {}", c10::str(x.sizes()));
  torch::Tensor c;
  if (options_.cond_in_dim > 0) {
    SPA_CHECK(cond.defined() && cond.dim() == 2 && cond.size(0) == x.size(0) && cond.size(1) == options_.cond_in_dim,
              "DeltaNet: cond must be [B,{}] = [{},{}], got {}", options_.cond_in_dim, x.size(0), options_.cond_in_dim,
              cond.defined() ? c10::str(cond.sizes()) : std::string("undefined"));
    c = cond_encoder_->forward(cond);  // [B,16]
  }
  auto out = mlp_->forward(x, c);  // [B,N,6]
  return {out.narrow(-1, 0, 3), out.narrow(-1, 3, 3)};
}

}  // namespace spa::nn
