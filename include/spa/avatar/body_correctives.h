// The body model's pose correctives carried to an avatar's points (TrainOptions::body_correctives,
// beyond the paper): SMPL-X's posedirs, learned from thousands of scans, bulge the knees, hips and
// elbows as they bend. The paper's avatar leaves them to DeltaNet (docs/METHOD.md section 2: "SMPL-X pose
// correctives are not applied to the points"), which learns them only for the training poses:
// in poses beyond them (bob's crouches, knees at 97 degrees after 32 in training) CD fell 2.47 ->
// 2.24 mm when they were added (docs/BENCHMARKS.md "Body pose correctives"). With the option
// each point gets the body's corrective for the target pose minus the
// template pose's (the template frame's scan has that one already) in pose space, after
// skinning, and its normal turns as the body's surface does; DeltaNet learns what is left.
// Shapes: B poses, V body vertices, N points, J joints.
#pragma once
#include <torch/torch.h>

#include "spa/avatar/avatar.h"
#include "spa/avatar/body_anchors.h"
#include "spa/body/smplx_model.h"

namespace spa::avatar {

// Points farther than this from the body fade out of its correctives (anchors_by_distance).
constexpr float kCorrectiveNear = 0.02f, kCorrectiveFar = 0.04f;

// SMPL-X step 5 from bone transforms: the rest-space corrective offsets [B,V,3] of the poses
// whose rest-relative transforms are A [B,J,4,4] (local rotations R_parent^T R_j of joints 1..54).
torch::Tensor rest_correctives(const body::SmplxModel& model, const torch::Tensor& A);

// Per body vertex in pose space (translation removed): offset = L(A) (P(A) - P(A_template)), L the
// vertex's blended rotation, and turn = n_without x n_with, the rotation (axis * sine) that takes
// the posed body's vertex normal without that offset to the one with it. [B,V,3] each.
struct CorrectiveField {
  torch::Tensor offset;
  torch::Tensor turn;
};
CorrectiveField corrective_field(const body::SmplxModel& model, const body::SmplxParams& params,
                                 const torch::Tensor& mean_betas, const torch::Tensor& A_template);

// The field at points with anchors (K each): [B,N,3] each.
CorrectiveField point_correctives(const CorrectiveField& field, const BodyAnchors& anchors);

// points + offset; normals turned by turn (about its axis, by the angle whose sine is its length).
// Shapes [B,N,3].
void apply_correctives(const CorrectiveField& at_points, torch::Tensor& points, torch::Tensor& normals);

// The avatar was trained with body_correctives (its config; absent in older avatars: false).
bool uses_body_correctives(const Avatar& avatar);

// Points on the body: points sampled on a body face (face_ids [N], barycentrics [N,3]) by their
// face, garment points (face -1) by their distance to the template-posed body (template_body
// [V,3]; kCorrectiveNear / kCorrectiveFar). points [N,3] template space.
BodyAnchors point_body_anchors(const torch::Tensor& points, const torch::Tensor& face_ids,
                               const torch::Tensor& barycentrics, const MatX3i& body_faces,
                               const MatX3f& template_body);
// The same for an avatar's points.
BodyAnchors avatar_body_anchors(const Avatar& avatar, const body::SmplxModel& model);

// The body model posed at the avatar's template (its A_template, mean betas and template
// expression, correctives included; translation removed): [V,3].
torch::Tensor template_body_vertices(const Avatar& avatar, const body::SmplxModel& model);

}  // namespace spa::avatar
