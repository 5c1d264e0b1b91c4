#include "spa/nn/weight_norm_linear.h"

#include <torch/nn/functional/linear.h>

#include "spa/core/error.h"

namespace spa::nn {

WnLinearImpl::WnLinearImpl(int64_t in_features, int64_t out_features, bool weight_norm)
    : in_(in_features), out_(out_features), weight_norm_(weight_norm) {
  SPA_CHECK(in_features > 0 && out_features > 0, "WnLinear: sizes must be positive, got {} -> {}", in_features,
            out_features);
  // PyTorch's nn.Linear default: kaiming_uniform(a = sqrt 5) = U(-1/sqrt(in), 1/sqrt(in)), same bound for the bias.
  const double bound = 1.0 / std::sqrt(static_cast<double>(in_features));
  torch::NoGradGuard no_grad;
  auto v = torch::empty({out_features, in_features}).uniform_(-bound, bound);
  if (weight_norm_) {
    v_ = register_parameter("weight_v", v);
    g_ = register_parameter("weight_g", v.norm(2, {1}, /*keepdim=*/true).clone());
  } else {
    w_ = register_parameter("weight", v);
  }
  bias_ = register_parameter("bias", torch::empty({out_features}).uniform_(-bound, bound));
}

torch::Tensor WnLinearImpl::weight() const {
  if (!weight_norm_) return w_;
  return v_ * (g_ / v_.norm(2, {1}, /*keepdim=*/true));  // w = g v / ||v|| per output row
}

torch::Tensor WnLinearImpl::forward(const torch::Tensor& x) {
  SPA_CHECK(x.size(-1) == in_, "WnLinear: input has {} features, expected {}", x.size(-1), in_);
  return torch::nn::functional::linear(x, weight(), bias_);
}

}  // namespace spa::nn
