// The validator of SMPL-X model arrays, see smplx_check.h.
#include "spa/body/smplx_check.h"

#include <cmath>
#include <cstring>

#include "spa/body/kintree.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"

namespace spa::body {

const std::vector<int64_t> kExtraVertexIds = {9120, 9929, 9448, 616,  6,    5770, 5780, 8846, 8463, 8474, 8635,
                                              5361, 4933, 5058, 5169, 5286, 8079, 7669, 7794, 7905, 8022};

int64_t ArrayView::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

double ArrayView::at(int64_t i) const {
  const auto* p = static_cast<const uint8_t*>(data) + i * bytes;
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    return static_cast<double>(v);
  };
  switch (kind) {
    case 'f': return bytes == 4 ? get(float{}) : get(double{});
    case 'i': return bytes == 1 ? get(int8_t{}) : bytes == 2 ? get(int16_t{}) : bytes == 4 ? get(int32_t{}) : get(int64_t{});
    case 'u': return bytes == 1 ? get(uint8_t{}) : bytes == 2 ? get(uint16_t{}) : bytes == 4 ? get(uint32_t{}) : get(uint64_t{});
    case 'b': return get(uint8_t{}) != 0;
    default: SPA_THROW("ArrayView: dtype {} has no numeric value", dtype);
  }
}

int64_t ArrayView::index_at(int64_t i) const {
  if (kind != 'i' && kind != 'u') return static_cast<int64_t>(at(i));
  const auto* p = static_cast<const uint8_t*>(data) + i * bytes;
  int64_t v = 0;
  if (kind == 'i' && bytes == 8) std::memcpy(&v, p, 8);
  else if (kind == 'u' && bytes == 8) { uint64_t u; std::memcpy(&u, p, 8); v = static_cast<int64_t>(u); }
  else v = static_cast<int64_t>(at(i));
  return v;
}

ArrayView view_npy(const io::NpyArray& a) {
  ArrayView v;
  v.shape = a.shape;
  const char k = a.kind();
  const size_t size = a.item_size();
  v.kind = (k == 'f' || k == 'i' || k == 'u' || k == 'b') && (k != 'f' || size == 4 || size == 8) ? k : '?';
  v.dtype = v.kind == 'b' ? "bool" : v.kind == '?' ? a.descr
            : std::string(k == 'f' ? "float" : k == 'i' ? "int" : "uint") + std::to_string(8 * size);
  v.bytes = static_cast<int>(size);
  v.data = a.data.data();
  const bool native = a.descr.empty() || a.descr[0] != '>' || size == 1;
  if (v.kind != '?' && ((a.fortran_order && a.shape.size() > 1) || !native)) {
    // A C-order, native copy (model files from numpy are neither; converting keeps the rare case simple).
    auto copy = std::make_shared<std::vector<double>>();
    std::vector<int64_t> ints;
    if (v.kind == 'f') *copy = a.to_vector<double>();
    else ints = a.to_vector<int64_t>();
    if (v.kind == 'f') {
      v.bytes = 8, v.data = copy->data(), v.keep = copy;
    } else {
      auto ic = std::make_shared<std::vector<int64_t>>(std::move(ints));
      v.kind = 'i', v.bytes = 8, v.data = ic->data(), v.keep = ic;
    }
  }
  return v;
}

namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::string out = "(";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + (s.size() == 1 ? ",)" : ")");
}

class Checker {
 public:
  Checker(const ArrayViews& arrays, const std::string& source) : arrays_(arrays), source_(source) {
    for (const auto& [k, v] : arrays_) present_ += (present_.empty() ? "" : ", ") + k;
  }
  bool has(const std::string& key) const { return arrays_.count(key) > 0; }

  const ArrayView& get(const std::string& key) const {
    auto it = arrays_.find(key);
    SPA_CHECK(it != arrays_.end(), "{}: missing key '{}' (an SMPL-X model file needs it); the file has: {}", source_,
              key, present_);
    return it->second;
  }

