// Reading and writing SMPL-X parameter files (X-Humans keys), see params_io.h.
#include "spa/body/params_io.h"

#include <torch/torch.h>

#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/io/pickle.h"

namespace spa::body {

SmplxParams params_from_arrays(const ParamArrays& arrays, const std::string& source, const SmplxModel& model) {
  const CheckedParams c =
      check_param_arrays(arrays, source, model.num_shape_components(), model.num_expression_components());
  auto zeros = SmplxParams::zeros(c.batch, model.num_betas(), model.num_expression());
  SmplxParams p;
  auto fields = p.fields();  // kParamKeys order
  for (int k = 0; k < kNumParamKeys; ++k) {
    const CheckedParam& a = c.keys[k];
    *fields[k].second = a.rows == 0 ? *zeros.fields()[k].second
                                    : torch::tensor(*a.values, torch::kFloat64).to(torch::kFloat32).view({a.rows, a.width});
  }
  return p;
}

SmplxParams load_params(const fs::path& path, const SmplxModel& model) {
  return params_from_arrays(read_param_arrays(path), path.string(), model);
}

namespace {
torch::Tensor cpu_f32(const torch::Tensor& t) { return t.detach().to(torch::kCPU, torch::kFloat32).contiguous(); }
}  // namespace

void save_params_pkl(const fs::path& path, const SmplxParams& params) {
  io::PyValue dict = io::PyValue::make_dict();
  for (const auto& [k, t] : params.fields()) {
    SPA_CHECK(t->defined(), "save_params_pkl {}: params.{} is not set", path.string(), k);
    dict.set(k, io::PyValue(io::tensor_to_npy(cpu_f32(*t))));
  }
  io::write_pickle(path, dict);
}

void save_params_npz(const fs::path& path, const SmplxParams& params) {
  io::NpzMap map;
  for (const auto& [k, t] : params.fields()) {
    SPA_CHECK(t->defined(), "save_params_npz {}: params.{} is not set", path.string(), k);
    map[k] = io::tensor_to_npy(cpu_f32(*t));
  }
  io::write_npz(path, map);
}

void save_params_json(const fs::path& path, const SmplxParams& params) {
  Json j = Json::object();
  for (const auto& [k, t] : params.fields()) {
    SPA_CHECK(t->defined(), "save_params_json {}: params.{} is not set", path.string(), k);
    auto c = cpu_f32(*t);
    Json rows = Json::array();
    for (int64_t b = 0; b < c.size(0); ++b) {
      Json row = Json::array();
      for (int64_t i = 0; i < c.size(1); ++i) row.push_back(c[b][i].item<float>());
      rows.push_back(row);
    }
    j[k] = rows;
  }
  write_json_file(path, j);
}

}  // namespace spa::body
