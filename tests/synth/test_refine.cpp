#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>

#include "../../src/synth/refine_mesh.h"
#include "spa/core/mesh.h"

namespace spa::synth {
namespace {

TEST(Refine, LongestEdgeBisectionKeepsSurfaceAndOrientation) {
  // A tetrahedron (closed, outward CCW).
  MatX3f V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  MatX3i F(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const detail::Refined r = detail::refine_longest_edges(V, F, 400);
  EXPECT_GE(r.faces.rows(), 400);
  EXPECT_LE(r.faces.rows(), 401);
  const MatX3f W = r.apply(V);
  ASSERT_EQ(W.rows(), r.num_vertices());
  EXPECT_TRUE(W.topRows(4).isApprox(V));
  // Total area and signed volume are unchanged: every new vertex lies on an original face and
  // every new face keeps the orientation.
  const VecXf a0 = face_areas(V, F), a1 = face_areas(W, r.faces);
  EXPECT_NEAR(a1.sum(), a0.sum(), 1e-5);
  auto volume = [](const MatX3f& P, const MatX3i& T) {
    double v = 0;
    for (int64_t f = 0; f < T.rows(); ++f)
      v += P.row(T(f, 0)).cast<double>().dot(P.row(T(f, 1)).cast<double>().cross(P.row(T(f, 2)).cast<double>())) / 6;
    return v;
  };
  EXPECT_NEAR(volume(W, r.faces), volume(V, F), 1e-6);
  for (const auto& st : r.stencil) {
    float s = 0;
    for (const auto& [i, w] : st) {
      s += w;
      EXPECT_GE(w, 0.0f);
    }
    EXPECT_NEAR(s, 1.0f, 1e-5f);
  }
  // Closed manifold stays closed: every edge has exactly two faces.
  std::map<std::pair<int, int>, int> edges;
  for (int64_t f = 0; f < r.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = r.faces(f, k), b = r.faces(f, (k + 1) % 3);
      edges[{std::min(a, b), std::max(a, b)}]++;
    }
  for (const auto& [e, n] : edges) ASSERT_EQ(n, 2);
  // Longest edges go first: the longest remaining edge is much shorter than the original.
  float longest = 0;
  for (const auto& [e, n] : edges) longest = std::max(longest, (W.row(e.first) - W.row(e.second)).norm());
  EXPECT_LT(longest, 0.3f);
  // No refinement asked: unchanged.
  EXPECT_EQ(detail::refine_longest_edges(V, F, 0).faces, F);
}

}  // namespace
}  // namespace spa::synth
