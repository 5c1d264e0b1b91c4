// Positional encoding of the shared MLP block (docs/METHOD.md section 3, (ref)): x, then sin(2^k x),
// cos(2^k x) for k = 0..F-1, no pi factor. For 3-d input and F = 4: 3 + 3 * 2 * 4 = 27 dims.
#pragma once
#include <torch/types.h>

namespace spa::nn {

// Output width for `in_dim` inputs and `frequencies` octaves (0 = identity).
inline int encoded_dim(int in_dim, int frequencies) { return in_dim * (1 + 2 * frequencies); }

// x [...,D] -> [...,D (1 + 2F)], ordered [x, sin(x), cos(x), sin(2x), cos(2x), ...] as in the
// NeRF / SNARF embedder the authors use.
torch::Tensor positional_encoding(const torch::Tensor& x, int frequencies);

}  // namespace spa::nn
