#include "spa/nn/module_io.h"

#include <torch/serialize.h>

#include <istream>
#include <ostream>

#include "spa/core/error.h"

namespace spa::nn {

TensorMap module_state(const torch::nn::Module& module) {
  TensorMap state;
  for (const auto& p : module.named_parameters(true)) state[p.key()] = p.value().detach().to(torch::kCPU).clone();
  for (const auto& b : module.named_buffers(true)) state[b.key()] = b.value().detach().to(torch::kCPU).clone();
  return state;
}

void load_module_state(torch::nn::Module& module, const TensorMap& state, const std::string& source) {
  torch::NoGradGuard no_grad;
  size_t used = 0;
  auto load_one = [&](const std::string& key, torch::Tensor& dst) {
    auto it = state.find(key);
    SPA_CHECK(it != state.end(), "{}: network state has no tensor '{}' (expected shape {})", source, key, c10::str(dst.sizes()));
    SPA_CHECK(it->second.sizes() == dst.sizes(), "{}: tensor '{}' has shape {}, expected {}", source, key,
              c10::str(it->second.sizes()), c10::str(dst.sizes()));
    dst.copy_(it->second.to(dst.device(), dst.scalar_type()));
    ++used;
  };
  for (auto& p : module.named_parameters(true)) load_one(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) load_one(b.key(), b.value());
  if (used != state.size()) {
    auto expected = module_state(module);
    for (const auto& kv : state)
      SPA_CHECK(expected.count(kv.first), "{}: network state has tensor '{}' that this network does not have "
                "(written by a different network layout?)", source, kv.first);
  }
}

// Stream layout: "SPANNST1", uint64 byte count, then torch::pickle_save of a str -> tensor dict
// (keys keep their dots; the length prefix lets the avatar file hold other data after it).
namespace {
constexpr char kMagic[8] = {'S', 'P', 'A', 'N', 'N', 'S', 'T', '1'};
}

void save_module_state(const torch::nn::Module& module, std::ostream& out) {
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& kv : module_state(module)) dict.insert(kv.first, kv.second);
  std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  uint64_t n = bytes.size();
  out.write(kMagic, sizeof(kMagic));
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  out.write(bytes.data(), static_cast<std::streamsize>(n));
  SPA_CHECK(out.good(), "save_module_state: write failed after {} bytes", n);
}

void load_module_state(torch::nn::Module& module, std::istream& in, const std::string& source) {
  char magic[8] = {};
  uint64_t n = 0;
  in.read(magic, sizeof(magic));
  SPA_CHECK(in.good() && std::equal(magic, magic + 8, kMagic),
            "{}: not a network state (expected the 'SPANNST1' header)", source);
  in.read(reinterpret_cast<char*>(&n), sizeof(n));
  SPA_CHECK(in.good() && n < (uint64_t(1) << 36), "{}: network state has a bad length field", source);
  std::vector<char> bytes(n);
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  SPA_CHECK(static_cast<uint64_t>(in.gcount()) == n, "{}: network state truncated ({} of {} bytes)", source,
            in.gcount(), n);
  TensorMap state;
  try {
    auto dict = torch::pickle_load(bytes).toGenericDict();
    for (const auto& item : dict) state[item.key().toStringRef()] = item.value().toTensor();
  } catch (const c10::Error& e) {
    SPA_THROW("{}: cannot decode the network state: {}", source, e.what_without_backtrace());
  }
  load_module_state(module, state, source);
}

}  // namespace spa::nn
