#include "spa/data/regions.h"

#include <ATen/Parallel.h>

#include "spa/geometry/knn.h"
#include "spa/core/error.h"

namespace spa::data {

const char* region_name(int r) {
  static const char* names[kNumRegions] = {"body", "face", "left_hand", "right_hand", "eyes_mouth"};
  SPA_CHECK(r >= 0 && r < kNumRegions, "region_name: region {} out of range [0, {})", r, kNumRegions);
  return names[r];
}

std::vector<int> majority_face_labels(const MatX3i& faces, const int* vertex_label, int64_t num_vertices,
                                      int num_labels, const char* who) {
  std::vector<int> out(static_cast<size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    int r[3];
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      SPA_CHECK(v >= 0 && v < num_vertices, "{}: face {} has vertex {} outside [0, {})", who, f, v, num_vertices);
      r[k] = vertex_label[v];
      SPA_CHECK(r[k] >= 0 && r[k] < num_labels, "{}: vertex {} has label {} outside [0, {})", who, v, r[k], num_labels);
    }
    out[static_cast<size_t>(f)] = (r[1] == r[2] && r[1] != r[0]) ? r[1] : r[0];  // the first wins unless the others agree
  }
  return out;
}

std::vector<float> region_face_weights(const MatX3i& faces, const VecXi& vertex_region,
                                       const std::array<float, kNumRegions>& weight) {
  const std::vector<int> region =
      majority_face_labels(faces, vertex_region.data(), vertex_region.size(), kNumRegions, "region_face_weights");
  std::vector<float> out(region.size());
  for (size_t f = 0; f < region.size(); ++f) out[f] = weight[static_cast<size_t>(region[f])];
  return out;
}

std::vector<uint8_t> hand_face_mask(const MatX3i& faces, const int* vertex_region, int64_t num_vertices,
                                    const char* who) {
  const std::vector<int> region = majority_face_labels(faces, vertex_region, num_vertices, kNumRegions, who);
  std::vector<uint8_t> out(region.size());
  for (size_t f = 0; f < region.size(); ++f) out[f] = is_hand(region[f]);
  return out;
}

VecXi region_labels(const MatX3f& points, const MatX3f& posed, const std::vector<int>& vertex_region) {
  SPA_CHECK(posed.rows() > 0, "region_labels: no SMPL-X vertices given");
  SPA_CHECK(static_cast<int64_t>(vertex_region.size()) == posed.rows(),
            "region_labels: vertex_region has {} entries, expected {} (one per posed SMPL-X vertex)",
            vertex_region.size(), posed.rows());
  SPA_CHECK(posed.allFinite(), "region_labels: posed SMPL-X vertices contain NaN or Inf");
  geometry::KdTree tree(posed);
  const int64_t n = points.rows();
  VecXi out(n);
  at::parallel_for(0, n, 2048, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) out[i] = vertex_region[tree.nearest(points.row(i).data())];
  });
  return out;
}

}  // namespace spa::data
