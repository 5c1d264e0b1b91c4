// Hand points skinned with the body model's own weights (TrainOptions::hand_skinning = "body",
// issue #16): on bare hands the posed SMPL-X surface is already exact, and LBSNet at its size
// cannot hold the sharp weight boundaries between finger bones, so the avatar's fingers bent
// about a millimetre off. Points elsewhere keep LBSNet's weights (the paper's skinning).
// Shapes: N points, V vertices, F faces, J joints.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/core/types.h"

namespace spa::avatar {

// Fixed skinning for some points: where mask is 1 the point takes `weights` instead of LBSNet's.
struct FixedSkinning {
  torch::Tensor weights;  // [N,J] float32, rows sum to 1 (zeros where mask is 0)
  torch::Tensor mask;     // [N] float32, 1 = use weights, 0 = LBSNet
  bool empty() const { return !mask.defined(); }
  // LBSNet's weights [..., N, J] with the fixed rows put in their place.
  torch::Tensor blend(const torch::Tensor& lbs_weights) const;
  FixedSkinning slice(int64_t begin, int64_t end) const;  // points [begin, end)
  FixedSkinning to(torch::Device device) const;
};

// 1 for every body-model face on a hand (the majority of its corners in data's hand regions).
std::vector<uint8_t> hand_faces(const body::SmplxModel& model);

// Points on a mesh (face_ids [N] into faces [F,3], -1 = on none; barycentrics [N,3]) whose
// vertices carry weights [V,J]: the interpolated weights where face_on[face] is 1.
FixedSkinning interpolate_skinning(const torch::Tensor& vertex_weights, const MatX3i& faces,
                                   const std::vector<uint8_t>& face_on, const VecXi& face_ids,
                                   const MatX3f& barycentrics);

// The avatar's points sampled on the body model (face_ids [N] int64, -1 for garment points;
// barycentrics [N,3]): the body model's weights on its hand faces.
FixedSkinning hand_skinning_of_points(const body::SmplxModel& model, const torch::Tensor& face_ids,
                                      const torch::Tensor& barycentrics);

// Weights [V,J] at the vertices of another surface (e.g. the template scan) from the closest
// point of the posed body model (body_vertices [Vb,3], the model's faces and weights).
torch::Tensor closest_body_weights(const MatX3f& vertices, const MatX3f& body_vertices, const body::SmplxModel& model);

// The median distance from `vertices` to the posed body surface (body_vertices [Vb,3], faces
// [F,3]): how far a scan's hands sit from the body's. Bare hands: scanner noise and fit error
// (0.3 mm on spa's capture-like scans); gloves: their thickness. 0 for no vertices.
double median_distance_to_body(const MatX3f& vertices, const MatX3f& body_vertices, const MatX3i& faces);

}  // namespace spa::avatar
