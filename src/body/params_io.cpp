// Reading and writing SMPL-X parameter files (X-Humans keys), see params_io.h.
#include "spa/body/params_io.h"

#include <torch/torch.h>

#include <cctype>
#include <cmath>

#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/io/pickle.h"

namespace spa::body {

namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::string out = "(";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + (s.size() == 1 ? ",)" : ")");
}

// Flattens a JSON number or nested list of numbers into `out`, recording the shape.
void flatten_json(const Json& j, size_t depth, ParamArray& out, const std::string& source, const std::string& key) {
  if (j.is_number()) {
    out.values.push_back(j.get<double>());
    return;
  }
  SPA_CHECK(j.is_array(), "{}: key '{}' must be a number or a list of numbers, found {}", source, key, j.type_name());
  if (out.shape.size() <= depth) out.shape.push_back(static_cast<int64_t>(j.size()));
  SPA_CHECK(out.shape[depth] == static_cast<int64_t>(j.size()), "{}: key '{}' is a ragged list", source, key);
  for (const auto& e : j) flatten_json(e, depth + 1, out, source, key);
}

ParamArray from_npy(const io::NpyArray& a, const std::string& source, const std::string& key) {
  SPA_CHECK(a.kind() == 'f', "{}: key '{}' has dtype {}, expected float32 or float64", source, key, a.descr);
  return {a.shape, a.to_vector<double>()};
}

const char* const kKeys[] = {"betas",     "expression", "global_orient", "body_pose",      "jaw_pose",
                             "leye_pose", "reye_pose",  "left_hand_pose", "right_hand_pose", "transl"};

bool known_key(const std::string& k) {
  for (const char* name : kKeys)
    if (k == name) return true;
  return false;
}

// Reads a pickled value: a numpy array, a number or a (nested) list of numbers.
ParamArray from_pyvalue(const io::PyValue& v, const std::string& source, const std::string& key) {
  using K = io::PyValue::Kind;
  if (v.kind() == K::Array) return from_npy(v.as_array(), source, key);
  if (v.kind() == K::Float || v.kind() == K::Int) return {{}, {v.as_float()}};
  SPA_CHECK(v.kind() == K::List || v.kind() == K::Tuple,
            "{}: key '{}' must be a numpy array or a list of numbers", source, key);
  ParamArray out;
  std::vector<const io::PyValue*> level = {&v};
  // Breadth-first over nested lists of equal length.
  while (!level.empty() && (level[0]->kind() == K::List || level[0]->kind() == K::Tuple)) {
    const int64_t n = static_cast<int64_t>(level[0]->list().size());
    out.shape.push_back(n);
    std::vector<const io::PyValue*> next;
    for (const auto* e : level) {
      SPA_CHECK((e->kind() == K::List || e->kind() == K::Tuple) && static_cast<int64_t>(e->list().size()) == n,
                "{}: key '{}' is a ragged list", source, key);
      for (const auto& c : e->list()) next.push_back(&c);
    }
    level = next;
  }
  for (const auto* e : level) {
    SPA_CHECK(e->kind() == K::Float || e->kind() == K::Int, "{}: key '{}' holds a non-numeric value", source, key);
    out.values.push_back(e->as_float());
  }
  return out;
}


}  // namespace

