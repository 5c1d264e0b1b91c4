#include "convert.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>

#include "spa/core/error.h"

namespace spa::python {

FileNotFound::FileNotFound(const std::string& what, const std::string& p)
    : std::runtime_error(fmt::format("{}: no such file or folder", what)), path(p) {}

double available_memory() {
  double avail = -1;
  {
    std::ifstream meminfo("/proc/meminfo");
    std::string key;
    double kib = 0;
    std::string unit;
    while (meminfo >> key >> kib >> unit)
      if (key == "MemAvailable:") {
        avail = kib * 1024;
        break;
      }
  }
  if (avail < 0) avail = static_cast<double>(sysconf(_SC_AVPHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  // A cgroup v2 limit (containers): what is left under memory.max.
  std::ifstream max_file("/sys/fs/cgroup/memory.max"), current_file("/sys/fs/cgroup/memory.current");
  std::string max_text;
  double current = 0;
  if (max_file >> max_text && max_text != "max" && current_file >> current) {
    const double left = std::stod(max_text) - current;
    avail = std::min(avail, std::max(left, 0.0));
  }
  return avail;
}

std::string bytes_str(double bytes) {
  if (bytes >= double(1 << 30)) return fmt::format("{:.1f} GiB", bytes / double(1 << 30));
  if (bytes >= double(1 << 20)) return fmt::format("{:.1f} MiB", bytes / double(1 << 20));
  return fmt::format("{:.0f} bytes", bytes);
}

void require_memory(double bytes, const std::string& what) {
  const double avail = available_memory();
  if (bytes > avail)
    throw MemoryNeeded(fmt::format("{} needs about {} ({:.4g} bytes) of memory; {} is available", what,
                                   bytes_str(bytes), bytes, bytes_str(avail)));
}

std::string shape_str(const py::array& a) {
  std::vector<std::string> dims;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) dims.push_back(std::to_string(a.shape(i)));
  return dims.size() == 1 ? "(" + dims[0] + ",)" : "(" + fmt::format("{}", fmt::join(dims, ", ")) + ")";
}

namespace {

py::array as_array(const py::handle& obj, const std::string& what) {
  // np.asarray semantics: lists, scalars, torch tensors (__array__) and arrays alike.
  py::array a;
  try {
    a = py::module_::import("numpy").attr("asarray")(obj);
  } catch (const py::error_already_set& e) {
    throw py::value_error(fmt::format("{}: not an array ({})", what, e.what()));
  }
  return a;
}

std::string dtype_name(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

}  // namespace

FloatArray float_array(const py::handle& obj, const std::string& what, bool finite) {
  const py::array a = as_array(obj, what);
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(fmt::format("{}: dtype {} is not a real number type (expected float32 or float64)", what,
                                      dtype_name(a)));
  auto f = FloatArray::ensure(a);  // converts only when the dtype or layout differ
  if (!f) throw py::value_error(fmt::format("{}: cannot convert dtype {} to float32", what, dtype_name(a)));
  if (finite) {
    const float* p = f.data();
    for (py::ssize_t i = 0; i < f.size(); ++i)
      if (!std::isfinite(p[i]))
        throw py::value_error(fmt::format("{}: element {} is {} (values must be finite)", what, i, p[i]));
  }
  return f;
}

IntArray int_array(const py::handle& obj, const std::string& what) {
  // (uint64 values past int64 would wrap to negative ones: refused with their value.)
  const py::array a = as_array(obj, what);
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u')
    throw py::value_error(fmt::format("{}: dtype {} is not an integer type", what, dtype_name(a)));
  if (kind == 'u' && a.dtype().itemsize() == 8 && a.size() > 0) {
    const py::object top = a.attr("max")();
    if (top.cast<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      throw py::value_error(fmt::format("{}: value {} is past int64", what, top.cast<uint64_t>()));
  }
  auto i = IntArray::ensure(a);
  if (!i) throw py::value_error(fmt::format("{}: cannot convert dtype {} to int64", what, dtype_name(a)));
  return i;
}

torch::Tensor to_tensor(const FloatArray& a) {
  std::vector<int64_t> shape(a.shape(), a.shape() + a.ndim());
  return torch::from_blob(const_cast<float*>(a.data()), shape, torch::kFloat32).clone();
}

py::array from_tensor(const torch::Tensor& t_in) {
  const bool integral = !torch::isFloatingType(t_in.scalar_type());
  torch::Tensor t = t_in.detach().to(torch::kCPU, integral ? torch::kInt64 : torch::kFloat32).contiguous();
  std::vector<py::ssize_t> shape(t.sizes().begin(), t.sizes().end());
  if (integral) {
    py::array_t<int64_t> out(shape);
    std::memcpy(out.mutable_data(), t.data_ptr<int64_t>(), t.numel() * sizeof(int64_t));
    return out;
  }
  py::array_t<float> out(shape);
  std::memcpy(out.mutable_data(), t.data_ptr<float>(), t.numel() * sizeof(float));
  return out;
}

namespace {
template <class M, class T = typename M::Scalar>
py::array matrix_out(const M& m, int cols) {
  py::array_t<T> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(cols)});
  if (m.size() > 0) std::memcpy(out.mutable_data(), m.data(), m.size() * sizeof(T));
  return out;
}
}  // namespace

py::array from_matrix(const MatX3f& m) { return matrix_out(m, 3); }
py::array from_matrix(const MatX3u8& m) { return matrix_out(m, 3); }
py::array from_matrix(const MatX3i& m) {
  // Faces as int64, the dtype numpy and trimesh index with.
  py::array_t<int64_t> out({static_cast<py::ssize_t>(m.rows()), py::ssize_t{3}});
  for (int64_t i = 0; i < m.size(); ++i) out.mutable_data()[i] = m.data()[i];
  return out;
}

namespace {

std::string type_name(const py::handle& obj) {
  return py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>();
}

// "a directory", "a FIFO", ... for a path that exists (stat follows symbolic links).
std::string kind_name(const struct stat& st) {
  if (S_ISREG(st.st_mode)) return "a regular file";
  if (S_ISDIR(st.st_mode)) return "a directory";
  if (S_ISFIFO(st.st_mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(st.st_mode)) return "a character device";
  if (S_ISBLK(st.st_mode)) return "a block device";
  if (S_ISSOCK(st.st_mode)) return "a socket";
  return "not a regular file";
}

}  // namespace

fs::path to_path(const py::handle& obj, const std::string& what, PathKind kind) {
  std::string text;
  try {
    const py::object p = py::module_::import("os").attr("fspath")(obj);
    if (!py::isinstance<py::str>(p) && !py::isinstance<py::bytes>(p)) throw py::type_error("");
    text = p.cast<std::string>();
  } catch (const py::error_already_set&) {
    throw py::type_error(fmt::format("{}: expected a path (str, bytes or os.PathLike), got {}", what, type_name(obj)));
  } catch (const py::cast_error&) {
    throw py::type_error(fmt::format("{}: expected a path (str, bytes or os.PathLike), got {}", what, type_name(obj)));
  }
  if (text.empty()) throw py::value_error(fmt::format("{}: the path is empty", what));
  if (text.find('\0') != std::string::npos)
    throw py::value_error(fmt::format("{}: the path contains a NUL byte", what));
  const fs::path p = text;
  const bool input = kind == PathKind::InputFile || kind == PathKind::InputDir || kind == PathKind::InputFileOrDir;
  struct stat st {};
  if (::stat(text.c_str(), &st) != 0) {
    const int err = errno;
    if (err != ENOENT && err != ENOTDIR)
      throw py::value_error(fmt::format("{}: '{}': {}", what, text, std::strerror(err)));
    if (input) throw FileNotFound(what, text);
    // An output to be made: its first existing parent must be a folder.
    for (fs::path up = p.parent_path(); !up.empty(); up = up.parent_path()) {
      struct stat pst {};
      if (::stat(up.c_str(), &pst) == 0) {
        if (!S_ISDIR(pst.st_mode))
          throw py::value_error(fmt::format("{}: '{}' cannot be made: '{}' is {}, not a folder", what, text,
                                            up.string(), kind_name(pst)));
        break;
      }
      if (up == up.parent_path()) break;
    }
    return p;
  }
  const bool is_file = S_ISREG(st.st_mode), is_dir = S_ISDIR(st.st_mode);
  const bool want_file = kind == PathKind::InputFile || kind == PathKind::OutputFile;
  const bool want_dir = kind == PathKind::InputDir || kind == PathKind::OutputDir;
  if (want_file && !is_file)
    throw py::value_error(fmt::format("{}: '{}' is {}, expected a regular file", what, text, kind_name(st)));
  if (want_dir && !is_dir)
    throw py::value_error(fmt::format("{}: '{}' is {}, expected a folder", what, text, kind_name(st)));
  if (!is_file && !is_dir)
    throw py::value_error(fmt::format("{}: '{}' is {}, expected a regular file or a folder", what, text, kind_name(st)));
  return p;
}

std::string str_arg(const py::handle& obj, const std::string& what) {
  if (!py::isinstance<py::str>(obj))
    throw py::type_error(fmt::format("{}: expected a str, got {}", what, type_name(obj)));
  return obj.cast<std::string>();
}

int64_t int_arg(const py::handle& obj, const std::string& what) {
  // Python ints and numpy integers (operator.index), not floats, bools or strings.
  if (py::isinstance<py::bool_>(obj) || !PyIndex_Check(obj.ptr()))
    throw py::type_error(fmt::format("{}: expected an int, got {}", what, type_name(obj)));
  const py::object i = py::reinterpret_steal<py::object>(PyNumber_Index(obj.ptr()));
  if (!i) throw py::error_already_set();
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(i.ptr(), &overflow);
  if (overflow != 0)
    throw py::value_error(fmt::format("{}: {} is outside int64", what, py::str(i).cast<std::string>()));
  return v;
}

py::object json_to_py(const Json& j) {
  // Through Python's json module: exact for every JSON value and short.
  return py::module_::import("json").attr("loads")(j.dump());
}

Json py_to_json(const py::handle& obj, const std::string& what) {
  std::string text;
  try {
    // allow_nan=False: NaN and inf are not JSON (json.dumps would write them anyway).
    text = py::module_::import("json").attr("dumps")(obj, py::arg("allow_nan") = false).cast<std::string>();
  } catch (const py::error_already_set& e) {
    throw py::value_error(fmt::format("{}: not JSON-serialisable ({})", what, e.what()));
  }
  try {
    return Json::parse(text);
  } catch (const std::exception& e) {
    throw py::value_error(fmt::format("{}: not JSON ({})", what, e.what()));
  }
}

py::array npy_to_numpy(const io::NpyArray& a) {
  const py::dtype dt(a.descr);
  std::vector<py::ssize_t> shape(a.shape.begin(), a.shape.end()), strides(shape.size());
  py::ssize_t s = dt.itemsize();
  if (a.fortran_order) {
    for (size_t i = 0; i < shape.size(); ++i) strides[i] = s, s *= shape[i];
  } else {
    for (size_t i = shape.size(); i-- > 0;) strides[i] = s, s *= shape[i];
  }
  py::array out(dt, shape, strides);
  if (!a.data.empty()) std::memcpy(out.mutable_data(), a.data.data(), a.data.size());
  return out;
}

io::NpyArray numpy_to_npy(const py::handle& obj, const std::string& what) {
  py::array a = as_array(obj, what);
  if (a.ndim() > 32) throw py::value_error(fmt::format("{}: {} dimensions (at most 32)", what, a.ndim()));
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw py::value_error(fmt::format("{}: dtype {} cannot be stored (numeric or bool arrays only)", what,
                                      dtype_name(a)));
  a = py::module_::import("numpy").attr("ascontiguousarray")(a);
  io::NpyArray out;
  out.descr = a.dtype().attr("str").cast<std::string>();
  for (py::ssize_t i = 0; i < a.ndim(); ++i) out.shape.push_back(a.shape(i));
  out.fortran_order = false;
  const auto* p = static_cast<const uint8_t*>(a.data());
  out.data.assign(p, p + a.nbytes());
  return out;
}

namespace {

MatX3f rows3f(const py::handle& obj, const std::string& what) {
  const auto a = float_array(obj, what);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(fmt::format("{}: shape {}, expected (N, 3)", what, shape_str(a)));
  return Eigen::Map<const MatX3f>(a.data(), a.shape(0), 3);
}

}  // namespace

Mesh mesh_from_py(const py::handle& obj, const std::string& what) {
  Mesh m;
  py::object faces = py::none(), colors = py::none(), normals = py::none(), labels = py::none();
  if (py::isinstance<py::dict>(obj)) {
    const auto d = py::reinterpret_borrow<py::dict>(obj);
    for (auto kv : d) {
      const auto key = py::str(kv.first).cast<std::string>();
      if (key != "vertices" && key != "faces" && key != "normals" && key != "colors" && key != "labels")
        throw py::value_error(fmt::format("{}: unknown key '{}' (valid: vertices, faces, normals, colors, labels)",
                                          what, key));
    }
    if (!d.contains("vertices")) throw py::value_error(fmt::format("{}: the dict has no 'vertices'", what));
    m.vertices = rows3f(d["vertices"], what + "['vertices']");
    if (d.contains("faces")) faces = d["faces"];
    if (d.contains("normals")) normals = d["normals"];
    if (d.contains("colors")) colors = d["colors"];
    if (d.contains("labels")) labels = d["labels"];
  } else if (py::isinstance<py::tuple>(obj) || py::isinstance<py::list>(obj)) {
    const auto t = py::reinterpret_borrow<py::sequence>(obj);
    if (t.size() < 1 || t.size() > 3)
      throw py::value_error(fmt::format("{}: a sequence of {} items, expected (vertices, faces[, colours])", what,
                                        t.size()));
    m.vertices = rows3f(t[0], what + "[0] (vertices)");
    if (t.size() > 1) faces = t[1];
    if (t.size() > 2) colors = t[2];
  } else {
    m.vertices = rows3f(obj, what + " (points)");
  }
  if (!faces.is_none()) {
    const auto f = int_array(faces, what + " faces");
    if (f.ndim() != 2 || f.shape(1) != 3)
      throw py::value_error(fmt::format("{} faces: shape {}, expected (F, 3)", what, shape_str(f)));
    m.faces.resize(f.shape(0), 3);
    for (py::ssize_t i = 0; i < f.size(); ++i) {
      if (f.data()[i] < 0 || f.data()[i] >= m.num_vertices())
        throw py::value_error(fmt::format("{} faces: index {} out of range for {} vertices", what, f.data()[i],
                                          m.num_vertices()));
      m.faces.data()[i] = static_cast<int32_t>(f.data()[i]);
    }
  }
  if (!normals.is_none()) m.normals = rows3f(normals, what + " normals");
  if (!colors.is_none()) {
    // uint8 0..255, or floats in 0..1 (what Avatar.pose returns).
    const py::array c = py::module_::import("numpy").attr("asarray")(colors);
    const bool unit = c.dtype().kind() == 'f';
    const auto a = float_array(c, what + " colors");
    if (a.ndim() != 2 || a.shape(1) != 3 || a.shape(0) != m.num_vertices())
      throw py::value_error(fmt::format("{} colors: shape {}, expected ({}, 3)", what, shape_str(a),
                                        m.num_vertices()));
    m.colors.resize(a.shape(0), 3);
    for (py::ssize_t i = 0; i < a.size(); ++i) {
      const float v = unit ? a.data()[i] * 255.0f : a.data()[i];
      m.colors.data()[i] = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 255.0f)));
    }
  }
  if (!labels.is_none()) {
    const auto l = int_array(labels, what + " labels");
    if (l.ndim() != 1 || l.shape(0) != m.num_vertices())
      throw py::value_error(fmt::format("{} labels: shape {}, expected ({},)", what, shape_str(l), m.num_vertices()));
    m.labels.resize(l.shape(0));
    for (py::ssize_t i = 0; i < l.size(); ++i) {
      const int64_t v = l.data()[i];
      if (v < std::numeric_limits<int32_t>::min() || v > std::numeric_limits<int32_t>::max())
        throw py::value_error(fmt::format("{} labels: element {} is {}, outside int32", what, i, v));
      m.labels[i] = static_cast<int32_t>(v);
    }
  }
  try {
    validate_mesh(m, what);
  } catch (const Error& e) {
    throw py::value_error(e.what());
  }
  return m;
}

