// SMPL-X parameter files read into plain arrays and checked against a model's sizes, without
// LibTorch: spa-cli (params_io.h turns them into tensors) and the `spa` front share this reader.
// Keys and conventions: X-Humans (SMPLX/mesh-fNNNNN_smplx.pkl), see params_io.h.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "spa/core/fs.h"

namespace spa::body {

// One parameter as read from a file: its shape and values (C order).
struct ParamArray {
  std::vector<int64_t> shape;
  std::vector<double> values;
};
using ParamArrays = std::map<std::string, ParamArray>;

// The known keys, in X-Humans order (SmplxParams::fields()).
constexpr int kNumParamKeys = 10;
extern const char* const kParamKeys[kNumParamKeys];

// Reads .json (numbers or nested lists), .pkl (numpy arrays or lists) or .npz: the known keys'
// arrays, no model needed (so a bad file is rejected before a body model is loaded).
ParamArrays read_param_arrays(const fs::path& path);

// True for what `spa pose` reads as a sequence: a folder, or an .npz without X-Humans keys (AMASS).
bool is_params_sequence(const fs::path& path);

// The arrays checked as B frames: each key (N,) or (B,N), every present key agreeing on B, widths
// as the model takes them (betas / expression up to its components), finite values. Missing keys
// are listed in one info line and left absent (rows = 0). Errors name the source and key.
struct CheckedParam {
  int64_t rows = 0, width = 0;  // rows = 0: not in the file
  const std::vector<double>* values = nullptr;  // rows x width, C order (into the arrays checked)
};
struct CheckedParams {
  int64_t batch = 0;
  std::array<CheckedParam, kNumParamKeys> keys;  // in kParamKeys order
};
CheckedParams check_param_arrays(const ParamArrays& arrays, const std::string& source, int64_t shape_components,
                                 int64_t expression_components);

}  // namespace spa::body