  // A floating-point array of exactly `expected` (-1: any), all finite; `what` names the sizes.
  const ArrayView& floating(const std::string& key, const std::vector<int64_t>& expected, const std::string& what) {
    const auto& a = get(key);
    SPA_CHECK(a.kind == 'f' && (a.bytes == 4 || a.bytes == 8), "{}: key '{}' has dtype {}, expected float32 or float64",
              source_, key, a.dtype);
    check_shape(key, a, expected, what);
    const int64_t n = a.numel();
    auto finite = [n](const auto* p) {
      for (int64_t i = 0; i < n; ++i)
        if (!std::isfinite(p[i])) return false;
      return true;
    };
    const bool ok = a.bytes == 4 ? finite(static_cast<const float*>(a.data)) : finite(static_cast<const double*>(a.data));
    SPA_CHECK(ok, "{}: key '{}' contains NaN or infinite values", source_, key);
    return a;
  }

  const ArrayView& integral(const std::string& key, const std::vector<int64_t>& expected, const std::string& what) {
    const auto& a = get(key);
    SPA_CHECK(a.kind == 'i' || a.kind == 'u', "{}: key '{}' has dtype {}, expected an integer type (int32/int64/uint32)",
              source_, key, a.dtype);
    check_shape(key, a, expected, what);
    return a;
  }

  void check_shape(const std::string& key, const ArrayView& a, const std::vector<int64_t>& expected,
                   const std::string& what) const {
    bool ok = a.shape.size() == expected.size();
    for (size_t i = 0; ok && i < expected.size(); ++i) ok = expected[i] < 0 || a.shape[i] == expected[i];
    SPA_CHECK(ok, "{}: key '{}' has shape {}, expected {}", source_, key, shape_str(a.shape), what);
  }

  // Smallest and largest index of an integral array.
  std::pair<int64_t, int64_t> range(const ArrayView& a) const {
    int64_t lo = a.index_at(0), hi = lo;
    for (int64_t i = 1, n = a.numel(); i < n; ++i) lo = std::min(lo, a.index_at(i)), hi = std::max(hi, a.index_at(i));
    return {lo, hi};
  }

 private:
  const ArrayViews& arrays_;
  const std::string& source_;
  std::string present_;
};

}  // namespace

