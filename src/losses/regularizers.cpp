#include "spa/losses/regularizers.h"

#include "spa/core/error.h"

namespace spa::losses {

torch::Tensor lbs_weight_regularizer(const torch::Tensor& pred, const torch::Tensor& target) {
  SPA_CHECK(pred.defined() && target.defined(), "lbs_weight_regularizer: undefined input");
  SPA_CHECK(pred.dim() >= 2 && target.dim() >= 2, "lbs_weight_regularizer: need [...,V,J] tensors, got {} and {}",
            c10::str(pred.sizes()), c10::str(target.sizes()));
  SPA_CHECK(pred.size(-1) == target.size(-1) && pred.size(-2) == target.size(-2),
            "lbs_weight_regularizer: pred {} and target {} differ in [V,J]", c10::str(pred.sizes()), c10::str(target.sizes()));
  return (pred - target.to(pred.device(), pred.scalar_type())).pow(2).mean();
}

torch::Tensor offset_regularizer(const torch::Tensor& offset) {
  SPA_CHECK(offset.defined() && offset.dim() >= 2 && offset.size(-1) == 3,
            "offset_regularizer: offset must be [...,N,3], got {}", offset.defined() ? c10::str(offset.sizes()) : std::string("undefined"));
  return offset.pow(2).sum(-1).mean();
}

}  // namespace spa::losses
