// Where points sit on the body model: per point, K body vertices and weights, to carry a field
// defined on the body's vertices (pose correctives, body_correctives.h) to an avatar's points or
// to a scan's samples. Shapes: N points, K anchors per point, V body vertices, B poses, C channels.
#pragma once
#include <torch/torch.h>

#include "spa/core/types.h"

namespace spa::avatar {

struct BodyAnchors {
  torch::Tensor vertices;  // [N,K] int64 body-vertex ids
  torch::Tensor weights;   // [N,K] float32; a row sums to 1 on the body, less off it, 0 for a point not anchored
  bool empty() const { return !vertices.defined(); }
  int64_t size() const { return empty() ? 0 : vertices.size(0); }
  BodyAnchors slice(int64_t begin, int64_t end) const;  // points [begin, end)
  BodyAnchors to(torch::Device device) const;
  // field [B,V,C] -> [B,N,C]: sum over k of weights[n,k] * field[b, vertices[n,k]].
  torch::Tensor gather(const torch::Tensor& field) const;
  // Rows of `a` then rows of `b` (both with the same K).
  static BodyAnchors cat(const BodyAnchors& a, const BodyAnchors& b);
};

// The closest point of a body surface (vertices [Vb,3], faces [F,3]) to each of `points` [N,3]:
// its face, barycentrics (area ratios, clamped; a degenerate face gives its nearest corner) and distance.
struct ClosestBodyPoints {
  VecXi faces;
  MatX3f barycentrics;
  VecXf distances;
};
ClosestBodyPoints closest_body_points(const MatX3f& points, const MatX3f& body_vertices, const MatX3i& body_faces);

// Points sampled on body faces (face_ids [N] into body_faces, -1 = on none: weight 0; barycentrics [N,3]). K = 3.
BodyAnchors anchors_on_faces(const MatX3i& body_faces, const VecXi& face_ids, const MatX3f& barycentrics);

// Points anywhere: their closest body point, weighted 1 up to `near` metres from the body and
// fading linearly to 0 at `far` (a field of the body should not move a skirt's hem). K = 3.
BodyAnchors anchors_by_distance(const MatX3f& points, const MatX3f& body_vertices, const MatX3i& body_faces, float near,
                                float far);

// Samples on another mesh (its faces [F,3]; face_ids [S], barycentrics [S,3]) whose vertices
// carry anchors (vertex_anchors, K each): the barycentric blend of its corners', K' = 3K.
BodyAnchors anchors_of_samples(const BodyAnchors& vertex_anchors, const MatX3i& faces, const VecXi& face_ids,
                               const MatX3f& barycentrics);

}  // namespace spa::avatar
