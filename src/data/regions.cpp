#include "spa/data/regions.h"

#include <ATen/Parallel.h>

#include "point_tree.h"
#include "spa/core/error.h"

namespace spa::data {

const char* region_name(int r) {
  static const char* names[kNumRegions] = {"body", "face", "left_hand", "right_hand", "eyes_mouth"};
  SPA_CHECK(r >= 0 && r < kNumRegions, "region_name: region {} out of range [0, {})", r, kNumRegions);
  return names[r];
}

std::vector<float> region_face_weights(const MatX3i& faces, const VecXi& vertex_region,
                                       const std::array<float, kNumRegions>& weight) {
  std::vector<float> out(static_cast<size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    int r[3];
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      SPA_CHECK(v >= 0 && v < vertex_region.size(), "region_face_weights: face {} has vertex {} outside [0, {})", f, v,
                vertex_region.size());
      r[k] = vertex_region[v];
      SPA_CHECK(r[k] >= 0 && r[k] < kNumRegions, "region_face_weights: vertex {} has region {}", v, r[k]);
    }
    const int region = (r[1] == r[2] && r[1] != r[0]) ? r[1] : r[0];  // the first wins unless the others agree
    out[static_cast<size_t>(f)] = weight[static_cast<size_t>(region)];
  }
  return out;
}

VecXi region_labels(const MatX3f& points, const MatX3f& posed, const std::vector<int>& vertex_region) {
  SPA_CHECK(posed.rows() > 0, "region_labels: no SMPL-X vertices given");
  SPA_CHECK(static_cast<int64_t>(vertex_region.size()) == posed.rows(),
            "region_labels: vertex_region has {} entries, expected {} (one per posed SMPL-X vertex)",
            vertex_region.size(), posed.rows());
  SPA_CHECK(posed.allFinite(), "region_labels: posed SMPL-X vertices contain NaN or Inf");
  detail::PointTree tree(posed);
  const int64_t n = points.rows();
  VecXi out(n);
  at::parallel_for(0, n, 2048, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) out[i] = vertex_region[tree.nearest(points.row(i).data())];
  });
  return out;
}

}  // namespace spa::data
