#include "spa/nn/mlp.h"

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "spa/nn/positional_encoding.h"

namespace spa::nn {

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_MLP_FIELDS(X)                                                             \
  X(in_dim) X(out_dim) X(width) X(depth) X(input_scale) X(frequencies) X(skip_layers) \
  X(cond_layers) X(cond_dim) X(weight_norm) X(softplus_beta)

namespace {
bool contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }
}  // namespace

SPA_JSON_OPTIONS(MlpOptions, SPA_MLP_FIELDS, "mlp options")

MlpImpl::MlpImpl(const MlpOptions& o) : options_(o), enc_dim_(encoded_dim(o.in_dim, o.frequencies)) {
  SPA_CHECK(o.in_dim > 0 && o.out_dim > 0 && o.width > 0 && o.depth >= 0,
            "Mlp: in_dim, out_dim, width must be > 0 and depth >= 0 (got {}, {}, {}, {})", o.in_dim, o.out_dim,
            o.width, o.depth);
  SPA_CHECK(o.cond_layers.empty() || o.cond_dim > 0, "Mlp: cond_layers given but cond_dim = {}", o.cond_dim);
  const int L = o.depth + 1;  // linear layers
  for (int l : o.skip_layers)
    SPA_CHECK(l >= 1 && l < L, "Mlp: skip layer {} out of range [1, {}]", l, L - 1);
  for (int l : o.cond_layers) SPA_CHECK(l >= 0 && l < L, "Mlp: condition layer {} out of range [0, {}]", l, L - 1);
  // dims as in SNARF's ImplicitNetwork: [enc, width x depth, out]; the layer feeding a skip layer
  // outputs width - enc so that [x, encoded input] is width wide again.
  std::vector<int> dims(L + 1, o.width);
  dims[0] = enc_dim_;
  dims[L] = o.out_dim;
  for (int l = 0; l < L; ++l) {
    int out = contains(o.skip_layers, l + 1) ? dims[l + 1] - enc_dim_ : dims[l + 1];
    SPA_CHECK(out > 0, "Mlp: width {} is too small for a skip of {} encoded dims", o.width, enc_dim_);
    // A skip layer's input, (width - enc) + enc, is dims[l] as well.
    const int in = dims[l] + (contains(o.cond_layers, l) ? o.cond_dim : 0);
    layers_.push_back(register_module("lin" + std::to_string(l), WnLinear(in, out, o.weight_norm)));
  }
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x, const torch::Tensor& cond_in) {
  const auto& o = options_;
  SPA_CHECK(x.size(-1) == o.in_dim, "Mlp: input has {} features, expected {}", x.size(-1), o.in_dim);
  torch::Tensor cond = cond_in;
  if (!o.cond_layers.empty()) {
    SPA_CHECK(cond.defined(), "Mlp: this network is conditioned (cond_dim {}) but no condition was given", o.cond_dim);
    SPA_CHECK(cond.size(-1) == o.cond_dim, "Mlp: condition has {} features, expected {}", cond.size(-1), o.cond_dim);
    if (cond.dim() == x.dim() - 1) cond = cond.unsqueeze(-2);  // [B,C] for x [B,N,D]: broadcast over N
    std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
    shape.back() = o.cond_dim;
    cond = cond.expand(shape);
  }
  auto enc = positional_encoding(o.input_scale == 1.0 ? x : x * o.input_scale, o.frequencies);
  auto h = enc;
  const double inv_sqrt2 = 1.0 / std::sqrt(2.0);
  const int L = static_cast<int>(layers_.size());
  for (int l = 0; l < L; ++l) {
    if (contains(o.cond_layers, l)) h = torch::cat({h, cond}, -1);
    if (contains(o.skip_layers, l)) h = torch::cat({h, enc}, -1) * inv_sqrt2;
    h = layers_[l]->forward(h);
    if (l < L - 1) h = torch::softplus(h, o.softplus_beta, 20.0);
  }
  return h;
}

int64_t count_parameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace spa::nn
