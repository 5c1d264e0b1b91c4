#include "spa/body/rotation.h"

#include <torch/torch.h>

#include "spa/core/error.h"

namespace spa::body {

namespace F = torch::indexing;

torch::Tensor axis_angle_to_matrix(const torch::Tensor& aa) {
  SPA_CHECK(aa.dim() >= 1 && aa.size(-1) == 3, "axis_angle_to_matrix: expected [...,3], got {} dims with last size {}",
            aa.dim(), aa.dim() ? aa.size(-1) : 0);
  // docs/METHOD.md section 12, step 5 / smplx batch_rodrigues: the 1e-8 offset keeps the zero rotation differentiable.
  auto angle = torch::norm(aa + 1e-8, 2, {-1}, /*keepdim=*/true);  // [...,1]
  auto dir = aa / angle;                                              // [...,3]
  auto c = torch::cos(angle).unsqueeze(-1);                           // [...,1,1]
  auto s = torch::sin(angle).unsqueeze(-1);
  auto rx = dir.index({F::Ellipsis, 0}), ry = dir.index({F::Ellipsis, 1}), rz = dir.index({F::Ellipsis, 2});
  auto zero = torch::zeros_like(rx);
  auto K = torch::stack({zero, -rz, ry, rz, zero, -rx, -ry, rx, zero}, -1);  // [...,9]
  std::vector<int64_t> shape(aa.sizes().begin(), aa.sizes().end() - 1);
  shape.push_back(3);
  shape.push_back(3);
  K = K.view(shape);
  auto eye = torch::eye(3, aa.options());
  return eye + s * K + (1 - c) * torch::matmul(K, K);
}

torch::Tensor matrix_to_axis_angle(const torch::Tensor& R) {
  SPA_CHECK(R.dim() >= 2 && R.size(-1) == 3 && R.size(-2) == 3, "matrix_to_axis_angle: expected [...,3,3]");
  auto m = [&](int i, int j) { return R.index({F::Ellipsis, i, j}); };
  // Rotation matrix -> unit quaternion (w, x, y, z), choosing the best-conditioned of the four
  // candidate formulas per matrix so that angles near pi stay accurate.
  auto q_abs = torch::sqrt(torch::clamp_min(
      torch::stack({1 + m(0, 0) + m(1, 1) + m(2, 2), 1 + m(0, 0) - m(1, 1) - m(2, 2),
                    1 - m(0, 0) + m(1, 1) - m(2, 2), 1 - m(0, 0) - m(1, 1) + m(2, 2)},
                   -1),
      0.0));  // [...,4]
  auto qa = [&](int i) { return q_abs.index({F::Ellipsis, i}); };
  auto cand = torch::stack(
      {torch::stack({qa(0) * qa(0), m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)}, -1),
       torch::stack({m(2, 1) - m(1, 2), qa(1) * qa(1), m(1, 0) + m(0, 1), m(0, 2) + m(2, 0)}, -1),
       torch::stack({m(0, 2) - m(2, 0), m(1, 0) + m(0, 1), qa(2) * qa(2), m(1, 2) + m(2, 1)}, -1),
       torch::stack({m(1, 0) - m(0, 1), m(2, 0) + m(0, 2), m(2, 1) + m(1, 2), qa(3) * qa(3)}, -1)},
      -2);  // [...,4,4]
  cand = cand / (2 * torch::clamp_min(q_abs, 0.1).unsqueeze(-1));
  auto best = q_abs.argmax(-1, /*keepdim=*/true);  // [...,1]
  std::vector<int64_t> gshape(best.sizes().begin(), best.sizes().end());
  gshape.push_back(4);
  auto q = torch::gather(cand, -2, best.unsqueeze(-1).expand(gshape)).squeeze(-2);  // [...,4]
  q = q / torch::norm(q, 2, {-1}, true);
  // The hemisphere w >= 0 gives angles in [0, pi].
  q = torch::where(q.index({F::Ellipsis, F::Slice(0, 1)}) < 0, -q, q);
  auto w = q.index({F::Ellipsis, 0});
  auto xyz = q.index({F::Ellipsis, F::Slice(1, 4)});
  auto norms = torch::norm(xyz, 2, {-1});
  auto half = torch::atan2(norms, w);
  auto angle = 2 * half;
  auto small = angle.abs() < 1e-6;
  // sin(half)/angle, with its Taylor series near 0.
  auto ratio = torch::where(small, 0.5 - angle * angle / 48, torch::sin(half) / torch::where(small, torch::ones_like(angle), angle));
  return xyz / ratio.unsqueeze(-1);
}

}  // namespace spa::body
