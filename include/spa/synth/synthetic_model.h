// A synthetic body model in the SMPL-X file format (docs/METHOD.md section 12, "The synthetic body model"):
// the licensed SMPLX_NEUTRAL.npz cannot be shipped, so the demo and every test run on this one.
// The surface is a smooth union of rounded cones, ellipsoids and rounded boxes along a designed
// 55-joint skeleton (Y up, face towards +Z, the body's left at +X, T-pose, palms down, ~1.7 m),
// meshed by marching tetrahedra on the x >= 0 half, remeshed isotropically and mirrored, so that
// vertex i's mirror image is an exact vertex. Eyeballs are separate closed spheres.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/types.h"
#include "spa/io/npz.h"

namespace spa::synth {

struct SyntheticModelOptions {
  uint64_t seed = 0;              // random shape / expression fields, hand PCA, corrective noise
  std::string layout = "v1.1";    // "v1.1": 300 shape + 100 expression; "v1.0": 10 + 10
  int64_t target_vertices = 10000;  // approximate V (the mesh density scales with it)
};

// The generated arrays before conversion to npz (all float64 as in the real files).
// V vertices, F faces, J = 55 joints, C = shape + expression components.
struct SyntheticBody {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> v_template;  // [V,3]
  Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> faces;      // [F,3] outward (CCW)
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> joints;      // [55,3] = J_regressor @ v_template
  std::vector<int> parents;                                               // [55], parents[0] = -1
  Eigen::MatrixXd weights;        // [V,55] rows sum to 1
  Eigen::MatrixXd j_regressor;    // [55,V] rows non-negative, sum to 1
  Eigen::MatrixXd shapedirs;      // [3V, C] row 3v+k = vertex v, coordinate k
  int num_betas = 0, num_expression = 0;
  Eigen::MatrixXd posedirs;       // [3V, 486], linear in (R_j - I), j = 1..54, row-major 3x3
  Eigen::MatrixXd hands_components_l, hands_components_r;  // [45,45] rows orthonormal
  Eigen::VectorXd hands_mean_l, hands_mean_r;              // [45] axis-angle, relaxed curl
  std::vector<int64_t> lmk_faces_idx;                       // [51]
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> lmk_bary_coords;  // [51,3]
  std::vector<int64_t> dynamic_lmk_faces_idx;               // [79*17]
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> dynamic_lmk_bary_coords;  // [79*17,3]
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> vt;  // [V,2] cylindrical uv
  std::vector<int> mirror;        // [V] index of the vertex at (-x, y, z)
  std::vector<int> eyeball_vertices;  // vertices of the two eyeball spheres
  std::vector<int> face_vertices;     // vertices on which expressions act
};

// Builds the model (deterministic for equal options; a few seconds at 10k vertices).
SyntheticBody build_synthetic_body(const SyntheticModelOptions& options);
// The model as the arrays of SMPLX_NEUTRAL.npz: v_template f shapedirs posedirs J_regressor
// weights kintree_table hands_componentsl/r hands_meanl/r lmk_faces_idx lmk_bary_coords
// dynamic_lmk_faces_idx dynamic_lmk_bary_coords vt ft (float64, f/ft/kintree uint32 with the
// root parent 0xFFFFFFFF as in the official file, landmark indices int64).
io::NpzMap to_npz(const SyntheticBody& body);
io::NpzMap make_synthetic_model(const SyntheticModelOptions& options);

}  // namespace spa::synth
