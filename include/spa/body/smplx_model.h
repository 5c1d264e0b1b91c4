// The SMPL-X body model: loading (.npz / .pkl, v1.0 and v1.1 layouts, any V and F) and the
// batched, differentiable LibTorch forward pass of docs/METHOD.md section 12.
// Letters: B batch, V vertices, F faces, J = 55 joints, L landmarks, nb / ne shape / expression
// coefficients used, nh PCA hand coefficients.
#pragma once
#include <torch/types.h>

#include <map>
#include <string>
#include <vector>

#include "spa/body/forward_options.h"
#include "spa/core/fs.h"
#include "spa/core/mesh.h"
#include "spa/io/npz.h"

namespace spa::body {

// Pose and shape of B bodies. Hand poses are full 45-d axis-angle relative to the hand mean
// (the X-Humans convention) unless SmplxForwardOptions::flat_hand_mean, or nh PCA coefficients
// when SmplxForwardOptions::num_pca_comps = nh > 0.
struct SmplxParams {
  torch::Tensor betas;            // [B,nb]
  torch::Tensor expression;       // [B,ne]
  torch::Tensor global_orient;    // [B,3]
  torch::Tensor body_pose;        // [B,63] joints 1..21
  torch::Tensor jaw_pose;         // [B,3]
  torch::Tensor leye_pose;        // [B,3]
  torch::Tensor reye_pose;        // [B,3]
  torch::Tensor left_hand_pose;   // [B,45] (or [B,nh])
  torch::Tensor right_hand_pose;  // [B,45] (or [B,nh])
  torch::Tensor transl;           // [B,3]

  int64_t batch() const;
  // All zeros (float32, CPU): hand poses [B,45].
  static SmplxParams zeros(int64_t B, int64_t nb = 10, int64_t ne = 10);
  SmplxParams to(torch::Device device) const;
  // Row b as a B = 1 batch (a view; shares storage).
  SmplxParams index(int64_t b) const;
  // Concatenates along the batch; every part must agree in width.
  static SmplxParams cat(const std::vector<SmplxParams>& parts);
  // Every tensor with requires_grad set (for fitting / gradient checks); returns *this.
  SmplxParams& requires_grad_(bool on = true);
  // The names and tensors in X-Humans key order (betas, expression, global_orient, ...).
  std::vector<std::pair<std::string, torch::Tensor*>> fields();
  std::vector<std::pair<std::string, const torch::Tensor*>> fields() const;
};

struct SmplxOutput {
  torch::Tensor vertices;     // [B,V,3] posed, + transl
  torch::Tensor joints;       // [B,J',3] posed: 55 joints + extra vertex joints + landmarks, + transl
  torch::Tensor A;            // [B,55,4,4] rest-relative transforms (without transl):
                              // A_j = [R^g_j | t^g_j - R^g_j J_j]; vertices = sum_j w_j A_j v_posed + transl
  torch::Tensor rest_joints;  // [B,55,3] J_regressor @ v_shaped
  torch::Tensor v_shaped;     // [B,V,3] template + shape + expression blend (rest pose)
};

// Arrays by key as torch tensors (floating keys float32/float64, index keys integral), the
// in-memory form of a model file. Used by tests and by from_npz.
using SmplxArrays = std::map<std::string, torch::Tensor>;

class SmplxModel {
 public:
  SmplxModel() = default;

  // .npz (io::read_npz) or .pkl (io::read_pickle); throws naming the file, key, expected and
  // actual shape when the arrays disagree.
  static SmplxModel load(const fs::path& path);
  static SmplxModel from_npz(const io::NpzMap& arrays, const std::string& source);
  static SmplxModel from_arrays(const SmplxArrays& arrays, const std::string& source);
  // The same, but each array is released from `arrays` (left empty) once it is converted, so the
  // float64 arrays of a model file and their float32 copies are not all alive at once (load()
  // uses it; issue #23).
  static SmplxModel from_arrays_consumed(SmplxArrays&& arrays, const std::string& source);

  SmplxOutput forward(const SmplxParams& params, const SmplxForwardOptions& options = {}) const;

