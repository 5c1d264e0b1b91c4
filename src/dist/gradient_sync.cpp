#include "spa/dist/gradient_sync.h"

#include "spa/core/error.h"

namespace spa::dist {

Shard shard_of(int64_t n, int rank, int world) {
  SPA_CHECK(world >= 1 && rank >= 0 && rank < world && n >= 0, "shard_of: rank {} of {} for {} items", rank, world, n);
  const int64_t base = n / world, extra = n % world;
  Shard s;
  s.begin = rank * base + std::min<int64_t>(rank, extra);
  s.end = s.begin + base + (rank < extra ? 1 : 0);
  return s;
}

void allreduce_gradients(ProcessGroup& group, const std::vector<torch::Tensor>& params, double weight,
                         std::map<std::string, double>* terms, const std::string& what) {
  if (group.size() == 1) return;
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> parts;
  for (const auto& p : params)
    if (p.grad().defined()) parts.push_back(p.grad().reshape({-1}).to(torch::kFloat32));
  if (terms)
    for (const auto& [k, v] : *terms) parts.push_back(torch::tensor({static_cast<float>(v)}));
  auto flat = torch::cat(parts).mul_(static_cast<float>(weight)).contiguous();
  group.allreduce_sum(flat, what);
  int64_t at = 0;
  for (const auto& p : params) {
    if (!p.grad().defined()) continue;
    auto g = p.mutable_grad();
    const int64_t n = g.numel();
    g.copy_(flat.slice(0, at, at + n).view(g.sizes()));
    at += n;
  }
  if (terms)
    for (auto& [k, v] : *terms) v = flat[at++].item<double>();
}

void broadcast_tensors(ProcessGroup& group, const std::vector<torch::Tensor>& tensors, const std::string& what) {
  if (group.size() == 1 || tensors.empty()) return;
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> parts;
  for (const auto& t : tensors) {
    SPA_CHECK(t.defined() && t.scalar_type() == torch::kFloat32, "broadcast '{}': expected defined float32 tensors", what);
    parts.push_back(t.reshape({-1}));
  }
  auto flat = torch::cat(parts).contiguous();
  group.broadcast(flat, 0, what);
  int64_t at = 0;
  for (auto t : tensors) {
    const int64_t n = t.numel();
    t.copy_(flat.slice(0, at, at + n).view(t.sizes()));
    at += n;
  }
}

}  // namespace spa::dist
