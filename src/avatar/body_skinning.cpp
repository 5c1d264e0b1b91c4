#include "spa/avatar/body_skinning.h"

#include <algorithm>

#include "spa/avatar/body_anchors.h"
#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/regions.h"
#include "spa/geometry/closest_point.h"

namespace spa::avatar {

torch::Tensor FixedSkinning::blend(const torch::Tensor& lbs_weights) const {
  SPA_CHECK(!empty() && lbs_weights.dim() >= 2 && weights.dim() == 2 && mask.dim() == 1 &&
                weights.size(0) == mask.size(0) && lbs_weights.size(-2) == mask.size(0) &&
                lbs_weights.size(-1) == weights.size(1),
            "fixed skinning {} / {} for LBSNet weights {}", empty() ? "undefined" : shape_str(mask.sizes()),
            weights.defined() ? shape_str(weights.sizes()) : "undefined", shape_str(lbs_weights.sizes()));
  const auto m = mask.unsqueeze(-1);  // [N,1]
  return lbs_weights * (1 - m) + weights * m;
}

FixedSkinning FixedSkinning::slice(int64_t begin, int64_t end) const {
  if (empty()) return {};
  return {weights.slice(0, begin, end), mask.slice(0, begin, end)};
}

FixedSkinning FixedSkinning::to(torch::Device device) const {
  if (empty()) return {};
  return {weights.to(device), mask.to(device)};
}

std::vector<uint8_t> hand_faces(const body::SmplxModel& model) {
  const std::vector<int> vr = data::smplx_vertex_regions(model);
  return data::hand_face_mask(to_matx3i(model.faces()), vr.data(), static_cast<int64_t>(vr.size()), "hand_faces");
}

FixedSkinning interpolate_skinning(const torch::Tensor& vertex_weights, const MatX3i& faces,
                                   const std::vector<uint8_t>& face_on, const VecXi& face_ids,
                                   const MatX3f& barycentrics) {
  const int64_t N = face_ids.size(), V = vertex_weights.size(0), J = vertex_weights.size(1);
  SPA_CHECK(barycentrics.rows() == N, "interpolate_skinning: {} face ids but {} barycentrics", N, barycentrics.rows());
  SPA_CHECK(static_cast<int64_t>(face_on.size()) == faces.rows(), "interpolate_skinning: {} face flags for {} faces",
            face_on.size(), faces.rows());
  const torch::Tensor W = vertex_weights.to(torch::kFloat32).contiguous();
  const float* w = W.data_ptr<float>();
  FixedSkinning s;
  s.weights = torch::zeros({N, J});
  s.mask = torch::zeros({N});
  float* out = s.weights.data_ptr<float>();
  float* m = s.mask.data_ptr<float>();
  for (int64_t i = 0; i < N; ++i) {
    const int f = face_ids[i];
    if (f < 0) continue;
    SPA_CHECK(f < faces.rows(), "interpolate_skinning: face id {} of point {} is outside [0, {})", f, i, faces.rows());
    if (!face_on[static_cast<size_t>(f)]) continue;
    m[i] = 1.0f;
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      SPA_CHECK(v >= 0 && v < V, "interpolate_skinning: face {} has vertex {} outside [0, {})", f, v, V);
      const float b = barycentrics(i, k);
      for (int64_t j = 0; j < J; ++j) out[i * J + j] += b * w[v * J + j];
    }
  }
  return s;
}

FixedSkinning hand_skinning_of_points(const body::SmplxModel& model, const torch::Tensor& face_ids,
                                      const torch::Tensor& barycentrics) {
  const torch::Tensor fi = face_ids.to(torch::kCPU, torch::kInt32).contiguous();
  const VecXi ids = Eigen::Map<const VecXi>(fi.data_ptr<int32_t>(), fi.size(0));
  return interpolate_skinning(model.lbs_weights(), to_matx3i(model.faces()), hand_faces(model), ids,
                              to_matx3f(barycentrics.to(torch::kCPU, torch::kFloat32)));
}

torch::Tensor closest_body_weights(const MatX3f& vertices, const MatX3f& body_vertices, const body::SmplxModel& model) {
  const MatX3i faces = to_matx3i(model.faces());
  const auto hits = closest_body_points(vertices, body_vertices, faces);
  return interpolate_skinning(model.lbs_weights(), faces, std::vector<uint8_t>(static_cast<size_t>(faces.rows()), 1),
                              hits.faces, hits.barycentrics)
      .weights;
}

double median_distance_to_body(const MatX3f& vertices, const MatX3f& body_vertices, const MatX3i& faces) {
  if (vertices.rows() == 0) return 0;
  const geometry::ClosestPointQuery query(body_vertices, faces);
  const auto hits = query.query_all(vertices);
  std::vector<float> d(hits.size());
  for (size_t i = 0; i < hits.size(); ++i) d[i] = hits[i].distance;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace spa::avatar
