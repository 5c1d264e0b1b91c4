#include "spa/avatar/semantic_samples.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "spa/avatar/shape_str.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/regions.h"

namespace spa::avatar {

std::vector<int> face_parts(const body::SmplxModel& model) {
  const auto& vp = model.vertex_parts();
  return data::majority_face_labels(to_matx3i(model.faces()), vp.data(), static_cast<int64_t>(vp.size()),
                                    body::kNumParts, "face_parts");
}

torch::Tensor place_samples(const torch::Tensor& faces, const torch::Tensor& vertices, const torch::Tensor& face_ids,
                            const torch::Tensor& barycentrics) {
  const auto tri = faces.to(vertices.device(), torch::kInt64).index_select(0, face_ids.to(vertices.device()));  // [N,3]
  const auto corners = vertices.index_select(0, tri.reshape({-1})).view({-1, 3, 3});  // [N,3 corners,3]
  return (barycentrics.to(vertices.device(), vertices.scalar_type()).unsqueeze(-1) * corners).sum(1);
}

SemanticSamples semantic_samples(const body::SmplxModel& model, const torch::Tensor& vertices,
                                 const SemanticSampleOptions& o) {
  SPA_CHECK(o.n > 0, "semantic_samples: n must be positive, got {}", o.n);
  SPA_CHECK(vertices.dim() == 2 && vertices.size(0) == model.num_vertices() && vertices.size(1) == 3,
            "semantic_samples: vertices must be [{},3], got {}", model.num_vertices(), shape_str(vertices.sizes()));
  const auto faces = model.faces().to(torch::kCPU, torch::kInt64).contiguous();
  const auto vt = model.v_template().to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t F = faces.size(0);
  SPA_CHECK(o.face_weights.empty() || static_cast<int64_t>(o.face_weights.size()) == F,
            "semantic_samples: {} face weights for the {} faces of '{}'", o.face_weights.size(), F, model.source());
  std::vector<char> excluded(F, 0);
  if (o.exclude_eyeballs)
    for (int f : model.eyeball_face_ids()) excluded.at(f) = 1;

  // Cumulative area on the rest template (double: 20k faces of ~1e-5 m^2 each).
  const auto* fp = faces.data_ptr<int64_t>();
  const auto* v = vt.data_ptr<double>();
  std::vector<double> cdf(F);
  double acc = 0;
  for (int64_t i = 0; i < F; ++i) {
    if (!excluded[i]) {
      const double* a = v + 3 * fp[3 * i];
      const double* b = v + 3 * fp[3 * i + 1];
      const double* c = v + 3 * fp[3 * i + 2];
      const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2], z = e1[0] * e2[1] - e1[1] * e2[0];
      const double w = o.face_weights.empty() ? 1.0 : o.face_weights[static_cast<size_t>(i)];
      SPA_CHECK(std::isfinite(w) && w >= 0, "semantic_samples: face weight {} of face {} is not finite and >= 0", w, i);
      acc += 0.5 * std::sqrt(x * x + y * y + z * z) * w;
    }
    cdf[i] = acc;
  }
  SPA_CHECK(acc > 0, "semantic_samples: the body model '{}' has zero surface area", model.source());

  // Own generator and uniform mapping (no std:: distributions), so the pairs are the same on
  // every standard library and machine.
  std::mt19937_64 rng(o.seed ^ 0x5eed5a3a11ull);
  auto uniform = [&] { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); };
  const auto parts = face_parts(model);
  SemanticSamples s;
  s.face_ids = torch::empty({o.n}, torch::kInt64);
  s.barycentrics = torch::empty({o.n, 3}, torch::kFloat32);
  s.labels = torch::empty({o.n}, torch::kInt64);
  auto* fid = s.face_ids.data_ptr<int64_t>();
  auto* bary = s.barycentrics.data_ptr<float>();
  auto* lab = s.labels.data_ptr<int64_t>();
  for (int64_t i = 0; i < o.n; ++i) {
    const double r = uniform() * acc;
    int64_t f = std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin();
    f = std::min(f, F - 1);
    while (excluded[f] && f > 0) --f;  // r landed on a zero-width step: take the face that owns it
    const double u = std::sqrt(uniform()), w = uniform();
    const double b0 = 1 - u, b1 = u * (1 - w), b2 = u * w;  // uniform on the triangle
    fid[i] = f;
    bary[3 * i] = static_cast<float>(b0);
    bary[3 * i + 1] = static_cast<float>(b1);
    bary[3 * i + 2] = static_cast<float>(b2);
    lab[i] = parts[f];
  }
  s.positions = place_samples(faces, vertices.to(torch::kFloat32), s.face_ids, s.barycentrics);
  return s;
}

}  // namespace spa::avatar
