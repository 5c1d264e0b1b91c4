// The region table of a body model (data/regions.h); separate from regions.cpp because it needs
// the body model.
#include "spa/body/smplx_model.h"
#include "spa/core/error.h"
#include "spa/data/regions.h"

namespace spa::data {

std::vector<int> eyeball_vertex_ids(const body::SmplxModel& model) {
  const torch::Tensor w = model.lbs_weights().to(torch::kCPU, torch::kFloat);
  const torch::Tensor eye = (w.select(1, 23) + w.select(1, 24)).contiguous();
  std::vector<int> out;
  const float* e = eye.data_ptr<float>();
  for (int64_t v = 0; v < eye.size(0); ++v)
    if (e[v] >= 0.5f) out.push_back(static_cast<int>(v));
  return out;
}

std::vector<int> mouth_vertex_ids(const body::SmplxModel& model) {
  torch::NoGradGuard no_grad;
  const torch::Tensor vt = model.v_template().to(torch::kCPU, torch::kFloat).contiguous();  // [V,3]
  const float* V = vt.data_ptr<float>();
  const std::vector<int> face = model.face_vertex_ids();
  std::vector<int> out;
  if (model.num_landmarks() >= 51) {
    const torch::Tensor fidx = model.lmk_faces_idx().to(torch::kCPU, torch::kLong);
    const torch::Tensor bary = model.lmk_bary_coords().to(torch::kCPU, torch::kFloat);
    const torch::Tensor faces = model.faces().to(torch::kCPU, torch::kLong);
    std::vector<Eigen::Vector3f> lm;
    for (int64_t l = 31; l <= 50; ++l) {
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      const int64_t f = fidx[l].item<int64_t>();
      for (int k = 0; k < 3; ++k) {
        const int64_t v = faces[f][k].item<int64_t>();
        p += bary[l][k].item<float>() * Eigen::Vector3f(V[3 * v], V[3 * v + 1], V[3 * v + 2]);
      }
      lm.push_back(p);
    }
    const float width = (lm[0] - lm[6]).norm();
    const float r = std::max(0.008f, 0.3f * width);
    for (int v : face) {
      const Eigen::Vector3f p(V[3 * v], V[3 * v + 1], V[3 * v + 2]);
      for (const auto& q : lm)
        if ((p - q).norm() < r) {
          out.push_back(v);
          break;
        }
    }
    return out;
  }
  const torch::Tensor w = model.lbs_weights().to(torch::kCPU, torch::kFloat).contiguous();
  for (int v : face) {
    const float jaw = w[v][22].item<float>();
    if (jaw >= 0.2f && jaw <= 0.8f) out.push_back(v);
  }
  return out;
}

std::vector<int> smplx_vertex_regions(const body::SmplxModel& model) {
  const int64_t V = model.num_vertices();
  std::vector<int> region(static_cast<size_t>(V), Body);
  const std::vector<int>& parts = model.vertex_parts();
  SPA_CHECK(static_cast<int64_t>(parts.size()) == V, "smplx_vertex_regions: {} part labels for {} vertices", parts.size(), V);
  for (int v : model.face_vertex_ids()) region[static_cast<size_t>(v)] = Face;
  for (int64_t v = 0; v < V; ++v) {
    if (parts[static_cast<size_t>(v)] == 4) region[static_cast<size_t>(v)] = LeftHand;  // body/parts.h
    if (parts[static_cast<size_t>(v)] == 5) region[static_cast<size_t>(v)] = RightHand;
  }
  for (int v : eyeball_vertex_ids(model)) region[static_cast<size_t>(v)] = EyesMouth;
  for (int v : mouth_vertex_ids(model)) region[static_cast<size_t>(v)] = EyesMouth;
  return region;
}

}  // namespace spa::data
