#include "spa/losses/normal_loss.h"

#include "spa/core/error.h"
#include "spa/geometry/knn.h"

namespace spa::losses {

torch::Tensor normal_loss(const torch::Tensor& nx, const torch::Tensor& ny, const torch::Tensor& phi,
                          const NormalLossOptions& o) {
  SPA_CHECK(nx.defined() && ny.defined() && phi.defined(), "normal_loss: undefined input");
  SPA_CHECK(nx.dim() == 3 && nx.size(2) == 3, "normal_loss: nx must be [B,N,3], got {}", c10::str(nx.sizes()));
  SPA_CHECK(ny.dim() == 3 && ny.size(2) == 3 && ny.size(0) == nx.size(0),
            "normal_loss: ny must be [B={},M,3], got {}", nx.size(0), c10::str(ny.sizes()));
  SPA_CHECK(phi.dim() == 2 && phi.size(0) == nx.size(0) && phi.size(1) == nx.size(1) &&
                phi.scalar_type() == torch::kInt64,
            "normal_loss: phi must be int64 [B,N] = [{},{}], got {} {}", nx.size(0), nx.size(1), c10::str(phi.sizes()),
            c10::str(phi.dtype()));
  auto p = phi.to(ny.device());
  auto nyp = geometry::gather_points(ny, p);  // [B,N,3]
  // cos with the norms clamped (torch.nn.functional.cosine_similarity, eps 1e-8)
  auto cos = (nx * nyp).sum(-1) / (nx.norm(2, -1).clamp_min(1e-8) * nyp.norm(2, -1).clamp_min(1e-8));
  auto l = 1 - (o.absolute ? cos.abs() : cos);  // [B,N]
  if (o.weights.defined()) {
    SPA_CHECK(o.weights.dim() == 2 && o.weights.size(0) == ny.size(0) && o.weights.size(1) == ny.size(1),
              "normal_loss: weights must be [B,M] = [{},{}], got {}", ny.size(0), ny.size(1), c10::str(o.weights.sizes()));
    l = l * torch::gather(o.weights.to(l.dtype()), 1, p);
  }
  return l.mean(-1);
}

}  // namespace spa::losses
