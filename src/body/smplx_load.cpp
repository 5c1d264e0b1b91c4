// SmplxModel::load: the arrays of a model file (smplx_file.h) as tensors, without copies.
#include <torch/torch.h>

#include <map>

#include "spa/body/smplx_file.h"
#include "spa/body/smplx_model.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"

namespace spa::body {

namespace {

// The array as a tensor that takes over its bytes (no copy) when they are little-endian C-order
// float32/64 or int32/64, as numpy writes model files; other dtypes are converted by npy_to_tensor.
torch::Tensor take_tensor(io::NpyArray&& a) {
  static const std::map<std::string, torch::ScalarType> kNative = {
      {"<f4", torch::kFloat32}, {"<f8", torch::kFloat64}, {"<i4", torch::kInt32}, {"<i8", torch::kInt64}};
  const auto it = kNative.find(a.descr);
  if (it == kNative.end() || (a.fortran_order && a.shape.size() > 1) ||
      a.data.size() != static_cast<size_t>(a.numel()) * a.item_size() || a.data.empty())
    return io::npy_to_tensor(a);
  auto* bytes = new io::ByteBuffer(std::move(a.data));  // freed with the tensor's storage
  return torch::from_blob(
      bytes->data(), a.shape, [bytes](void*) { delete bytes; }, torch::TensorOptions().dtype(it->second));
}

}  // namespace

SmplxModel SmplxModel::from_npz(const io::NpzMap& arrays, const std::string& source) {
  SmplxArrays tensors;
  for (const auto& [key, a] : arrays) {
    if (a.is_object()) continue;  // joint2num, part2num... (pickled dicts) are not needed
    tensors[key] = io::npy_to_tensor(a);
  }
  return from_arrays(tensors, source);
}

SmplxModel SmplxModel::load(const fs::path& path) {
  io::NpzMap npz = read_smplx_file(path);
  SmplxArrays tensors;
  for (auto it = npz.begin(); it != npz.end(); it = npz.erase(it)) tensors[it->first] = take_tensor(std::move(it->second));
  return from_arrays_consumed(std::move(tensors), path.string());
}

}  // namespace spa::body
