// Axis-angle <-> rotation matrix conversions (differentiable LibTorch ops, any device).
#pragma once
#include <torch/types.h>

namespace spa::body {

// Rodrigues' formula as SMPL-X computes it (docs/METHOD.md section 12, step 5): angle = |r + 1e-8|, axis = r / angle,
// so the gradient is finite at r = 0.
// aa: [...,3] axis-angle (radians) -> [...,3,3] rotation matrices (same dtype and device).
torch::Tensor axis_angle_to_matrix(const torch::Tensor& aa);

// The inverse map, with angles in [0, pi]: R [...,3,3] -> [...,3] axis-angle. Near angle 0 the
// first-order formula is used; near pi the axis is read from the symmetric part of R.
torch::Tensor matrix_to_axis_angle(const torch::Tensor& R);

}  // namespace spa::body
