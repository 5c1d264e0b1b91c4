// Normal consistency over the EMD pairs (docs/METHOD.md section 4, eq. 11): mean (1 - cos(n_x, n_y[phi])).
#pragma once
#include <torch/types.h>

namespace spa::losses {

struct NormalLossOptions {
  bool absolute = false;  // 1 - |cos|: ignores flipped orientation (for unoriented scans)
  torch::Tensor weights;  // [B,M] optional per-target-point weights ((ref) region weights)
};

// nx [B,N,3], ny [B,M,3] (need not be unit length), phi [B,N] int64 -> [B].
torch::Tensor normal_loss(const torch::Tensor& nx, const torch::Tensor& ny, const torch::Tensor& phi,
                          const NormalLossOptions& options = {});

}  // namespace spa::losses
