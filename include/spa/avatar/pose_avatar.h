// Posing oriented points: template space -> canonical space (DeltaNet offset + normal rotation,
// paper eq. 1-3) -> pose space (LBSNet weights + skinning, eq. 4-7). Used by training (with
// gradients) and by every verb that poses a trained avatar (animate, compose, eval).
// Letters: B batch of target poses, N points, J bones, C condition size (63 + ne).
#pragma once
#include <torch/torch.h>

#include "spa/avatar/avatar.h"
#include "spa/avatar/body_correctives.h"
#include "spa/avatar/body_skinning.h"
#include "spa/body/smplx_model.h"

namespace spa::avatar {

// DeltaNet's condition (docs/METHOD.md section 3): body pose (21 joints x axis-angle) divided by pi,
// then the expression coefficients. returns [B, 63 + ne].
torch::Tensor delta_condition(const body::SmplxParams& params);

// Bone transforms A [B,J,4,4] of `params`'s pose and expression on the subject's shape: betas are
// replaced by mean_betas [nb] and translation by zero (pose space has no translation).
torch::Tensor subject_bone_transforms(const body::SmplxModel& model, const body::SmplxParams& params,
                                      const torch::Tensor& mean_betas);

struct DeformOptions {
  // (ref) training stage 1: LBSNet is evaluated at the undeformed template points and the
  // skinning weights are detached, so that DeltaNet learns against a fixed skinning first.
  bool lbs_at_undeformed = false;
  bool detach_weights = false;
  bool use_delta = true;  // false: skip DeltaNet (offset 0, no normal rotation)
  // Optional fixed skinning of the N points (body_skinning.h, hand_skinning "body"): where its
  // mask is 1 a point is skinned with its weights instead of LBSNet's. Empty: LBSNet everywhere.
  FixedSkinning fixed;
  // Optional body pose correctives at the points ([B,N,3] each, body_correctives.h), added after
  // skinning. Undefined: none (the paper).
  CorrectiveField correctives;
};

struct Deformed {
  torch::Tensor offset;     // [B,N,3] DeltaNet offset (zeros when use_delta is false)
  torch::Tensor canonical;  // [B,N,3] x_c = x + offset
  torch::Tensor canonical_normals;  // [B,N,3] n_c = R(rotation) n
  torch::Tensor weights;    // [B,N,J] skinning weights (LBSNet's, or the fixed ones where fixed_mask is 1)
  torch::Tensor points;     // [B,N,3] posed
  torch::Tensor normals;    // [B,N,3] posed, unit
};

// The deformation chain with gradients (no guard inside). With DeltaNet's pose_attention
// "skinning", each point's attention comes from LBSNet (and `fixed`) at its template position.
//   points, normals: [N,3] or [B,N,3] template-space oriented points
//   cond: [B,C] from delta_condition; bones: [B,J,4,4] from relative_bone_transforms
Deformed deform_points(nn::DeltaNet& delta_net, nn::LbsNet& lbs_net, const torch::Tensor& points,
                       const torch::Tensor& normals, const torch::Tensor& cond, const torch::Tensor& bones,
                       const DeformOptions& options = {});

struct PoseOptions {
  bool add_translation = true;  // add params.transl (world coordinates, like the body model's vertices)
  bool decode_colors = true;
  int64_t chunk = 65536;        // points per network evaluation (bounds memory)
};

struct PosedPoints {
  torch::Tensor points;   // [B,N,3]
  torch::Tensor normals;  // [B,N,3] unit
  torch::Tensor labels;   // [N] int64 part ids
  torch::Tensor colors;   // [N,3] in 0..1 (undefined unless decode_colors)
};

// Poses a trained avatar to every pose in `params` (B >= 1), without gradients. The model must
// match the avatar's body fingerprint (checked: a clear error otherwise).
PosedPoints pose_avatar(const Avatar& avatar, const body::SmplxModel& model, const body::SmplxParams& params,
                        const PoseOptions& options = {});

// Decodes per-point features [N,C] to colours [N,3] in 0..1 with the avatar's decoder.
torch::Tensor decode_colors(const Avatar& avatar, const torch::Tensor& features);

}  // namespace spa::avatar
