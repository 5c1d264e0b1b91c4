#include "spa/nn/color_autoencoder.h"

#include "spa/core/error.h"

namespace spa::nn {

ColorAutoencoderOptions ColorAutoencoderOptions::from_json(const Json& j) { return from_json(j, ColorAutoencoderOptions{}); }

ColorAutoencoderOptions ColorAutoencoderOptions::from_json(const Json& j, const ColorAutoencoderOptions& d) {
  check_json_keys(j, {"width", "depth", "feature_dim", "weight_norm"}, "color_autoencoder options");
  ColorAutoencoderOptions o = d;
  o.width = json_get(j, "width", d.width);
  o.depth = json_get(j, "depth", d.depth);
  o.feature_dim = json_get(j, "feature_dim", d.feature_dim);
  o.weight_norm = json_get(j, "weight_norm", d.weight_norm);
  return o;
}

Json ColorAutoencoderOptions::to_json() const {
  return Json{{"width", width}, {"depth", depth}, {"feature_dim", feature_dim}, {"weight_norm", weight_norm}};
}

namespace {
MlpOptions color_mlp(const ColorAutoencoderOptions& o, int in, int out) {
  MlpOptions m;
  m.in_dim = in;
  m.out_dim = out;
  m.width = o.width;
  m.depth = o.depth;
  m.weight_norm = o.weight_norm;
  return m;  // no input scale, no positional encoding, no skip ((ref))
}
}  // namespace

ColorEncoderImpl::ColorEncoderImpl(const ColorAutoencoderOptions& o) {
  mlp_ = register_module("mlp", Mlp(color_mlp(o, 3, o.feature_dim)));
}

torch::Tensor ColorEncoderImpl::forward(const torch::Tensor& rgb) { return mlp_->forward(rgb); }

ColorDecoderImpl::ColorDecoderImpl(const ColorAutoencoderOptions& o) {
  mlp_ = register_module("mlp", Mlp(color_mlp(o, o.feature_dim, 3)));
}

torch::Tensor ColorDecoderImpl::forward(const torch::Tensor& f) { return torch::sigmoid(mlp_->forward(f)); }

}  // namespace spa::nn
