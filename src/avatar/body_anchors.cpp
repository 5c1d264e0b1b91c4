#include "spa/avatar/body_anchors.h"

#include <Eigen/Geometry>

#include <algorithm>

#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"
#include "spa/geometry/closest_point.h"

namespace spa::avatar {

BodyAnchors BodyAnchors::slice(int64_t begin, int64_t end) const {
  if (empty()) return {};
  return {vertices.slice(0, begin, end), weights.slice(0, begin, end)};
}

BodyAnchors BodyAnchors::to(torch::Device device) const {
  if (empty()) return {};
  return {vertices.to(device), weights.to(device)};
}

torch::Tensor BodyAnchors::gather(const torch::Tensor& field) const {
  SPA_CHECK(!empty() && field.dim() == 3, "BodyAnchors::gather: field {} for anchors {}", shape_str(field.sizes()),
            empty() ? "undefined" : shape_str(vertices.sizes()));
  const int64_t B = field.size(0), C = field.size(2), N = vertices.size(0), K = vertices.size(1);
  const auto picked = field.index_select(1, vertices.reshape({-1})).view({B, N, K, C});
  return (picked * weights.unsqueeze(0).unsqueeze(-1)).sum(2);
}

BodyAnchors BodyAnchors::cat(const BodyAnchors& a, const BodyAnchors& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  SPA_CHECK(a.vertices.size(1) == b.vertices.size(1), "BodyAnchors::cat: K = {} and {}", a.vertices.size(1),
            b.vertices.size(1));
  return {torch::cat({a.vertices, b.vertices}), torch::cat({a.weights, b.weights})};
}

ClosestBodyPoints closest_body_points(const MatX3f& points, const MatX3f& body_vertices, const MatX3i& body_faces) {
  const geometry::ClosestPointQuery query(body_vertices, body_faces);
  const auto hits = query.query_all(points);
  const int64_t N = points.rows();
  ClosestBodyPoints out{VecXi(N), MatX3f(N, 3), VecXf(N)};
  for (int64_t i = 0; i < N; ++i) {
    const auto& h = hits[static_cast<size_t>(i)];
    out.faces[i] = static_cast<int>(h.face);
    out.distances[i] = h.distance;
    const Eigen::Vector3f a = body_vertices.row(body_faces(h.face, 0)), b = body_vertices.row(body_faces(h.face, 1)),
                          c = body_vertices.row(body_faces(h.face, 2));
    const Eigen::Vector3f n = (b - a).cross(c - a);
    const float nn = n.squaredNorm();
    const float longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    Eigen::Vector3f l = Eigen::Vector3f::Zero();
    if (!(nn > 1e-6f * longest * longest)) {  // (almost) no area, e.g. a collapsed fingertip cap
      const float d[3] = {(h.point - a).squaredNorm(), (h.point - b).squaredNorm(), (h.point - c).squaredNorm()};
      l[static_cast<int>(std::min_element(d, d + 3) - d)] = 1.0f;
    } else {
      l[0] = (c - b).cross(h.point - b).dot(n) / nn;
      l[1] = (a - c).cross(h.point - c).dot(n) / nn;
      l[2] = 1.0f - l[0] - l[1];
      l = l.cwiseMax(0.0f);
      l /= std::max(l.sum(), 1e-12f);
    }
    out.barycentrics.row(i) = l.transpose();
  }
  return out;
}

BodyAnchors anchors_on_faces(const MatX3i& body_faces, const VecXi& face_ids, const MatX3f& barycentrics) {
  const int64_t N = face_ids.size();
  SPA_CHECK(barycentrics.rows() == N, "anchors_on_faces: {} face ids but {} barycentrics", N, barycentrics.rows());
  BodyAnchors a{torch::zeros({N, 3}, torch::kInt64), torch::zeros({N, 3})};
  auto v = a.vertices.accessor<int64_t, 2>();
  auto w = a.weights.accessor<float, 2>();
  for (int64_t i = 0; i < N; ++i) {
    const int f = face_ids[i];
    if (f < 0) continue;
    SPA_CHECK(f < body_faces.rows(), "anchors_on_faces: face id {} of point {} is outside [0, {})", f, i,
              body_faces.rows());
    for (int k = 0; k < 3; ++k) {
      v[i][k] = body_faces(f, k);
      w[i][k] = barycentrics(i, k);
    }
  }
  return a;
}

BodyAnchors anchors_by_distance(const MatX3f& points, const MatX3f& body_vertices, const MatX3i& body_faces, float near,
                                float far) {
  SPA_CHECK(near >= 0 && far > near, "anchors_by_distance: need 0 <= near < far, got near {} far {}", near, far);
  const auto hits = closest_body_points(points, body_vertices, body_faces);
  auto a = anchors_on_faces(body_faces, hits.faces, hits.barycentrics);
  auto w = a.weights.accessor<float, 2>();
  for (int64_t i = 0; i < points.rows(); ++i) {
    const float fade = std::clamp((far - hits.distances[i]) / (far - near), 0.0f, 1.0f);
    for (int k = 0; k < 3; ++k) w[i][k] *= fade;
  }
  return a;
}

BodyAnchors anchors_of_samples(const BodyAnchors& vertex_anchors, const MatX3i& faces, const VecXi& face_ids,
                               const MatX3f& barycentrics) {
  SPA_CHECK(!vertex_anchors.empty(), "anchors_of_samples: the mesh's vertices have no anchors");
  const int64_t S = face_ids.size(), K = vertex_anchors.vertices.size(1), V = vertex_anchors.size();
  SPA_CHECK(barycentrics.rows() == S, "anchors_of_samples: {} face ids but {} barycentrics", S, barycentrics.rows());
  std::vector<int64_t> corner(static_cast<size_t>(S * 3));
  auto bary = torch::empty({S, 3});
  auto b = bary.accessor<float, 2>();
  for (int64_t i = 0; i < S; ++i) {
    const int f = face_ids[i];
    SPA_CHECK(f >= 0 && f < faces.rows(), "anchors_of_samples: face id {} of sample {} is outside [0, {})", f, i,
              faces.rows());
    for (int k = 0; k < 3; ++k) {
      SPA_CHECK(faces(f, k) >= 0 && faces(f, k) < V, "anchors_of_samples: face {} has vertex {} outside [0, {})", f,
                faces(f, k), V);
      corner[static_cast<size_t>(3 * i + k)] = faces(f, k);
      b[i][k] = barycentrics(i, k);
    }
  }
  const auto idx = torch::from_blob(corner.data(), {S * 3}, torch::kInt64).to(vertex_anchors.vertices.device());
  BodyAnchors out;
  out.vertices = vertex_anchors.vertices.index_select(0, idx).view({S, 3 * K});
  out.weights = (vertex_anchors.weights.index_select(0, idx).view({S, 3, K}) *
                 bary.to(vertex_anchors.weights.device()).unsqueeze(-1))
                    .view({S, 3 * K});
  return out;
}

}  // namespace spa::avatar
