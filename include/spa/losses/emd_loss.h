// EMD loss over an assignment (docs/METHOD.md section 4, eq. 10): the mean cost of the pairs
// (x_i, y_phi(i)); (ref) uses squared distances. The assignment comes from
// geometry::emd_assignment without gradient; the loss is differentiable in x (and y).
// Letters: B batch, N points of x, M points of y.
#pragma once
#include <torch/types.h>

namespace spa::losses {

struct EmdLossOptions {
  bool squared = true;     // (ref): squared distances; false = Euclidean
  torch::Tensor weights;   // [B,M] optional per-target-point weights ((ref) region weights)
};

// x [B,N,3], y [B,M,3], phi [B,N] int64 -> [B] = mean_i w_phi(i) * d(x_i, y_phi(i)).
torch::Tensor emd_loss(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& phi,
                       const EmdLossOptions& options = {});

}  // namespace spa::losses
