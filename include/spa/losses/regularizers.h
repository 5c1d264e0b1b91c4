// Regularisers of docs/METHOD.md section 4 (eq. 12): LBS weights at the SMPL-X vertices close to the
// model's own weights, and small pose-dependent offsets.
#pragma once
#include <torch/types.h>

namespace spa::losses {

// pred [...,V,J] predicted skinning weights, target [V,J] or [...,V,J] -> scalar MSE (mean over
// all elements, as torch.nn.functional.mse_loss).
torch::Tensor lbs_weight_regularizer(const torch::Tensor& pred, const torch::Tensor& target);

// offset [B,N,3] -> scalar: mean over points of the squared offset length.
torch::Tensor offset_regularizer(const torch::Tensor& offset);

}  // namespace spa::losses
