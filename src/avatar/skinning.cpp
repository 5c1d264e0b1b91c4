#include "spa/avatar/skinning.h"

#include <torch/linalg.h>

#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"

namespace spa::avatar {

torch::Tensor relative_bone_transforms(const torch::Tensor& A_target, const torch::Tensor& A_template) {
  SPA_CHECK(A_target.dim() == 4 && A_target.size(2) == 4 && A_target.size(3) == 4,
            "relative_bone_transforms: A_target must be [B,J,4,4], got {}", shape_str(A_target.sizes()));
  SPA_CHECK(A_template.dim() == 3 && A_template.size(0) == A_target.size(1) && A_template.size(1) == 4 &&
                A_template.size(2) == 4,
            "relative_bone_transforms: A_template must be [{},4,4], got {}", A_target.size(1),
            shape_str(A_template.sizes()));
  // Inverting in double: the template transforms are rigid, but finger bones far from the root
  // accumulate float error that shows up as millimetre drift at the fingertips.
  const auto inv = torch::linalg::inv(A_template.to(torch::kFloat64)).to(A_target.dtype());  // [J,4,4]
  return torch::matmul(A_target, inv.unsqueeze(0));
}

SkinnedPoints skin_points(const torch::Tensor& points, const torch::Tensor& normals,
                          const torch::Tensor& weights, const torch::Tensor& bones) {
  SPA_CHECK(bones.dim() == 4 && bones.size(2) == 4 && bones.size(3) == 4,
            "skin_points: bones must be [B,J,4,4], got {}", shape_str(bones.sizes()));
  const int64_t B = bones.size(0), J = bones.size(1);
  auto x = points.dim() == 2 ? points.unsqueeze(0).expand({B, -1, -1}) : points;  // [B,N,3]
  auto w = weights.dim() == 2 ? weights.unsqueeze(0).expand({B, -1, -1}) : weights;  // [B,N,J]
  SPA_CHECK(x.dim() == 3 && x.size(0) == B && x.size(2) == 3,
            "skin_points: points must be [B,N,3] or [N,3] with B = {}, got {}", B, shape_str(points.sizes()));
  SPA_CHECK(w.dim() == 3 && w.size(0) == B && w.size(1) == x.size(1) && w.size(2) == J,
            "skin_points: weights must be [B,{},{}], got {}", x.size(1), J, shape_str(weights.sizes()));
  // Blend the 3x4 top rows only: [B,N,J] x [B,J,12] -> [B,N,12].
  const auto top = bones.slice(2, 0, 3).reshape({B, J, 12});
  const auto T = torch::bmm(w, top).view({B, -1, 3, 4});  // [B,N,3,4]
  const auto R = T.slice(3, 0, 3);                         // [B,N,3,3]
  const auto t = T.select(3, 3);                           // [B,N,3]
  SkinnedPoints out;
  out.points = torch::matmul(R, x.unsqueeze(-1)).squeeze(-1) + t;
  if (normals.defined()) {
    auto n = normals.dim() == 2 ? normals.unsqueeze(0).expand({B, -1, -1}) : normals;
    SPA_CHECK(n.sizes() == x.sizes(), "skin_points: normals {} must match points {}", shape_str(n.sizes()), shape_str(x.sizes()));
    auto rn = torch::matmul(R, n.unsqueeze(-1)).squeeze(-1);
    out.normals = rn / rn.norm(2, -1, true).clamp_min(1e-12);
  }
  return out;
}

}  // namespace spa::avatar
