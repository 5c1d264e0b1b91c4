// Conversions between Eigen row-major matrices and torch tensors (includes LibTorch: include
// only where tensors are used).
#pragma once
#include <torch/types.h>

#include "spa/core/error.h"
#include "spa/core/types.h"

namespace spa {

// Copies into a new CPU tensor of shape [rows, cols].
template <class Derived>
torch::Tensor to_tensor(const Eigen::PlainObjectBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = m;
  auto dtype = torch::CppTypeToScalarType<Scalar>::value;
  return torch::from_blob(rm.data(), {static_cast<int64_t>(rm.rows()), static_cast<int64_t>(rm.cols())},
                          torch::TensorOptions().dtype(dtype))
      .clone();
}

// Copies a 2-D tensor [N,3] (any device, any floating dtype) into a MatX3f.
inline MatX3f to_matx3f(const torch::Tensor& t) {
  SPA_CHECK(t.dim() == 2 && t.size(1) == 3, "expected a [N,3] tensor, got {} dims", t.dim());
  auto c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  MatX3f m(c.size(0), 3);
  std::memcpy(m.data(), c.data_ptr<float>(), sizeof(float) * c.numel());
  return m;
}

inline MatX3i to_matx3i(const torch::Tensor& t) {
  SPA_CHECK(t.dim() == 2 && t.size(1) == 3, "expected a [N,3] tensor, got {} dims", t.dim());
  auto c = t.detach().to(torch::kCPU, torch::kInt32).contiguous();
  MatX3i m(c.size(0), 3);
  std::memcpy(m.data(), c.data_ptr<int32_t>(), sizeof(int32_t) * c.numel());
  return m;
}

}  // namespace spa
