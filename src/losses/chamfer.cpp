#include "spa/losses/chamfer.h"

#include "spa/core/error.h"
#include "spa/geometry/knn.h"

namespace spa::losses {

namespace {
void check_pair(const torch::Tensor& p1, const torch::Tensor& p2) {
  SPA_CHECK(p1.defined() && p2.defined(), "chamfer_distance: undefined input");
  SPA_CHECK(p1.dim() == 3 && p1.size(2) == 3, "chamfer_distance: p1 must be [B,N,3], got {}", c10::str(p1.sizes()));
  SPA_CHECK(p2.dim() == 3 && p2.size(2) == 3, "chamfer_distance: p2 must be [B,M,3], got {}", c10::str(p2.sizes()));
  SPA_CHECK(p1.size(0) == p2.size(0), "chamfer_distance: batch sizes differ: {} vs {}", p1.size(0), p2.size(0));
  SPA_CHECK(p1.size(1) > 0 && p2.size(1) > 0, "chamfer_distance: empty point set (N = {}, M = {})", p1.size(1),
            p2.size(1));
  SPA_CHECK(p1.device() == p2.device(), "chamfer_distance: p1 on {} but p2 on {}", p1.device().str(),
            p2.device().str());
}

void check_weights(const torch::Tensor& w, const torch::Tensor& p, const char* name, const char* size) {
  if (!w.defined()) return;
  SPA_CHECK(w.dim() == 2 && w.size(0) == p.size(0) && w.size(1) == p.size(1),
            "chamfer_distance: {} must be [B,{}] = [{},{}], got {}", name, size, p.size(0),
            p.size(1), c10::str(w.sizes()));
}
}  // namespace

ChamferResult chamfer_distance(const torch::Tensor& p1, const torch::Tensor& p2, const ChamferOptions& o) {
  check_pair(p1, p2);
  check_weights(o.weights1, p1, "weights1", "N");
  check_weights(o.weights2, p2, "weights2", "M");
  check_weights(o.mask1, p1, "mask1", "N");
  ChamferResult r;
  {
    torch::NoGradGuard no_grad;
    r.idx12 = geometry::knn_indices(p1, p2, 1).squeeze(-1);  // [B,N]
    r.idx21 = geometry::knn_indices(p2, p1, 1).squeeze(-1);  // [B,M]
  }
  auto d12 = (p1 - geometry::gather_points(p2, r.idx12)).pow(2).sum(-1);  // [B,N]
  auto d21 = (p2 - geometry::gather_points(p1, r.idx21)).pow(2).sum(-1);  // [B,M]
  torch::Tensor w1 = o.weights1;
  if (!w1.defined() && o.weights2.defined() && o.target_weights_both_directions)
    w1 = torch::gather(o.weights2, 1, r.idx12.to(o.weights2.device()));
  if (w1.defined()) d12 = d12 * w1.to(d12.dtype());
  if (o.mask1.defined()) d12 = d12 * o.mask1.to(d12.dtype());
  if (o.weights2.defined()) d21 = d21 * o.weights2.to(d21.dtype());
  r.loss = o.w1 * d12.mean(-1) + o.w2 * d21.mean(-1);
  return r;
}

torch::Tensor chamfer_distance(const torch::Tensor& p1, const torch::Tensor& p2, double w1, double w2) {
  ChamferOptions o;
  o.w1 = w1;
  o.w2 = w2;
  return chamfer_distance(p1, p2, o).loss;
}

namespace {
// min over the second set of squared distances, [B,N], in chunks of rows to bound memory.
torch::Tensor min_sqdist(const torch::Tensor& a, const torch::Tensor& b) {
  const int64_t N = a.size(1), chunk = 2048;
  std::vector<torch::Tensor> parts;
  auto bn = b.pow(2).sum(-1).unsqueeze(1);  // [B,1,M]
  for (int64_t s = 0; s < N; s += chunk) {
    auto as = a.narrow(1, s, std::min(chunk, N - s));                          // [B,n,3]
    auto d = as.pow(2).sum(-1).unsqueeze(2) + bn - 2 * torch::bmm(as, b.transpose(1, 2));  // [B,n,M]
    parts.push_back(std::get<0>(d.min(2)).clamp_min(0));
  }
  return torch::cat(parts, 1);
}
}  // namespace

torch::Tensor chamfer_distance_brute_force(const torch::Tensor& p1, const torch::Tensor& p2, double w1, double w2) {
  check_pair(p1, p2);
  return w1 * min_sqdist(p1, p2).mean(-1) + w2 * min_sqdist(p2, p1).mean(-1);
}

}  // namespace spa::losses
