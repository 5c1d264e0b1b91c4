// SmplxParams: batch helpers (zeros, to, index, cat).
#include <torch/torch.h>

#include "spa/body/smplx_model.h"
#include "spa/core/error.h"

namespace spa::body {

std::vector<std::pair<std::string, torch::Tensor*>> SmplxParams::fields() {
  return {{"betas", &betas},         {"expression", &expression},         {"global_orient", &global_orient},
          {"body_pose", &body_pose}, {"jaw_pose", &jaw_pose},             {"leye_pose", &leye_pose},
          {"reye_pose", &reye_pose}, {"left_hand_pose", &left_hand_pose}, {"right_hand_pose", &right_hand_pose},
          {"transl", &transl}};
}

std::vector<std::pair<std::string, const torch::Tensor*>> SmplxParams::fields() const {
  std::vector<std::pair<std::string, const torch::Tensor*>> out;
  for (auto& [name, t] : const_cast<SmplxParams*>(this)->fields()) out.emplace_back(name, t);
  return out;
}

int64_t SmplxParams::batch() const {
  for (const auto& [name, t] : fields())
    if (t->defined() && t->dim() >= 1) return t->size(0);
  return 0;
}

SmplxParams SmplxParams::zeros(int64_t B, int64_t nb, int64_t ne) {
  SPA_CHECK(B >= 0 && nb >= 0 && ne >= 0, "SmplxParams::zeros: negative size (B {}, nb {}, ne {})", B, nb, ne);
  auto z = [B](int64_t n) { return torch::zeros({B, n}, torch::kFloat32); };
  SmplxParams p;
  p.betas = z(nb);
  p.expression = z(ne);
  p.global_orient = z(3);
  p.body_pose = z(63);
  p.jaw_pose = z(3);
  p.leye_pose = z(3);
  p.reye_pose = z(3);
  p.left_hand_pose = z(45);
  p.right_hand_pose = z(45);
  p.transl = z(3);
  return p;
}

SmplxParams SmplxParams::to(torch::Device device) const {
  SmplxParams p = *this;
  for (auto& [name, t] : p.fields())
    if (t->defined()) *t = t->to(device);
  return p;
}

SmplxParams SmplxParams::index(int64_t b) const {
  const int64_t B = batch();
  SPA_CHECK(b >= 0 && b < B, "SmplxParams::index: row {} out of range for batch {}", b, B);
  SmplxParams p = *this;
  for (auto& [name, t] : p.fields())
    if (t->defined()) *t = t->narrow(0, b, 1);
  return p;
}

SmplxParams SmplxParams::cat(const std::vector<SmplxParams>& parts) {
  SPA_CHECK(!parts.empty(), "SmplxParams::cat: nothing to concatenate");
  SmplxParams out;
  auto out_fields = out.fields();
  for (size_t f = 0; f < out_fields.size(); ++f) {
    std::vector<torch::Tensor> ts;
    for (size_t i = 0; i < parts.size(); ++i) {
      const torch::Tensor& t = *parts[i].fields()[f].second;
      SPA_CHECK(t.defined(), "SmplxParams::cat: part {} has no '{}'", i, out_fields[f].first);
      if (!ts.empty())
        SPA_CHECK(t.dim() == ts[0].dim() && t.size(-1) == ts[0].size(-1),
                  "SmplxParams::cat: part {} has '{}' of width {}, part 0 has {}", i, out_fields[f].first,
                  t.size(-1), ts[0].size(-1));
      ts.push_back(t);
    }
    *out_fields[f].second = torch::cat(ts, 0);
  }
  return out;
}

SmplxParams& SmplxParams::requires_grad_(bool on) {
  for (auto& [name, t] : fields())
    if (t->defined()) t->requires_grad_(on);
  return *this;
}

}  // namespace spa::body
