#include "spa/avatar/semantic_samples.h"

#include "spa/avatar/shape_str.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/regions.h"
#include "spa/geometry/surface_sampling.h"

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
  const int64_t F = model.num_faces();
  SPA_CHECK(o.face_weights.empty() || static_cast<int64_t>(o.face_weights.size()) == F,
            "semantic_samples: {} face weights for the {} faces of '{}'", o.face_weights.size(), F, model.source());
  // Area-weighted (face, barycentric) pairs on the rest template (areas in double: 20k faces of
  // ~1e-5 m^2 each), eyeballs excluded by a zero weight; the generator is std::mt19937_64 with its
  // own uniform mapping, the same on every standard library and machine.
  geometry::SampleOptions so(geometry::SampleStream::Mt64);
  so.double_areas = true;
  so.face_weights = o.face_weights;
  if (o.exclude_eyeballs) {
    if (so.face_weights.empty()) so.face_weights.assign(static_cast<size_t>(F), 1.0f);
    for (int f : model.eyeball_face_ids()) so.face_weights.at(static_cast<size_t>(f)) = 0;
  }
  Mesh rest;
  rest.vertices = to_matx3f(model.v_template());
  rest.faces = to_matx3i(model.faces());
  const geometry::SurfaceSamples g = geometry::sample_surface(rest, o.n, o.seed ^ 0x5eed5a3a11ull, so);
  const auto parts = face_parts(model);
  SemanticSamples s;
  s.face_ids = torch::empty({o.n}, torch::kInt64);
  s.barycentrics = torch::from_blob(const_cast<float*>(g.barycentrics.data()), {o.n, 3}, torch::kFloat32).clone();
  s.labels = torch::empty({o.n}, torch::kInt64);
  auto* fid = s.face_ids.data_ptr<int64_t>();
  auto* lab = s.labels.data_ptr<int64_t>();
  for (int64_t i = 0; i < o.n; ++i) {
    fid[i] = g.face_ids[i];
    lab[i] = parts[static_cast<size_t>(g.face_ids[i])];
  }
  const auto faces = model.faces().to(torch::kCPU, torch::kInt64).contiguous();
  s.positions = place_samples(faces, vertices.to(torch::kFloat32), s.face_ids, s.barycentrics);
  return s;
}

}  // namespace spa::avatar
