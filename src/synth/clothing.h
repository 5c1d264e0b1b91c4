// Private to src/data: the clothed canonical surface of a synthetic subject (docs/METHOD.md section
// 11) and its posing. The body model's rest mesh is refined to the target resolution; garments
// (shirt, trousers or a skirt, shoes, hair) are offsets along the rest normals with a smoothed
// thickness field, a skirt is a separate flared shell skinned by blending pelvis and hip weights
// (so it does not tear between the legs); everything is posed by LBS with the body model's A
// transforms, with pose-dependent folds (sinusoidal offsets whose amplitude and phase follow the
// local joint angles). Bare skin reproduces the posed SMPL-X surface, pose correctives included.
#pragma once
#include <string>
#include <vector>

#include "refine_mesh.h"
#include "spa/body/smplx_model.h"
#include "spa/core/mesh.h"

namespace spa::synth::detail {

enum Material : uint8_t { Skin = 0, Shirt, Trousers, Skirt, Hair, Shoes, Eye, Lips, kNumMaterials };
const char* material_name(int m);

struct ClothingOptions {
  std::string outfit = "trousers";  // "trousers" (shirt + trousers + shoes), "dress" (shirt + skirt +
                                    // hair + shoes) or "none" (the body itself: minimal preset)
  int64_t target_faces = 0;         // refine the body mesh up to this many faces (0: model resolution)
  uint64_t seed = 0;                // colours and pattern variation
  float fold_scale = 1;             // scale of the pose-dependent folds and skirt pleats (0 = none)
};

struct ClothedTemplate {
  ClothingOptions options;
  Refined refined;           // body mesh refinement: refined vertex = stencil . model vertices
  int64_t num_body = 0;      // refined body vertices; skirt vertices follow
  MatX3f rest;               // [Vc,3] canonical clothed surface (zero pose, subject betas, no folds)
  MatX3f body_normals;       // [num_body,3] rest normals of the refined body (offset direction)
  VecXf thickness;           // [num_body] garment offset along the normal, metres
  MatXf weights;             // [Vc,55] skinning weights
  MatXf model_weights;       // [V,55] the body model's weights (to unpose its vertices)
  std::vector<uint8_t> material;  // [Vc]
  VecXi parts;               // [Vc] part ids 0..7 (body/parts.h), from the weights
  MatX3i faces;              // [Fc,3]
  MatX3u8 colors;            // [Vc,3] vertex colours (the procedural texture at the vertex)
  // Fold fields: which joint angle drives the fold at a vertex (-1 none), the coordinate along
  // which it oscillates, and a 0..1 mask that fades at hems.
  std::vector<int> fold_driver;
  VecXf fold_coord, fold_mask;
  // Skirt ring geometry for radial pleats: angle around the body and depth fraction 0..1.
  VecXf skirt_angle, skirt_depth;
  MatX3f skirt_radial;       // [Vs,3] outward radial unit vectors
  float skirt_center_z = 0;
  // Landmarks used by the colour patterns (rest joints).
  MatX3f rest_joints;        // [55,3]
  int64_t num_vertices() const { return rest.rows(); }
  // The procedural colour of a canonical point with `material`.
  Eigen::Vector3f color_at(int material, const Eigen::Vector3f& canonical) const;
  Eigen::Vector3f palette[kNumMaterials][3];
  float skin_floor_y = 0;
};

// Builds the template for `betas` ([1,nb]). `mouth_vertices` (model vertex ids) get the Lips
// material; eyeball vertices (dominant eye weights) get Eye.
ClothedTemplate build_clothed_template(const body::SmplxModel& model, const torch::Tensor& betas,
                                       const std::vector<int>& mouth_vertices, const ClothingOptions& options);

// Posed scan vertices [Vc,3] for one frame: `out` is the body model's forward pass for the frame
// (B = 1, with transl), body_pose [63] its pose (drives the folds), transl [3].
MatX3f pose_clothed(const ClothedTemplate& t, const body::SmplxOutput& out, const float* body_pose,
                    const Eigen::Vector3f& transl);

// The canonical surface as a mesh: vertices rest, faces, per-vertex normals, colours, labels =
// parts, vertex_properties "material" and "thickness".
Mesh canonical_mesh(const ClothedTemplate& t);

}  // namespace spa::synth::detail