SmplxLayout check_smplx_arrays(const ArrayViews& arrays, const std::string& source) {
  Checker val(arrays, source);
  SmplxLayout m;
  const int64_t J = kNumSmplxJoints;
  // The kinematic tree fixes J; the params layout (docs/METHOD.md section 12, "Forward pass") needs the 55 SMPL-X joints.
  {
    val.check_shape("kintree_table", val.get("kintree_table"), {2, -1}, "(2, J=55)");
    const auto& k = val.integral("kintree_table", {2, -1}, "(2, J=55)");
    SPA_CHECK(k.shape[1] == J, "{}: key 'kintree_table' has shape {}, expected (2, 55): SMPL-X has 55 joints", source,
              shape_str(k.shape));
    std::vector<int64_t> table(k.numel());
    for (int64_t i = 0; i < k.numel(); ++i) table[i] = k.index_at(i);
    m.parents = parents_from_kintree(table, J, source);
  }
  const auto& vt = val.floating("v_template", {-1, 3}, "(V, 3)");
  const int64_t V = m.V = vt.shape[0];
  SPA_CHECK(V > 0, "{}: key 'v_template' has no vertices", source);
  const std::string Vs = "V=" + std::to_string(V);

  const auto& f = val.integral("f", {-1, 3}, "(F, 3)");
  m.F = f.shape[0];
  if (f.numel() > 0) {
    const auto [lo, hi] = val.range(f);
    SPA_CHECK(lo >= 0 && hi < V, "{}: key 'f' indexes vertices {}..{}, expected 0..{} (V = {})", source, lo, hi, V - 1, V);
  }

  const auto& sd = val.floating("shapedirs", {V, 3, -1}, "(" + Vs + ", 3, 400) for v1.1 or (" + Vs + ", 3, 20) for v1.0");
  const int64_t n = m.components = sd.shape[2];
  SPA_CHECK(n > 0, "{}: key 'shapedirs' has shape {}, expected at least one component", source, shape_str(sd.shape));
  // Layouts as the smplx package reads them: v1.1 holds 300 shape then 100 expression directions,
  // v1.0 holds 10 + 10. Anything below 400 is read the v1.0 way.
  if (n >= 400) {
    m.ns = 300, m.nx_start = 300, m.nx = n - 300;
    m.layout = n == 400 ? "v1.1" : fmt::format("v1.1-like (300 shape + {} expression)", m.nx);
  } else {
    m.ns = std::min<int64_t>(10, n), m.nx_start = m.ns, m.nx = std::min<int64_t>(10, n - m.ns);
    m.layout = n == 20 ? "v1.0" : fmt::format("v1.0-like ({} shape + {} expression of {} components)", m.ns, m.nx, n);
  }
  m.num_betas = std::min<int64_t>(10, m.ns);
  m.num_expression = std::min<int64_t>(10, m.nx);

  const int64_t P = 9 * (J - 1);
  val.floating("posedirs", {V, 3, P}, fmt::format("({}, 3, {}) = 9 x (J-1) pose features", Vs, P));
  val.floating("J_regressor", {J, V}, fmt::format("(J=55, {}), dense", Vs));
  const auto& w = val.floating("weights", {V, J}, fmt::format("({}, J=55)", Vs));
  {
    double worst = -1, worst_sum = 0, lowest = 0;
    int64_t at = 0;
    for (int64_t v = 0; v < V; ++v) {
      double sum = 0;
      for (int64_t j = 0; j < J; ++j) {
        const double x = w.at(v * J + j);
        sum += x;
        lowest = std::min(lowest, x);
      }
      if (std::abs(sum - 1) > worst) worst = std::abs(sum - 1), worst_sum = sum, at = v;
    }
    SPA_CHECK(worst < 1e-3, "{}: key 'weights': row {} sums to {}, expected 1 (LBS weights rows sum to 1)", source, at,
              worst_sum);
    SPA_CHECK(lowest > -1e-4, "{}: key 'weights' has negative entries (min {})", source, lowest);
  }
  const auto& hcl = val.floating("hands_componentsl", {-1, 45}, "(45, 45): PCA components as rows");
  const auto& hcr = val.floating("hands_componentsr", {-1, 45}, "(45, 45): PCA components as rows");
  SPA_CHECK(hcl.shape[0] >= 1 && hcl.shape[0] <= 45 && hcr.shape[0] == hcl.shape[0],
            "{}: keys 'hands_componentsl' {} and 'hands_componentsr' {}: expected the same (n <= 45, 45)", source,
            shape_str(hcl.shape), shape_str(hcr.shape));
  m.hand_components = hcl.shape[0];
  val.floating("hands_meanl", {45}, "(45,)");
  val.floating("hands_meanr", {45}, "(45,)");

  const bool has_lmk = val.has("lmk_faces_idx"), has_bary = val.has("lmk_bary_coords");
  SPA_CHECK(has_lmk == has_bary, "{}: key '{}' is present but '{}' is missing (landmarks need both)", source,
            has_lmk ? "lmk_faces_idx" : "lmk_bary_coords", has_lmk ? "lmk_bary_coords" : "lmk_faces_idx");
  if (has_lmk) {
    const auto& li = val.integral("lmk_faces_idx", {-1}, "(L,)");
    const int64_t L = m.L = li.shape[0];
    val.floating("lmk_bary_coords", {L, 3}, fmt::format("(L={}, 3) matching lmk_faces_idx", L));
    if (L > 0) {
      const auto [lo, hi] = val.range(li);
      SPA_CHECK(lo >= 0 && hi < m.F, "{}: key 'lmk_faces_idx' indexes faces {}..{}, expected 0..{} (F = {})", source,
                lo, hi, m.F - 1, m.F);
    }
  }
  return m;
}

}  // namespace spa::body
