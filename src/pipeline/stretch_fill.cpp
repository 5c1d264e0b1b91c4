#include "spa/pipeline/stretch_fill.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "spa/core/error.h"
#include "spa/geometry/knn.h"
#include "spa/pipeline/composite_avatar.h"

namespace spa::pipeline {

StretchGraph stretch_graph(const MatX3f& rest, const MatX3f& rest_normals, const StretchFillOptions& o) {
  SPA_CHECK(rest_normals.rows() == rest.rows(), "stretch fill: {} rest normals for {} rest points",
            rest_normals.rows(), rest.rows());
  SPA_CHECK(o.neighbours >= 1, "stretch fill: neighbours {} must be >= 1", o.neighbours);
  StretchGraph g;
  const int64_t N = rest.rows();
  if (N < 2) return g;
  const int k = static_cast<int>(std::min<int64_t>(o.neighbours + 1, N));  // + the point itself
  const geometry::KdTree tree(rest);
  std::vector<int64_t> idx(size_t(N) * k);
  std::vector<float> d2(size_t(N) * k);
  at::parallel_for(0, N, 1024, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) tree.knn(rest.row(i).data(), k, &idx[size_t(i) * k], &d2[size_t(i) * k]);
  });
  // The spacing along the sheets: each point's nearest neighbour facing its way (a thin shell's
  // other side, 3 mm behind, is nearer than its neighbours on its own side).
  std::vector<float> nearest;
  nearest.reserve(static_cast<size_t>(N));
  for (int64_t i = 0; i < N; ++i)
    for (int s = 1; s < k; ++s) {
      const int64_t j = idx[size_t(i) * k + s];
      if (j >= 0 && rest_normals.row(i).dot(rest_normals.row(j)) >= o.min_normal_dot) {
        nearest.push_back(std::sqrt(d2[size_t(i) * k + s]));
        break;
      }
    }
  if (nearest.empty()) return g;
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  g.spacing = nearest[nearest.size() / 2];
  const float max_len = static_cast<float>(o.max_rest_length * g.spacing);
  std::vector<std::pair<int32_t, int32_t>> edges;
  edges.reserve(size_t(N) * (k - 1));
  for (int64_t i = 0; i < N; ++i)
    for (int s = 1; s < k; ++s) {
      const int64_t j = idx[size_t(i) * k + s];
      if (j < 0 || j == i || std::sqrt(d2[size_t(i) * k + s]) > max_len) continue;
      if (rest_normals.row(i).dot(rest_normals.row(j)) < o.min_normal_dot) continue;  // a sheet's two sides
      edges.emplace_back(static_cast<int32_t>(std::min(i, j)), static_cast<int32_t>(std::max(i, j)));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  g.a.resize(edges.size());
  g.b.resize(edges.size());
  g.rest_length.resize(edges.size());
  for (size_t e = 0; e < edges.size(); ++e) {
    g.a[e] = edges[e].first;
    g.b[e] = edges[e].second;
    g.rest_length[e] = (rest.row(edges[e].first) - rest.row(edges[e].second)).norm();
  }
  return g;
}

StretchFillStats fill_stretched_gaps(const StretchGraph& g, const MatXf& weights, const StretchFillOptions& o,
                                     PosedComposite* posed) {
  const MatX3f& p = posed->points;
  const MatX3f& n = posed->normals;
  const int64_t N = p.rows();
  SPA_CHECK(n.rows() == N && posed->labels.rows() == N, "stretch fill: {} points but {} normals and {} labels", N,
            n.rows(), posed->labels.rows());
  SPA_CHECK(weights.rows() == N, "stretch fill: {} rows of skinning weights for {} points", weights.rows(), N);
  const bool colours = posed->colors.rows() > 0;
  SPA_CHECK(!colours || posed->colors.rows() == N, "stretch fill: {} colours for {} points", posed->colors.rows(), N);
  const int64_t E = static_cast<int64_t>(g.a.size());
  for (int64_t e = 0; e < E; ++e)  // cheap next to the pass below, and a stale graph must not read out of bounds
    SPA_CHECK(g.b[e] < N, "stretch fill: the rest graph has point {}, the posed points only {}", g.b[e], N);
  // Pass 1: how many points each edge gets.
  const float min_gap = static_cast<float>(o.min_gap * g.spacing);
  const float target = static_cast<float>(g.spacing);
  std::vector<int32_t> count(static_cast<size_t>(E) + 1, 0);
  at::parallel_for(0, E, 4096, [&](int64_t begin, int64_t end) {
    for (int64_t e = begin; e < end; ++e) {
      const int32_t i = g.a[e], j = g.b[e];
      const Eigen::Vector3f d = p.row(j) - p.row(i);
      const float len = d.norm();
      if (len <= o.stretch * g.rest_length[e] || len <= min_gap) continue;
      if (n.row(i).dot(n.row(j)) < o.min_normal_dot) continue;
      if (std::abs(n.row(i).dot(d)) > o.max_edge_normal_cos * len ||
          std::abs(n.row(j).dot(d)) > o.max_edge_normal_cos * len)
        continue;
      if ((weights.row(i) - weights.row(j)).cwiseAbs().sum() > o.max_weight_change) continue;
      count[e] = std::min(o.max_points_per_edge, static_cast<int>(std::ceil(len / target)) - 1);
    }
  });
  StretchFillStats st;
  std::vector<int64_t> offset(static_cast<size_t>(E) + 1, 0);
  for (int64_t e = 0; e < E; ++e) {
    offset[e + 1] = offset[e] + std::max(0, count[e]);
    st.stretched_edges += count[e] > 0;
  }
  st.added_points = offset[E];
  if (st.added_points == 0) return st;
  // Pass 2: the points, linear between the posed ends (normals renormalised).
  const int64_t M = N + st.added_points;
  posed->points.conservativeResize(M, 3);
  posed->normals.conservativeResize(M, 3);
  posed->labels.conservativeResize(M);
  if (colours) posed->colors.conservativeResize(M, 3);
  at::parallel_for(0, E, 4096, [&](int64_t begin, int64_t end) {
    for (int64_t e = begin; e < end; ++e) {
      const int c = count[e];
      for (int s = 1; s <= c; ++s) {
        const float t = float(s) / float(c + 1);
        const int32_t i = g.a[e], j = g.b[e];
        const int64_t r = N + offset[e] + s - 1;
        posed->points.row(r) = (1 - t) * posed->points.row(i) + t * posed->points.row(j);
        posed->normals.row(r) = ((1 - t) * posed->normals.row(i) + t * posed->normals.row(j)).normalized();
        posed->labels[r] = t < 0.5f ? posed->labels[i] : posed->labels[j];
        if (colours) posed->colors.row(r) = (1 - t) * posed->colors.row(i) + t * posed->colors.row(j);
      }
    }
  });
  return st;
}

}  // namespace spa::pipeline
