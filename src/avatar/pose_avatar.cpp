#include "spa/avatar/pose_avatar.h"

#include <cmath>

#include "spa/avatar/skinning.h"
#include "spa/body/rotation.h"
#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"

namespace spa::avatar {

torch::Tensor delta_condition(const body::SmplxParams& params) {
  SPA_CHECK(params.body_pose.defined() && params.body_pose.dim() == 2 && params.body_pose.size(1) == 63,
            "delta_condition: body_pose must be [B,63], got {}", shape_str(params.body_pose.sizes()));
  return nn::delta_condition(params.body_pose.to(torch::kFloat32), params.expression.to(torch::kFloat32));
}

torch::Tensor subject_bone_transforms(const body::SmplxModel& model, const body::SmplxParams& params,
                                      const torch::Tensor& mean_betas) {
  SPA_CHECK(mean_betas.dim() == 1 && mean_betas.size(0) == model.num_betas(),
            "subject_bone_transforms: mean_betas must be [{}], got {}", model.num_betas(), shape_str(mean_betas.sizes()));
  body::SmplxParams p = params;
  const int64_t B = params.batch();
  p.betas = mean_betas.to(params.body_pose.device(), torch::kFloat32).unsqueeze(0).expand({B, -1}).contiguous();
  p.transl = torch::zeros({B, 3}, params.body_pose.options().dtype(torch::kFloat32));
  body::SmplxForwardOptions fo;
  fo.pose_correctives = false;  // A does not depend on them; skip the dominant cost
  return model.forward(p, fo).A;
}

Deformed deform_points(nn::DeltaNet& delta_net, nn::LbsNet& lbs_net, const torch::Tensor& points,
                       const torch::Tensor& normals, const torch::Tensor& cond, const torch::Tensor& bones,
                       const DeformOptions& o) {
  const int64_t B = bones.size(0);
  auto x = points.dim() == 2 ? points.unsqueeze(0).expand({B, -1, -1}) : points;  // [B,N,3]
  auto n = normals.dim() == 2 ? normals.unsqueeze(0).expand({B, -1, -1}) : normals;
  SPA_CHECK(x.dim() == 3 && x.size(0) == B && x.size(2) == 3, "deform_points: points {} for {} poses",
            shape_str(points.sizes()), B);
  SPA_CHECK(cond.dim() == 2 && cond.size(0) == B, "deform_points: cond must be [{},C], got {}", B, shape_str(cond.sizes()));
  Deformed d;
  if (o.use_delta) {
    torch::Tensor attention;
    if (delta_net->options().pose_attention == "skinning") {
      // Which joints each point sees, from its skinning at the template position: fixed for a
      // trained avatar, and without gradient in training (LBSNet learns the skinning, not this).
      torch::NoGradGuard no_grad;
      auto w = lbs_net->forward(points.dim() == 2 ? points.unsqueeze(0) : points);  // [1 or B,N,J]
      if (!o.fixed.empty()) w = o.fixed.blend(w);
      attention = nn::skinning_pose_attention(points.dim() == 2 ? w.squeeze(0) : w, lbs_net->softmax().parents());
    }
    auto out = delta_net->forward(x, cond, attention);
    d.offset = out.offset;
    d.canonical = x + d.offset;
    // eq. (3): the normal turns with the predicted rotation (axis-angle, docs/METHOD.md section 3).
    const auto R = body::axis_angle_to_matrix(out.rotation);  // [B,N,3,3]
    d.canonical_normals = torch::matmul(R, n.unsqueeze(-1)).squeeze(-1);
  } else {
    d.offset = torch::zeros_like(x);
    d.canonical = x;
    d.canonical_normals = n;
  }
  d.weights = lbs_net->forward(o.lbs_at_undeformed ? x : d.canonical);
  if (!o.fixed.empty()) d.weights = o.fixed.blend(d.weights);
  const auto w = o.detach_weights ? d.weights.detach() : d.weights;
  auto skinned = skin_points(d.canonical, d.canonical_normals, w, bones);
  d.points = skinned.points;
  d.normals = skinned.normals;
  if (o.correctives.offset.defined()) apply_correctives(o.correctives, d.points, d.normals);
  return d;
}

torch::Tensor decode_colors(const Avatar& avatar, const torch::Tensor& features) {
  torch::NoGradGuard no_grad;
  auto decoder = avatar.color_decoder;  // a holder copy shares the module (forward is non-const)
  return decoder->forward(features).clamp(0, 1);
}

PosedPoints pose_avatar(const Avatar& avatar, const body::SmplxModel& model, const body::SmplxParams& params,
                        const PoseOptions& o) {
  avatar.body.check_matches(BodyFingerprint::of(model), "the avatar");
  torch::NoGradGuard no_grad;
  const auto device = avatar.points.device();
  const auto p = params.to(device);
  const int64_t B = p.batch(), N = avatar.num_points();
  const auto bones = relative_bone_transforms(subject_bone_transforms(model, p, avatar.mean_betas),
                                              avatar.A_template.to(device));
  const auto cond = delta_condition(p);
  PosedPoints out;
  out.points = torch::empty({B, N, 3}, avatar.points.options());
  out.normals = torch::empty({B, N, 3}, avatar.points.options());
  auto dn = avatar.delta_net;
  auto ln = avatar.lbs_net;
  const FixedSkinning fixed =
      avatar.body_hand_skinning() ? hand_skinning_of_points(model, avatar.face_ids, avatar.barycentrics).to(device)
                                  : FixedSkinning{};
  CorrectiveField field;
  BodyAnchors anchors;
  if (uses_body_correctives(avatar)) {
    field = corrective_field(model, p, avatar.mean_betas, avatar.A_template.to(device));
    anchors = avatar_body_anchors(avatar, model).to(device);
  }
  const int64_t chunk = std::max<int64_t>(1, o.chunk);
  for (int64_t s = 0; s < N; s += chunk) {
    const int64_t e = std::min(N, s + chunk);
    DeformOptions dopt;
    dopt.fixed = fixed.slice(s, e);
    if (!anchors.empty()) dopt.correctives = point_correctives(field, anchors.slice(s, e));
    auto d = deform_points(dn, ln, avatar.points.slice(0, s, e), avatar.normals.slice(0, s, e), cond, bones, dopt);
    out.points.slice(1, s, e).copy_(d.points);
    out.normals.slice(1, s, e).copy_(d.normals);
  }
  if (o.add_translation && p.transl.defined()) out.points += p.transl.to(torch::kFloat32).unsqueeze(1);
  out.labels = avatar.labels;
  if (o.decode_colors) out.colors = decode_colors(avatar, avatar.features);
  return out;
}

}  // namespace spa::avatar
