// Scan regions for the region-weighted losses (docs/METHOD.md section 4, (ref) weights per region:
// body, face, hands, eyes + mouth). A scan point takes the region of its nearest posed SMPL-X
// vertex. Shapes: N points, V SMPL-X vertices.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/types.h"

namespace spa::body {
class SmplxModel;
}

namespace spa::data {

enum Region { Body = 0, Face = 1, LeftHand = 2, RightHand = 3, EyesMouth = 4 };
constexpr int kNumRegions = 5;
const char* region_name(int region);

// Region of each of the N points: that of the nearest of the V posed SMPL-X vertices.
// points [N,3], posed_smplx_vertices [V,3], vertex_region [V] -> [N].
VecXi region_labels(const MatX3f& points, const MatX3f& posed_smplx_vertices, const std::vector<int>& vertex_region);

// Label of every face [F] from its corners' labels vertex_label[V] (each in [0, num_labels)): the
// first corner's, unless the other two agree on another. The one rule behind region_face_weights
// and avatar::face_parts. `who` names the caller in errors.
std::vector<int> majority_face_labels(const MatX3i& faces, const int* vertex_label, int64_t num_vertices,
                                      int num_labels, const char* who);

// Per-face area multipliers for region-weighted sampling (part-aware point budgets): face f gets
// weight[region] of its region, the majority of its three vertices' regions (ties: the first
// vertex's). faces [F,3] indices into vertex_region -> [F].
std::vector<float> region_face_weights(const MatX3i& faces, const VecXi& vertex_region,
                                       const std::array<float, kNumRegions>& weight);

inline bool is_hand(int region) { return region == LeftHand || region == RightHand; }

// 1 for every face [F] on a hand: the majority of its corners' regions (majority_face_labels)
// is a hand. faces [F,3] indices into vertex_region [V]; `who` names the caller in errors.
std::vector<uint8_t> hand_face_mask(const MatX3i& faces, const int* vertex_region, int64_t num_vertices,
                                    const char* who);

// Region of every model vertex [V]: left / right hand from the part table (body/parts.h parts 4
// and 5), face from face_vertex_ids(), eyes + mouth = eyeball vertices (dominant weight on the
// eye joints 23, 24) and the lips (face vertices near the mouth landmarks, or where the jaw
// weight blends with the head's when the model has no landmarks); everything else is body.
std::vector<int> smplx_vertex_regions(const body::SmplxModel& model);

// The lips: face vertices within max(8 mm, 0.3 x mouth width) of a mouth landmark (landmarks
// 31..50 of the 51-point set, 31 and 37 the corners), or, without landmarks, front face vertices
// where the jaw weight blends with the head's (0.2..0.8).
std::vector<int> mouth_vertex_ids(const body::SmplxModel& model);
// Eyeball vertices: at least half their LBS weight on the eye joints 23 and 24.
std::vector<int> eyeball_vertex_ids(const body::SmplxModel& model);

}  // namespace spa::data
