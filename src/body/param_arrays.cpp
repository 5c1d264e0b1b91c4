// Reading and checking SMPL-X parameter files without LibTorch, see param_arrays.h.
#include "spa/body/param_arrays.h"

#include <cctype>
#include <cmath>

#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/io/npz.h"
#include "spa/io/pickle.h"

namespace spa::body {

const char* const kParamKeys[kNumParamKeys] = {"betas",     "expression", "global_orient",  "body_pose",
                                               "jaw_pose",  "leye_pose",  "reye_pose",      "left_hand_pose",
                                               "right_hand_pose", "transl"};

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

bool known_key(const std::string& k) {
  for (const char* name : kParamKeys)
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
    for (const char* k : kParamKeys)
      if (const io::PyValue* v = root.get(k)) arrays[k] = from_pyvalue(*v, source, k);
  } else {
    SPA_THROW("{}: unknown parameter file type '{}'; expected .json, .pkl or .npz", source, ext);
  }
  return arrays;
}

bool is_params_sequence(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return true;
  return path.extension() == ".npz" && !io::read_npz(path).count("global_orient");
}

CheckedParams check_param_arrays(const ParamArrays& arrays, const std::string& source, int64_t shape_components,
                                 int64_t expression_components) {
  // Widths per frame, lo..hi, in kParamKeys order.
  const int64_t lo[kNumParamKeys] = {0, 0, 3, 63, 3, 3, 3, 45, 45, 3};
  int64_t hi[kNumParamKeys] = {shape_components, expression_components, 3, 63, 3, 3, 3, 45, 45, 3};
  CheckedParams out;
  out.batch = -1;
  std::string batch_key;
  std::vector<std::string> missing;
  for (int k = 0; k < kNumParamKeys; ++k) {
    const char* key = kParamKeys[k];
    auto it = arrays.find(key);
    if (it == arrays.end()) {
      missing.push_back(key);
      continue;
    }
    const ParamArray& a = it->second;
    const int64_t numel = static_cast<int64_t>(a.values.size());
    const bool fixed = lo[k] == hi[k];
    // (N,) is one frame; (B,N) a batch; a fixed-width key may also come as e.g. (21, 3).
    int64_t rows = 1, width = numel;
    if (a.shape.size() >= 2 && fixed && a.shape.back() != lo[k] && numel == lo[k]) {
      rows = 1, width = numel;
    } else if (a.shape.size() == 2) {
      rows = a.shape[0], width = a.shape[1];
    } else if (a.shape.size() > 2) {
      SPA_THROW("{}: key '{}' has shape {}, expected ({}) or (B, {})", source, key, shape_str(a.shape),
                fixed ? std::to_string(lo[k]) : "N", fixed ? std::to_string(lo[k]) : "N");
    }
    SPA_CHECK(width >= lo[k] && width <= hi[k], "{}: key '{}' has shape {}, expected {} values per frame", source,
              key, shape_str(a.shape),
              fixed ? std::to_string(lo[k]) : fmt::format("{}..{} (the model's components)", lo[k], hi[k]));
    if (out.batch < 0) {
      out.batch = rows;
      batch_key = key;
    }
    SPA_CHECK(rows == out.batch, "{}: key '{}' has {} frames, key '{}' has {}", source, key, rows, batch_key,
              out.batch);
    for (int64_t i = 0; i < numel; ++i)
      SPA_CHECK(std::isfinite(a.values[i]), "{}: key '{}' has a non-finite value ({}) at index {}", source, key,
                a.values[i], i);
    out.keys[k] = {rows, width, &a.values};
  }
  SPA_CHECK(out.batch >= 0, "{}: no SMPL-X parameters found (expected keys such as global_orient, body_pose, betas)",
            source);
  if (!missing.empty()) {
    std::string list;
    for (const auto& k : missing) list += (list.empty() ? "" : ", ") + k;
    log::info("{}: keys not present, set to zero: {}", source, list);
  }
  return out;
}

}  // namespace spa::body
