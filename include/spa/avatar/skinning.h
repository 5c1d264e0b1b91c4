// Linear blend skinning of oriented points from template space to pose space (docs/METHOD.md section 2,
// paper eq. 6-7): T(x) = sum_i w_i(x) A_i(target) A_i(template)^-1, 55 bones.
// Letters: B batch (target poses), N points, J bones.
#pragma once
#include <torch/types.h>

namespace spa::avatar {

// Per-bone transforms from template space to the target pose: A_target[b,j] @ A_template[j]^-1.
//   A_target:   [B,J,4,4] rest-relative bone transforms of the target pose (SmplxOutput::A)
//   A_template: [J,4,4]   the same for the template frame
// returns [B,J,4,4].
torch::Tensor relative_bone_transforms(const torch::Tensor& A_target, const torch::Tensor& A_template);

struct SkinnedPoints {
  torch::Tensor points;   // [B,N,3]
  torch::Tensor normals;  // [B,N,3] unit length (undefined when no normals were given)
};

// Skins points (and normals, if defined) with per-point weights.
//   points:  [B,N,3] or [N,3] (broadcast over B)
//   normals: [B,N,3], [N,3] or undefined
//   weights: [B,N,J] or [N,J], rows summing to 1
//   bones:   [B,J,4,4] from relative_bone_transforms
// Differentiable in points, normals, weights and bones. Normals take the blended rotation part
// and are renormalised (the blend of rotations is not a rotation).
SkinnedPoints skin_points(const torch::Tensor& points, const torch::Tensor& normals,
                          const torch::Tensor& weights, const torch::Tensor& bones);

}  // namespace spa::avatar