SmplxParams params_from_arrays(const ParamArrays& arrays, const std::string& source, const SmplxModel& model) {
  struct Spec {
    const char* key;
    int64_t lo, hi;
    torch::Tensor SmplxParams::*field;
  };
  const Spec specs[] = {
      {"betas", 0, model.num_shape_components(), &SmplxParams::betas},
      {"expression", 0, model.num_expression_components(), &SmplxParams::expression},
      {"global_orient", 3, 3, &SmplxParams::global_orient},
      {"body_pose", 63, 63, &SmplxParams::body_pose},
      {"jaw_pose", 3, 3, &SmplxParams::jaw_pose},
      {"leye_pose", 3, 3, &SmplxParams::leye_pose},
      {"reye_pose", 3, 3, &SmplxParams::reye_pose},
      {"left_hand_pose", 45, 45, &SmplxParams::left_hand_pose},
      {"right_hand_pose", 45, 45, &SmplxParams::right_hand_pose},
      {"transl", 3, 3, &SmplxParams::transl},
  };
  int64_t B = -1;
  std::string batch_key;
  SmplxParams p;
  std::vector<std::string> missing;
  for (const auto& s : specs) {
    auto it = arrays.find(s.key);
    if (it == arrays.end()) {
      missing.push_back(s.key);
      continue;
    }
    const ParamArray& a = it->second;
    const int64_t numel = static_cast<int64_t>(a.values.size());
    // (N,) is one frame; (B,N) a batch; a fixed-width key may also come as e.g. (21, 3).
    int64_t rows = 1, width = numel;
    if (a.shape.size() >= 2 && s.lo == s.hi && a.shape.back() != s.lo && numel == s.lo) {
      rows = 1, width = numel;
    } else if (a.shape.size() == 2) {
      rows = a.shape[0], width = a.shape[1];
    } else if (a.shape.size() > 2) {
      SPA_THROW("{}: key '{}' has shape {}, expected ({}) or (B, {})", source, s.key, shape_str(a.shape),
                s.lo == s.hi ? std::to_string(s.lo) : "N", s.lo == s.hi ? std::to_string(s.lo) : "N");
    }
    SPA_CHECK(width >= s.lo && width <= s.hi, "{}: key '{}' has shape {}, expected {} values per frame", source,
              s.key, shape_str(a.shape),
              s.lo == s.hi ? std::to_string(s.lo) : fmt::format("{}..{} (the model's components)", s.lo, s.hi));
    if (B < 0) {
      B = rows;
      batch_key = s.key;
    }
    SPA_CHECK(rows == B, "{}: key '{}' has {} frames, key '{}' has {}", source, s.key, rows, batch_key, B);
    for (int64_t i = 0; i < numel; ++i)
      SPA_CHECK(std::isfinite(a.values[i]), "{}: key '{}' has a non-finite value ({}) at index {}", source, s.key,
                a.values[i], i);
    p.*(s.field) = torch::tensor(a.values, torch::kFloat64).to(torch::kFloat32).view({rows, width});
  }
  SPA_CHECK(B >= 0, "{}: no SMPL-X parameters found (expected keys such as global_orient, body_pose, betas)", source);
  if (!missing.empty()) {
    std::string list;
    for (const auto& k : missing) list += (list.empty() ? "" : ", ") + k;
    log::info("{}: keys not present, set to zero: {}", source, list);
  }
  auto zeros = SmplxParams::zeros(B, model.num_betas(), model.num_expression());
  for (const auto& s : specs)
    if (!(p.*(s.field)).defined()) p.*(s.field) = zeros.*(s.field);
  return p;
}

ParamArrays read_param_arrays(const fs::path& path) {
  const std::string source = path.string();
  std::string ext = path.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  ParamArrays arrays;
  if (ext == ".json") {
    const Json j = read_json_file(path);
    SPA_CHECK(j.is_object(), "{}: expected a JSON object of SMPL-X parameters, found {}", source, j.type_name());
    for (const auto& [k, v] : j.items()) {
      if (!known_key(k)) continue;
      ParamArray a;
      flatten_json(v, 0, a, source, k);
      arrays[k] = std::move(a);
    }
  } else if (ext == ".npz") {
    for (const auto& [k, a] : io::read_npz(path))
      if (known_key(k)) arrays[k] = from_npy(a, source, k);
  } else if (ext == ".pkl" || ext == ".pickle") {
    const io::PyValue root = io::read_pickle(path);
    SPA_CHECK(root.kind() == io::PyValue::Kind::Dict, "{}: expected a pickled dict of SMPL-X parameters", source);
    for (const char* k : kKeys)
      if (const io::PyValue* v = root.get(k)) arrays[k] = from_pyvalue(*v, source, k);
  } else {
    SPA_THROW("{}: unknown parameter file type '{}'; expected .json, .pkl or .npz", source, ext);
  }
  return arrays;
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
