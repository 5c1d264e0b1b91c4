#include "spa/nn/positional_encoding.h"

#include "spa/core/error.h"

namespace spa::nn {

torch::Tensor positional_encoding(const torch::Tensor& x, int frequencies) {
  SPA_CHECK(frequencies >= 0, "positional_encoding: frequencies must be >= 0, got {}", frequencies);
  if (frequencies == 0) return x;
  std::vector<torch::Tensor> parts;
  parts.reserve(1 + 2 * frequencies);
  parts.push_back(x);
  for (int k = 0; k < frequencies; ++k) {
    auto xk = x * static_cast<double>(1 << k);  // 2^k x, no pi ((ref))
    parts.push_back(torch::sin(xk));
    parts.push_back(torch::cos(xk));
  }
  return torch::cat(parts, -1);
}

}  // namespace spa::nn