  int64_t num_vertices() const { return v_template_.size(0); }
  int64_t num_faces() const { return faces_.size(0); }
  int64_t num_joints() const { return static_cast<int64_t>(parents_.size()); }
  // Coefficients used by default: 10 (fewer if the file has fewer).
  int64_t num_betas() const { return num_betas_; }
  int64_t num_expression() const { return num_expression_; }
  // Coefficients the file holds (300 / 100 in v1.1, 10 / 10 in v1.0).
  int64_t num_shape_components() const { return shape_basis_.size(0); }
  int64_t num_expression_components() const { return expr_basis_.size(0); }
  int64_t num_hand_components() const { return hands_components_l_.size(0); }
  // "v1.1" (300 shape + 100 expression) or "v1.0" (10 + 10), with the counts if non-standard.
  const std::string& layout() const { return layout_; }
  const std::string& source() const { return source_; }
  // Extra vertex joints (the 21 of the smplx package, only on the real 10475-vertex topology)
  // and face landmarks (lmk_faces_idx), appended to the 55 posed joints in that order.
  int64_t num_extra_vertex_joints() const { return extra_vertex_ids_.numel(); }
  int64_t num_landmarks() const { return lmk_faces_idx_.defined() ? lmk_faces_idx_.numel() : 0; }
  int64_t num_output_joints() const { return num_joints() + num_extra_vertex_joints() + num_landmarks(); }

  const torch::Tensor& v_template() const { return v_template_; }              // [V,3]
  const torch::Tensor& faces() const { return faces_; }                        // [F,3] int64
  const torch::Tensor& lbs_weights() const { return weights_; }                // [V,55]
  torch::Tensor shapedirs() const;                                             // [V,3,ns] (a view)
  torch::Tensor exprdirs() const;                                              // [V,3,nx] (a view)
  const torch::Tensor& posedirs() const { return posedirs_; }                  // [486,V*3] as multiplied
  const torch::Tensor& J_regressor() const { return J_regressor_; }            // [55,V]
  const torch::Tensor& hands_components_l() const { return hands_components_l_; }  // [45,45]
  const torch::Tensor& hands_components_r() const { return hands_components_r_; }  // [45,45]
  const torch::Tensor& hands_mean_l() const { return hands_mean_l_; }          // [45]
  const torch::Tensor& hands_mean_r() const { return hands_mean_r_; }          // [45]
  const torch::Tensor& lmk_faces_idx() const { return lmk_faces_idx_; }        // [L] int64 (or undefined)
  const torch::Tensor& lmk_bary_coords() const { return lmk_bary_coords_; }    // [L,3] (or undefined)
  const std::vector<int>& parents() const { return parents_; }                 // [55], parents[0] = -1
  const std::vector<int>& vertex_parts() const { return vertex_parts_; }       // [V] part id 0..7
  // Vertices of parts 4 and 5 (left and right hand).
  std::vector<int> hand_vertex_ids() const;
  // Face vertices: the summed weight of head, jaw and eyes (joints 15, 22, 23, 24) is at least
  // 0.5 and the rest vertex lies in front of the head joint (z > J_15.z, the face looks to +Z).
  std::vector<int> face_vertex_ids() const;
  // Faces whose three vertices each have at least half their weight on the eyes (joints 23, 24).
  std::vector<int> eyeball_face_ids() const;
  // The rest mesh: v_template, faces, normals, labels = vertex_parts().
  Mesh template_mesh() const;
  torch::Device device() const { return v_template_.device(); }
  void to(torch::Device device);
  // Content hashes (core/hash.h) computed once at load, for avatars to recognise their model:
  // of the float32 v_template, and of shapedirs + J_regressor (models of one topology, e.g.
  // synthetic models of different seeds, share v_template).
  const std::string& v_template_hash() const { return v_template_hash_; }
  const std::string& shape_hash() const { return shape_hash_; }

 private:
  std::string source_, layout_, v_template_hash_, shape_hash_;
  torch::Tensor v_template_, faces_, weights_, posedirs_, J_regressor_;
  torch::Tensor shape_basis_, expr_basis_;                // [ns,V*3], [nx,V*3]: shapedirs as multiplied
  torch::Tensor J_template_, J_shape_basis_, J_expr_basis_;  // [55,3], [ns,165], [nx,165]: J_regressor folded in
  torch::Tensor hands_components_l_, hands_components_r_, hands_mean_l_, hands_mean_r_;
  torch::Tensor lmk_faces_idx_, lmk_bary_coords_, lmk_vertex_idx_;  // lmk_vertex_idx_: [L,3] = faces[lmk_faces_idx]
  torch::Tensor extra_vertex_ids_;                                  // [E] int64
  std::vector<int> parents_, vertex_parts_;
  std::vector<std::vector<int64_t>> levels_;
  int64_t num_betas_ = 0, num_expression_ = 0;
};

}  // namespace spa::body
