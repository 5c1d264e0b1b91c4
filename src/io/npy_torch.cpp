#include "spa/io/npy_torch.h"

#include <cstring>
#include <limits>

#include "spa/core/error.h"
#include "npy_header.h"

namespace spa::io {
namespace {

template <class T>
torch::Tensor from_vector(std::vector<T>&& v, const std::vector<int64_t>& shape, torch::ScalarType st) {
  auto t = torch::empty(shape, torch::TensorOptions().dtype(st));
  if (!v.empty()) std::memcpy(t.data_ptr(), v.data(), v.size() * sizeof(T));
  return t;
}

}  // namespace

torch::Tensor npy_to_tensor(const NpyArray& a) {
  const DtypeInfo d = dtype_info(a.descr);
  SPA_CHECK(d.valid && d.numeric(), "npy_to_tensor: unsupported dtype '{}' (shape {})", a.descr, a.shape_str());
  const auto& s = a.shape;
  switch (d.kind) {
    case 'f':
      if (d.size == 4) return from_vector(a.to_vector<float>(), s, torch::kFloat32);
      return from_vector(a.to_vector<double>(), s, torch::kFloat64);
    case 'i':
      if (d.size == 1) return from_vector(a.to_vector<int8_t>(), s, torch::kInt8);
      if (d.size == 2) return from_vector(a.to_vector<int16_t>(), s, torch::kInt16);
      if (d.size == 4) return from_vector(a.to_vector<int32_t>(), s, torch::kInt32);
      return from_vector(a.to_vector<int64_t>(), s, torch::kInt64);
    case 'u':
      if (d.size == 1) return from_vector(a.to_vector<uint8_t>(), s, torch::kUInt8);
      if (d.size == 2) return from_vector(a.to_vector<int32_t>(), s, torch::kInt32);
      if (d.size == 4) return from_vector(a.to_vector<int64_t>(), s, torch::kInt64);
      {
        auto v = a.to_vector<uint64_t>();
        for (uint64_t x : v)
          SPA_CHECK(x <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max()),
                    "npy_to_tensor: uint64 value {} does not fit int64 (shape {})", x, a.shape_str());
        std::vector<int64_t> w(v.begin(), v.end());
        return from_vector(std::move(w), s, torch::kInt64);
      }
    case 'b':
      return from_vector(a.to_vector<uint8_t>(), s, torch::kBool);
  }
  SPA_THROW("npy_to_tensor: unsupported dtype '{}'", a.descr);
}

NpyArray tensor_to_npy(const torch::Tensor& t) {
  SPA_CHECK(t.defined(), "tensor_to_npy: undefined tensor");
  const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
  const std::vector<int64_t> shape(c.sizes().begin(), c.sizes().end());
  switch (c.scalar_type()) {
    case torch::kFloat32: return make_npy(shape, c.data_ptr<float>());
    case torch::kFloat64: return make_npy(shape, c.data_ptr<double>());
    case torch::kInt8: return make_npy(shape, c.data_ptr<int8_t>());
    case torch::kInt16: return make_npy(shape, c.data_ptr<int16_t>());
    case torch::kInt32: return make_npy(shape, c.data_ptr<int32_t>());
    case torch::kInt64: return make_npy(shape, c.data_ptr<int64_t>());
    case torch::kUInt8: return make_npy(shape, c.data_ptr<uint8_t>());
    case torch::kBool: return make_npy(shape, c.data_ptr<bool>());
    default:
      SPA_THROW("tensor_to_npy: unsupported tensor dtype {} (expected float32/64, int8/16/32/64, uint8 or bool)",
                c10::toString(c.scalar_type()));
  }
}

}  // namespace spa::io
