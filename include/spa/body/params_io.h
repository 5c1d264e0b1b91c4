// SMPL-X parameter files with the X-Humans keys and conventions (SMPLX/mesh-fNNNNN_smplx.pkl):
// global_orient 3, transl 3, body_pose 63, left/right_hand_pose 45 (axis-angle relative to the
// hand mean), jaw_pose / leye_pose / reye_pose 3, expression, betas.
#pragma once
#include "spa/body/param_arrays.h"  // read_param_arrays: the file-reading half
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"

namespace spa::body {

// Reads .json (numbers or nested lists), .pkl (numpy arrays or lists) or .npz. Each key may be
// (N,) or (B,N) (float32 or float64); every present key must agree on B. Missing keys are zero
// (listed in one info line); unknown keys are ignored. Wrong sizes, non-numeric values and
// NaN/inf are errors naming the file and key. betas / expression may be narrower than the
// model's components (missing ones: model.num_betas() / num_expression() zeros).
SmplxParams load_params(const fs::path& path, const SmplxModel& model);
// The conversion behind load_params, for values already in memory (source names them in errors).
SmplxParams params_from_arrays(const ParamArrays& arrays, const std::string& source, const SmplxModel& model);

// X-Humans layout: a dict of float32 numpy arrays, each (B,N) (B = 1 for one frame); numpy and
// Python's pickle read it back.
void save_params_pkl(const fs::path& path, const SmplxParams& params);
// The same keys as an .npz (float32) or a JSON object of (B,N) nested lists.
void save_params_npz(const fs::path& path, const SmplxParams& params);
void save_params_json(const fs::path& path, const SmplxParams& params);

}  // namespace spa::body
