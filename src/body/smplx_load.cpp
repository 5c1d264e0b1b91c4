// SmplxModel::load: .npz (io::read_npz) and .pkl (io::read_pickle) model files.
#include <torch/torch.h>

#include <cctype>
#include <map>

#include "spa/body/smplx_model.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/io/pickle.h"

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
  auto* bytes = new std::vector<uint8_t>(std::move(a.data));  // freed with the tensor's storage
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
  const std::string source = path.string();
  SPA_CHECK(fs::exists(path), "SMPL-X model file '{}' does not exist", source);
  std::string ext = path.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  if (ext == ".npz") {
    std::vector<std::string> skipped;
    io::NpzMap npz = io::read_npz(path, &skipped);
    SmplxArrays tensors;
    for (auto it = npz.begin(); it != npz.end(); it = npz.erase(it)) tensors[it->first] = take_tensor(std::move(it->second));
    return from_arrays_consumed(std::move(tensors), source);
  }
  if (ext == ".pkl" || ext == ".pickle") {
    // The pickle reader turns numpy arrays, scipy sparse matrices (J_regressor) and chumpy
    // arrays into plain arrays; strings and other metadata (bs_style, ...) are skipped.
    const io::PyValue root = io::read_pickle(path);
    SPA_CHECK(root.kind() == io::PyValue::Kind::Dict, "{}: expected a pickled dict of model arrays", source);
    io::NpzMap arrays;
    for (const auto& key : root.keys()) {
      const io::PyValue* value = root.get(key);
      if (value && value->kind() == io::PyValue::Kind::Array) arrays[key] = value->as_array();
    }
    return from_npz(arrays, source);
  }
  SPA_THROW("{}: unknown SMPL-X model file type '{}'; expected .npz or .pkl", source, ext);
}

}  // namespace spa::body
