// The shared MLP block of docs/METHOD.md section 3, laid out like the authors' ImplicitNetwork (SNARF /
// X-Avatar): input scaled, positional encoding, `depth` hidden layers of `width` with
// Softplus(beta) between them, weight normalisation on every linear layer, a condition vector
// concatenated at the input of the `cond_layers`, and at each skip layer the encoded input
// concatenated and the sum divided by sqrt 2 (the layer before a skip outputs width - encoded
// dims so the concatenation has width columns, plus cond_dim where conditioned).
#pragma once
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <vector>

#include "spa/core/json.h"
#include "spa/nn/weight_norm_linear.h"

namespace spa::nn {

struct MlpOptions {
  int in_dim = 3;
  int out_dim = 6;
  int width = 512;
  int depth = 8;              // hidden layers; depth + 1 linear layers in all
  double input_scale = 1.0;   // x is multiplied by this before the encoding ((ref) 5 for positions)
  int frequencies = 0;        // positional-encoding octaves (0 = raw input)
  std::vector<int> skip_layers;  // linear layer indices that receive the encoded input (+ / sqrt 2)
  std::vector<int> cond_layers;  // linear layer indices that receive the condition vector
  int cond_dim = 0;
  bool weight_norm = true;
  double softplus_beta = 100;

  // Missing keys keep the defaults; unknown keys and wrong types throw, naming the key.
  static MlpOptions from_json(const Json& j);
  static MlpOptions from_json(const Json& j, const MlpOptions& defaults);
  Json to_json() const;
};

class MlpImpl : public torch::nn::Module {
 public:
  explicit MlpImpl(const MlpOptions& options);
  // x [...,in_dim], cond [...,cond_dim] or [B,cond_dim] for x [B,N,in_dim] (broadcast over N);
  // undefined when cond_dim = 0. Returns [...,out_dim] (no output activation).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond = {});
  const MlpOptions& options() const { return options_; }

 private:
  MlpOptions options_;
  int enc_dim_;
  std::vector<WnLinear> layers_;
};
TORCH_MODULE(Mlp);

// Number of trainable scalars in a module (for the parameter-count checks).
int64_t count_parameters(const torch::nn::Module& module);

}  // namespace spa::nn
