#include "spa/losses/emd_loss.h"

#include "spa/core/error.h"
#include "spa/geometry/knn.h"

namespace spa::losses {

namespace {
void check_pairs(const char* fn, const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& phi,
                 const torch::Tensor& w) {
  SPA_CHECK(x.defined() && y.defined() && phi.defined(), "{}: undefined input", fn);
  SPA_CHECK(x.dim() == 3 && x.size(2) == 3, "{}: first set must be [B,N,3], got {}", fn, c10::str(x.sizes()));
  SPA_CHECK(y.dim() == 3 && y.size(2) == 3 && y.size(0) == x.size(0), "{}: second set must be [B={},M,3], got {}",
            fn, x.size(0), c10::str(y.sizes()));
  SPA_CHECK(phi.dim() == 2 && phi.size(0) == x.size(0) && phi.size(1) == x.size(1),
            "{}: phi must be [B,N] = [{},{}], got {}", fn, x.size(0), x.size(1), c10::str(phi.sizes()));
  SPA_CHECK(phi.scalar_type() == torch::kInt64, "{}: phi must be int64, got {}", fn, c10::str(phi.dtype()));
  SPA_CHECK(x.size(1) > 0, "{}: empty point set", fn);
  if (w.defined())
    SPA_CHECK(w.dim() == 2 && w.size(0) == y.size(0) && w.size(1) == y.size(1),
              "{}: weights must be [B,M] = [{},{}], got {}", fn, y.size(0), y.size(1), c10::str(w.sizes()));
}
}  // namespace

torch::Tensor emd_loss(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& phi,
                       const EmdLossOptions& o) {
  check_pairs("emd_loss", x, y, phi, o.weights);
  auto p = phi.to(y.device());
  auto d2 = (x - geometry::gather_points(y, p)).pow(2).sum(-1);  // [B,N]
  // sqrt has an infinite derivative at 0: clamp so coincident pairs give a zero gradient, not NaN.
  auto d = o.squared ? d2 : torch::sqrt(d2.clamp_min(1e-20));
  if (o.weights.defined()) d = d * torch::gather(o.weights.to(d.dtype()), 1, p);
  return d.mean(-1);
}

}  // namespace spa::losses
