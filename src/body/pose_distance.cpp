#include "spa/body/pose_distance.h"

#include <torch/torch.h>

#include "spa/body/rotation.h"
#include "spa/core/error.h"

namespace spa::body {

torch::Tensor body_pose_distance(const torch::Tensor& a, const torch::Tensor& b) {
  SPA_CHECK(a.dim() == 2 && b.dim() == 2 && a.size(1) == b.size(1) && a.size(1) >= 3 && a.size(1) % 3 == 0,
            "body_pose_distance: expected [A,3J] and [B,3J] axis-angle poses, got {} and {}", c10::str(a.sizes()),
            c10::str(b.sizes()));
  const int64_t J = a.size(1) / 3;
  const auto ra = axis_angle_to_matrix(a.to(torch::kFloat64).reshape({a.size(0), J, 3}));
  const auto rb = axis_angle_to_matrix(b.to(a.device(), torch::kFloat64).reshape({b.size(0), J, 3}));
  // trace(Ra^T Rb) = sum_ik Ra_ik Rb_ik, per pair and joint: [A,B,J].
  const auto trace = torch::einsum("ajik,bjik->abj", {ra, rb});
  const auto angle = torch::acos(((trace - 1) / 2).clamp(-1.0, 1.0));
  return angle.mean(-1).to(torch::kFloat32);
}

torch::Tensor nearest_pose_distance(const torch::Tensor& a, const torch::Tensor& b) {
  SPA_CHECK(b.dim() == 2 && b.size(0) >= 1, "nearest_pose_distance: no reference poses (got {})", c10::str(b.sizes()));
  return std::get<0>(body_pose_distance(a, b).min(1));
}

}  // namespace spa::body
