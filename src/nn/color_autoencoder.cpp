#include "spa/nn/color_autoencoder.h"

#include "spa/core/error.h"

namespace spa::nn {

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_COLOR_AE_FIELDS(X) X(width) X(depth) X(feature_dim) X(weight_norm)

SPA_JSON_OPTIONS(ColorAutoencoderOptions, SPA_COLOR_AE_FIELDS, "color_autoencoder options")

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
