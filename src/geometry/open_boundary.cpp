#include "spa/geometry/open_boundary.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <array>
#include <map>
#include <unordered_map>

namespace spa::geometry {
namespace {

float distance_to_segment(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3f ab = b - a;
  const float l2 = ab.squaredNorm();
  const float t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0f, 1.0f) : 0.0f;
  return (a + t * ab - p).norm();
}

}  // namespace

std::vector<int64_t> weld_by_position(const MatX3f& V) {
  std::map<std::array<float, 3>, int64_t> id_of;
  std::vector<int64_t> ids(static_cast<size_t>(V.rows()));
  for (int64_t v = 0; v < V.rows(); ++v)
    ids[static_cast<size_t>(v)] =
        id_of.try_emplace({V(v, 0), V(v, 1), V(v, 2)}, static_cast<int64_t>(id_of.size())).first->second;
  return ids;
}

OpenBoundaryQuery::OpenBoundaryQuery(const MatX3f& vertices, const MatX3i& faces)
    : closest_(vertices, faces) {
  const int64_t F = faces.rows(), V = vertices.rows();
  const std::vector<int64_t> id = weld_by_position(vertices);
  // Undirected welded edge -> how many faces use it.
  std::unordered_map<uint64_t, int> uses;
  uses.reserve(static_cast<size_t>(3 * F));
  auto key = [&](int64_t f, int k) {
    uint64_t a = static_cast<uint64_t>(id[static_cast<size_t>(faces(f, k))]);
    uint64_t b = static_cast<uint64_t>(id[static_cast<size_t>(faces(f, (k + 1) % 3))]);
    if (a > b) std::swap(a, b);
    return (a << 32) | b;
  };
  for (int64_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) ++uses[key(f, k)];
  open_edge_bits_.assign(static_cast<size_t>(F), 0);
  open_vertex_.assign(static_cast<size_t>(V), 0);
  std::vector<char> open_welded(static_cast<size_t>(V), 0);
  for (int64_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k)
      if (uses[key(f, k)] == 1) {
        open_edge_bits_[static_cast<size_t>(f)] |= static_cast<uint8_t>(1u << k);
        open_welded[static_cast<size_t>(id[static_cast<size_t>(faces(f, k))])] = 1;
        open_welded[static_cast<size_t>(id[static_cast<size_t>(faces(f, (k + 1) % 3))])] = 1;
        ++open_edges_;
      }
  for (int64_t v = 0; v < V; ++v) open_vertex_[static_cast<size_t>(v)] = open_welded[static_cast<size_t>(id[static_cast<size_t>(v)])];
}

bool OpenBoundaryQuery::on_open_boundary(const ClosestPoint& c) const {
  const MatX3f& V = closest_.vertices();
  const MatX3i& F = closest_.faces();
  const int64_t f = c.face;
  float longest = 0;
  for (int k = 0; k < 3; ++k)
    longest = std::max(longest, (V.row(F(f, k)) - V.row(F(f, (k + 1) % 3))).norm());
  const float tol = 1e-4f * longest + 1e-7f;  // closest_point_on_triangle lands on the edge itself
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3f a = V.row(F(f, k)).transpose();
    if (open_vertex_[static_cast<size_t>(F(f, k))] && (c.point - a).norm() <= tol) return true;
    if (open_edge_bits_[static_cast<size_t>(f)] & (1u << k)) {
      const Eigen::Vector3f b = V.row(F(f, (k + 1) % 3)).transpose();
      if (distance_to_segment(c.point, a, b) <= tol) return true;
    }
  }
  return false;
}

std::vector<char> OpenBoundaryQuery::beyond_boundary(const MatX3f& points, float min_distance) const {
  std::vector<char> out(static_cast<size_t>(points.rows()), 0);
  if (open_edges_ == 0) return out;
  at::parallel_for(0, points.rows(), 256, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      const ClosestPoint c = closest_.query(points.row(i).transpose());
      out[static_cast<size_t>(i)] = c.distance > min_distance && on_open_boundary(c);
    }
  });
  return out;
}

}  // namespace spa::geometry
