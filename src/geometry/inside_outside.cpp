#include "spa/geometry/inside_outside.h"

#include <ATen/Parallel.h>

#include <algorithm>

#include "spa/core/error.h"
#include "spa/geometry/embree_scene.h"

namespace spa::geometry {

Eigen::Vector3f GridSpec::center(int i, int j, int k) const {
  const Eigen::Vector3f h = box.sizes().cwiseQuotient(Eigen::Vector3f(n[0], n[1], n[2]));
  return box.min() + Eigen::Vector3f(i + 0.5f, j + 0.5f, k + 0.5f).cwiseProduct(h);
}

std::vector<uint8_t> grid_inside(const MatX3f& V, const MatX3i& F, const GridSpec& g) {
  SPA_CHECK(g.n[0] >= 1 && g.n[1] >= 1 && g.n[2] >= 1, "grid_inside: grid needs >= 1 cell per axis, got {}x{}x{}",
            g.n[0], g.n[1], g.n[2]);
  SPA_CHECK(!g.box.isEmpty(), "grid_inside: the grid box is empty");
  const EmbreeScene scene = EmbreeScene::triangles(V, F);
  Eigen::AlignedBox3f mesh_box;
  for (int64_t i = 0; i < V.rows(); ++i) mesh_box.extend(Eigen::Vector3f(V.row(i)));
  const Eigen::AlignedBox3f all = mesh_box.merged(g.box);
  const float extent = std::max(all.sizes().maxCoeff(), 1e-6f);
  std::vector<uint8_t> votes(g.count(), 0);
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const float start = all.min()[a] - 0.01f * extent;
    const float step = extent * 1e-6f;  // skip past a hit; a second triangle at the same t is the same crossing
    at::parallel_for(0, int64_t(g.n[b]) * g.n[c], 16, [&](int64_t l0, int64_t l1) {
      std::vector<float> hits;
      for (int64_t line = l0; line < l1; ++line) {
        int idx[3];
        idx[b] = static_cast<int>(line % g.n[b]);
        idx[c] = static_cast<int>(line / g.n[b]);
        idx[a] = 0;
        Eigen::Vector3f org = g.center(idx[0], idx[1], idx[2]);
        org[a] = start;
        hits.clear();
        float tnear = 0;
        for (int guard = 0; guard < 100000; ++guard) {
          RTCRayHit rh;
          if (!intersect1(scene.scene(), org, Eigen::Vector3f::Unit(a), tnear, &rh)) break;
          hits.push_back(rh.ray.tfar);
          tnear = rh.ray.tfar + step;
        }
        // Walk the cells along the line: inside iff an odd number of crossings lie before the centre.
        size_t h = 0;
        for (int i = 0; i < g.n[a]; ++i) {
          idx[a] = i;
          const float t = g.center(idx[0], idx[1], idx[2])[a] - start;
          while (h < hits.size() && hits[h] < t) ++h;
          if (h % 2 == 1) ++votes[g.index(idx[0], idx[1], idx[2])];
        }
      }
    });
  }
  for (auto& v : votes) v = v >= 2;
  return votes;
}

}  // namespace spa::geometry
