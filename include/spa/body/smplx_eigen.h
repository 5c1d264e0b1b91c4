// The SMPL-X model and forward pass of docs/METHOD.md section 12 on Eigen, one body at a time,
// without LibTorch: what the `spa` front runs for `model-info` and a one-frame `pose`, so those
// commands never start LibTorch (issue #23). Same arrays, checks (smplx_check.h) and float32
// arithmetic as SmplxModel; tests hold the two forward passes to 1e-5 m of each other.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/body/forward_options.h"
#include "spa/body/model_info.h"
#include "spa/body/param_arrays.h"
#include "spa/body/smplx_check.h"
#include "spa/core/fs.h"
#include "spa/core/types.h"
#include "spa/io/npz.h"

namespace spa::body {

// One frame's parameters, in kParamKeys order; an empty entry is zero. Widths: betas /
// expression up to the model's components, hands 45 (or nh with num_pca_comps), the rest fixed.
using FrameParams = std::array<std::vector<float>, kNumParamKeys>;
// Row `row` of checked arrays (check_param_arrays), as float32 like params_from_arrays.
FrameParams frame_params(const CheckedParams& params, int64_t row);

struct SmplxEigenOutput {
  MatX3f vertices;  // [V,3] posed, + transl
  MatX3f joints;    // [55 + extra + L, 3], as SmplxOutput::joints
};

class SmplxEigen {
 public:
  // Reads (read_smplx_file) and checks a model file. Without `blend_shapes` only what
  // model_info() needs is kept (no shape, expression or pose bases, no forward()).
  static SmplxEigen load(const fs::path& path, bool blend_shapes = true);
  // The same from arrays in memory; each is released once converted.
  static SmplxEigen from_arrays(io::NpzMap&& arrays, const std::string& source, bool blend_shapes = true);

  SmplxEigenOutput forward(const FrameParams& params, const SmplxForwardOptions& options = {}) const;

  const SmplxLayout& layout() const { return layout_; }
  ModelInfo model_info() const;
  const MatX3i& faces() const { return faces_; }
  const std::vector<int>& vertex_parts() const { return vertex_parts_; }

 private:
  std::string source_;
  SmplxLayout layout_;
  bool blend_shapes_ = false;
  MatX3f v_template_;
  MatX3i faces_;
  MatXf weights_;                         // [V,55]
  MatXf shape_basis_, expr_basis_;        // [V*3,ns], [V*3,nx]: shapedirs' rows as stored
  MatXf posedirs_;                        // [V*3,486]
  MatXf J_template_;                      // [55,3]
  MatXf J_shape_basis_, J_expr_basis_;    // [165,ns], [165,nx]: J_regressor folded in (float64 products)
  MatXf hands_components_[2], hands_mean_[2];  // [nh,45], [1,45]: left, right
  MatX3i lmk_vertex_idx_;                 // [L,3] = faces[lmk_faces_idx]
  MatX3f lmk_bary_coords_;                // [L,3]
  std::vector<int64_t> extra_vertex_ids_;
  std::vector<int> vertex_parts_;
};

}  // namespace spa::body
