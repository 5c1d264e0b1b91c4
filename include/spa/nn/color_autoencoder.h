// Colour autoencoder (docs/METHOD.md section 7, (ref) layout): encoder 3 -> 256 x4 -> 16, decoder
// 16 -> 256 x4 -> 3 + sigmoid, weight norm and Softplus(100) as in the shared block, no
// positional encoding. ~204 k parameters each at the defaults.
#pragma once
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include "spa/core/json.h"
#include "spa/nn/mlp.h"

namespace spa::nn {

struct ColorAutoencoderOptions {
  int width = 256;
  int depth = 4;
  int feature_dim = 16;
  bool weight_norm = true;

  // Missing keys keep the defaults; unknown keys and wrong types throw, naming the key.
  static ColorAutoencoderOptions from_json(const Json& j);
  static ColorAutoencoderOptions from_json(const Json& j, const ColorAutoencoderOptions& defaults);
  Json to_json() const;
};

class ColorEncoderImpl : public torch::nn::Module {
 public:
  explicit ColorEncoderImpl(const ColorAutoencoderOptions& options = {});
  torch::Tensor forward(const torch::Tensor& rgb);  // [...,3] in 0..1 -> features [...,F]

 private:
  Mlp mlp_{nullptr};
};
TORCH_MODULE(ColorEncoder);

class ColorDecoderImpl : public torch::nn::Module {
 public:
  explicit ColorDecoderImpl(const ColorAutoencoderOptions& options = {});
  torch::Tensor forward(const torch::Tensor& features);  // [...,F] -> rgb [...,3] in 0..1

 private:
  Mlp mlp_{nullptr};
};
TORCH_MODULE(ColorDecoder);

}  // namespace spa::nn