py::dict mesh_to_py(const Mesh& mesh) {
  py::dict d;
  d["vertices"] = from_matrix(mesh.vertices);
  d["faces"] = from_matrix(mesh.faces);
  if (mesh.has_normals()) d["normals"] = from_matrix(mesh.normals);
  if (mesh.has_colors()) d["colors"] = from_matrix(mesh.colors);
  if (mesh.has_labels()) d["labels"] = py::array_t<int32_t>(mesh.labels.size(), mesh.labels.data());
  return d;
}

const std::vector<std::string>& param_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k;
    for (const auto& [name, t] : body::SmplxParams{}.fields()) k.push_back(name);
    return k;
  }();
  return keys;
}

body::SmplxParams params_from_py(const py::dict& kwargs, const body::SmplxModel* model, const ParamWidths& widths,
                                 int64_t default_batch, const std::string& what, double bytes_per_row,
                                 const std::string& batch_from) {
  std::map<std::string, FloatArray> given;
  for (auto kv : kwargs) {
    if (!py::isinstance<py::str>(kv.first))
      throw py::value_error(fmt::format("{} a key is {} {}, expected a str (one of {})", what, type_name(kv.first),
                                        py::repr(kv.first).cast<std::string>(), fmt::join(param_keys(), ", ")));
    const auto key = kv.first.cast<std::string>();
    if (std::find(param_keys().begin(), param_keys().end(), key) == param_keys().end())
      throw py::value_error(fmt::format("{} unknown parameter '{}' (valid: {})", what, key, fmt::join(param_keys(), ", ")));
    if (kv.second.is_none()) continue;
    given.emplace(key, float_array(kv.second, what + " " + key));
  }
  auto fixed_width = [&](const std::string& key) -> int64_t {
    if (key == "betas" || key == "expression") return -1;  // checked against the model below
    if (key == "body_pose") return 63;
    if (key == "left_hand_pose" || key == "right_hand_pose") return widths.hands;
    return 3;
  };
  // Rows and widths first (B comes from all of them).
  int64_t B = 0;
  std::string b_key = batch_from;  // what set B, for the memory message
  std::map<std::string, std::pair<int64_t, int64_t>> dims;  // key -> (rows, width)
  for (const auto& [key, a] : given) {
    int64_t rows = 1, width = 0;
    if (a.ndim() == 0 || a.ndim() > 3 || (a.ndim() == 3 && a.shape(2) != 3))
      throw py::value_error(fmt::format("{} {}: shape {}, expected (N,), (B, N) or (B, N/3, 3)", what, key, shape_str(a)));
    if (a.ndim() == 1) width = a.shape(0);
    if (a.ndim() >= 2) rows = a.shape(0), width = a.size() / std::max<py::ssize_t>(a.shape(0), 1);
    const int64_t want = fixed_width(key);
    const int64_t most = !model ? width : key == "betas" ? model->num_shape_components() : model->num_expression_components();
    if (want >= 0 && width != want)
      throw py::value_error(fmt::format("{} {}: shape {}, expected (B, {}){}", what, key, shape_str(a), want,
                                        key.find("hand") != std::string::npos && want != 45
                                            ? " (PCA coefficients: use_pca=False for 45-d axis-angle)"
                                            : key.find("hand") != std::string::npos && widths.hands == 45
                                                  ? " (axis-angle; PCA coefficients need use_pca=True)"
                                                  : ""));
    if (want < 0 && width > most)
      throw py::value_error(fmt::format("{} {}: shape {}, the model has {} {} components", what, key, shape_str(a),
                                        most, key == "betas" ? "shape" : "expression"));
    if (rows < 1) throw py::value_error(fmt::format("{} {}: shape {}, the batch is empty", what, key, shape_str(a)));
    dims[key] = {rows, width};
    if (rows > B) B = rows, b_key = key;
  }
  if (B == 0) B = default_batch;
  if (B < 1) throw py::value_error(fmt::format("{}: batch size {} (must be at least 1)", what, B));
  double row_bytes = bytes_per_row;
  for (const auto& key : param_keys()) {
    const auto it = dims.find(key);
    const int64_t w = it != dims.end() ? it->second.second
                      : key == "betas"      ? widths.betas
                      : key == "expression" ? widths.expression
                                            : fixed_width(key);
    row_bytes += 4.0 * static_cast<double>(w);
  }
  require_memory(static_cast<double>(B) * row_bytes,
                 fmt::format("{} a batch of {} rows ({})", what, B, b_key));
  body::SmplxParams p;
  for (auto& [key, t] : p.fields()) {
    const auto it = given.find(key);
    if (it == given.end()) {
      const int64_t w = key == "betas" ? widths.betas : key == "expression" ? widths.expression : fixed_width(key);
      *t = torch::zeros({B, w}, torch::kFloat32);
      continue;
    }
    const auto [rows, width] = dims[key];
    if (rows != B && rows != 1)
      throw py::value_error(fmt::format("{} {}: {} rows, but another parameter has {}: every parameter needs the "
                                        "batch size B = {} or 1 row", what, key, rows, B, B));
    *t = to_tensor(it->second).reshape({rows, width}).expand({B, width}).contiguous();
  }
  return p;
}

py::dict params_to_py(const body::SmplxParams& params) {
  py::dict d;
  for (const auto& [key, t] : params.fields())
    if (t->defined()) d[py::str(key)] = from_tensor(*t);
  return d;
}

}  // namespace spa::python
