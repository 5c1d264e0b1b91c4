#include "spa/io/ply.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/read_budget.h"

namespace spa::io {
namespace {

enum class T { I8, U8, I16, U16, I32, U32, F32, F64 };

bool parse_type(const std::string& s, T& t) {
  if (s == "char" || s == "int8") t = T::I8;
  else if (s == "uchar" || s == "uint8") t = T::U8;
  else if (s == "short" || s == "int16") t = T::I16;
  else if (s == "ushort" || s == "uint16") t = T::U16;
  else if (s == "int" || s == "int32") t = T::I32;
  else if (s == "uint" || s == "uint32") t = T::U32;
  else if (s == "float" || s == "float32") t = T::F32;
  else if (s == "double" || s == "float64") t = T::F64;
  else return false;
  return true;
}
size_t type_size(T t) {
  switch (t) {
    case T::I8:
    case T::U8: return 1;
    case T::I16:
    case T::U16: return 2;
    case T::I32:
    case T::U32:
    case T::F32: return 4;
    case T::F64: return 8;
  }
  return 0;
}
bool is_float(T t) { return t == T::F32 || t == T::F64; }

struct Property {
  std::string name;
  T type = T::F32;
  bool is_list = false;
  T count_type = T::U8;
};
struct Element {
  std::string name;
  int64_t count = 0;
  std::vector<Property> props;
};

enum class Format { Ascii, BinLE, BinBE };

class Reader {
 public:
  Reader(const uint8_t* p, size_t n, const std::string& name)
      : p_(p), n_(n), name_(name), meter_(kPlyBudget, name, static_cast<int64_t>(n)) {}

  Mesh run() {
    parse_header();
    for (const Element& e : elements_) read_element(e);
    finish();
    return std::move(mesh_);
  }

 private:
  template <class... A>
  [[noreturn]] void fail(fmt::format_string<A...> f, A&&... a) const {
    SPA_THROW("{}: {}", name_, fmt::format(f, std::forward<A>(a)...));
  }

  std::string header_line() {
    const size_t start = pos_;
    while (pos_ < n_ && p_[pos_] != '\n') ++pos_;
    if (pos_ >= n_) fail("truncated PLY header (no end_header)");
    std::string s(reinterpret_cast<const char*>(p_ + start), pos_ - start);
    ++pos_;
    if (!s.empty() && s.back() == '\r') s.pop_back();
    ++line_;
    return s;
  }

  void parse_header() {
    if (header_line() != "ply") fail("not a PLY file (first line is not 'ply')");
    bool have_format = false;
    while (true) {
      const std::string l = header_line();
      std::istringstream in(l);
      std::string kw;
      in >> kw;
      if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
      if (kw == "end_header") break;
      if (kw == "format") {
        std::string f, v;
        in >> f >> v;
        if (f == "ascii") format_ = Format::Ascii;
        else if (f == "binary_little_endian") format_ = Format::BinLE;
        else if (f == "binary_big_endian") format_ = Format::BinBE;
        else fail("line {}: unsupported PLY format '{}' (expected ascii or binary_little_endian)", line_, f);
        have_format = true;
      } else if (kw == "element") {
        Element e;
        in >> e.name >> e.count;
        if (in.fail() || e.count < 0) fail("line {}: bad element line '{}'", line_, l);
        elements_.push_back(e);
      } else if (kw == "property") {
        if (elements_.empty()) fail("line {}: property before any element", line_);
        Property pr;
        std::string t;
        in >> t;
        if (t == "list") {
          std::string ct, it;
          in >> ct >> it >> pr.name;
          pr.is_list = true;
          if (!parse_type(ct, pr.count_type) || !parse_type(it, pr.type) || is_float(pr.count_type))
            fail("line {}: bad list property '{}'", line_, l);
        } else {
          in >> pr.name;
          if (!parse_type(t, pr.type)) fail("line {}: unknown property type '{}'", line_, t);
        }
        if (pr.name.empty()) fail("line {}: property without a name", line_);
        elements_.back().props.push_back(pr);
      } else {
        fail("line {}: unexpected header line '{}'", line_, l);
      }
    }
    if (!have_format) fail("PLY header has no format line");
  }

  // ---- value reading ----
  double read_binary(T t) {
    const size_t k = type_size(t);
    if (k > n_ - pos_) fail("truncated binary PLY data at byte {}", pos_);
    uint8_t b[8];
    std::memcpy(b, p_ + pos_, k);
    pos_ += k;
    if (format_ == Format::BinBE)
      for (size_t i = 0; i < k / 2; ++i) std::swap(b[i], b[k - 1 - i]);
    switch (t) {
      case T::I8: { int8_t v; std::memcpy(&v, b, 1); return v; }
      case T::U8: return b[0];
      case T::I16: { int16_t v; std::memcpy(&v, b, 2); return v; }
      case T::U16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
      case T::I32: { int32_t v; std::memcpy(&v, b, 4); return v; }
      case T::U32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
      case T::F32: { float v; std::memcpy(&v, b, 4); return v; }
      case T::F64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }
  double read_ascii() {
    while (pos_ < n_ && std::isspace(p_[pos_])) ++pos_;
    if (pos_ >= n_) fail("truncated ascii PLY data");
    const size_t start = pos_;
    while (pos_ < n_ && !std::isspace(p_[pos_])) ++pos_;
    const std::string tok(reinterpret_cast<const char*>(p_ + start), pos_ - start);
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end != tok.c_str() + tok.size()) fail("bad number '{}' in ascii PLY data", tok.substr(0, 40));
    return v;
  }
  double read_value(T t) { return format_ == Format::Ascii ? read_ascii() : read_binary(t); }
  int64_t read_count(T t) {
    const double c = read_value(t);
    if (!(c >= 0) || c > 1e6 || c != std::floor(c)) fail("bad list length {}", c);
    return static_cast<int64_t>(c);
  }
  // One property of a row: its value, or for a list 0 (its items are read and dropped).
  double read_property(const Property& p) {
    if (!p.is_list) return read_value(p.type);
    const int64_t c = read_count(p.count_type);
    for (int64_t k = 0; k < c; ++k) read_value(p.type);
    return 0;
  }

  size_t min_row_bytes(const Element& e) const {
    if (format_ == Format::Ascii) return 0;
    size_t s = 0;
    for (const Property& p : e.props) s += p.is_list ? type_size(p.count_type) : type_size(p.type);
    return s;
  }

  void read_element(const Element& e) {
    // Every row needs at least min_row_bytes (ascii: 2 characters per value), so counts larger than
    // the data are rejected before allocating.
    const uint64_t row = std::max<size_t>(format_ == Format::Ascii ? 2 * e.props.size() : min_row_bytes(e), 1);
    const uint64_t avail = n_ - pos_ + (format_ == Format::Ascii ? 1 : 0);  // last value may lack a separator
    if (!e.props.empty() && static_cast<uint64_t>(e.count) > avail / row)
      fail("truncated PLY: element '{}' declares {} rows, the remaining {} bytes cannot hold them", e.name, e.count,
           n_ - pos_);
    if (e.props.empty()) return;
    if (e.name == "vertex") return read_vertices(e);
    if (e.name == "face") return read_faces(e);
    for (int64_t i = 0; i < e.count; ++i)
      for (const Property& p : e.props) read_property(p);
  }

  void read_vertices(const Element& e) {
    const int64_t n = e.count;
    have_vertices_ = true;
    int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1, ir = -1, ig = -1, ib = -1, il = -1, iu = -1, iv = -1;
    for (size_t k = 0; k < e.props.size(); ++k) {
      const std::string& nm = e.props[k].name;
      const int ki = static_cast<int>(k);
      if (e.props[k].is_list) continue;
      if (nm == "x") ix = ki;
      else if (nm == "y") iy = ki;
      else if (nm == "z") iz = ki;
      else if (nm == "nx") inx = ki;
      else if (nm == "ny") iny = ki;
      else if (nm == "nz") inz = ki;
      else if (nm == "red" || nm == "r" || nm == "diffuse_red") ir = ki;
      else if (nm == "green" || nm == "g" || nm == "diffuse_green") ig = ki;
      else if (nm == "blue" || nm == "b" || nm == "diffuse_blue") ib = ki;
      else if (nm == "label") il = ki;
      else if (nm == "u" || nm == "s" || nm == "texture_u") iu = ki;
      else if (nm == "v" || nm == "t" || nm == "texture_v") iv = ki;
    }
    if (ix < 0 || iy < 0 || iz < 0) fail("vertex element lacks x, y or z");
    const bool normals = inx >= 0 && iny >= 0 && inz >= 0, colors = ir >= 0 && ig >= 0 && ib >= 0,
               uvs = iu >= 0 && iv >= 0;
    size_t extras = 0;
    for (size_t k = 0; k < e.props.size(); ++k) extras += !e.props[k].is_list;
    // Per vertex: position, normal, colour, label, uv, one float per other property, and the
    // row of values being read.
    meter_.charge(static_cast<uint64_t>(n), 12 + 12 * normals + 3 * colors + 4 * (il >= 0) + 8 * uvs + 4 * extras,
                  "the vertex attributes");
    meter_.charge(e.props.size(), sizeof(double), "a vertex row");
    mesh_.vertices.resize(n, 3);
    if (normals) mesh_.normals.resize(n, 3);
    if (colors) mesh_.colors.resize(n, 3);
    if (il >= 0) mesh_.labels.resize(n);
    if (uvs) mesh_.uvs.resize(n, 2);
    std::vector<int> extra;
    for (size_t k = 0; k < e.props.size(); ++k) {
      const int ki = static_cast<int>(k);
      if (e.props[k].is_list || ki == ix || ki == iy || ki == iz || (normals && (ki == inx || ki == iny || ki == inz)) ||
          (colors && (ki == ir || ki == ig || ki == ib)) || ki == il || (uvs && (ki == iu || ki == iv)))
        continue;
      if (e.props[k].name == "alpha") continue;
      extra.push_back(ki);
      mesh_.vertex_properties[e.props[k].name].resize(n);
    }
    std::vector<double> vals(e.props.size());
    for (int64_t i = 0; i < n; ++i) {
      for (size_t k = 0; k < e.props.size(); ++k) vals[k] = read_property(e.props[k]);
      mesh_.vertices.row(i) << float(vals[ix]), float(vals[iy]), float(vals[iz]);
      if (normals) mesh_.normals.row(i) << float(vals[inx]), float(vals[iny]), float(vals[inz]);
      if (colors) {
        const int cs[3] = {ir, ig, ib};
        for (int c = 0; c < 3; ++c) {
          double x = vals[cs[c]];
          if (is_float(e.props[cs[c]].type)) x *= 255.0;
          mesh_.colors(i, c) = static_cast<uint8_t>(std::lround(std::min(255.0, std::max(0.0, std::isnan(x) ? 0 : x))));
        }
      }
      if (il >= 0) {
        const double x = vals[il];
        if (!(x >= std::numeric_limits<int32_t>::min() && x <= std::numeric_limits<int32_t>::max()))
          fail("vertex {}: label {} out of int range", i, x);
        mesh_.labels[i] = static_cast<int32_t>(x);
      }
      if (uvs) mesh_.uvs.row(i) << float(vals[iu]), float(vals[iv]);
      for (int k : extra) mesh_.vertex_properties[e.props[k].name][i] = static_cast<float>(vals[k]);
    }
  }

  void read_faces(const Element& e) {
    int il = -1;
    for (size_t k = 0; k < e.props.size(); ++k)
      if (e.props[k].is_list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index")) il = int(k);
    if (il < 0) fail("face element lacks a 'vertex_indices' list property");
    if (is_float(e.props[il].type)) fail("face vertex_indices must be integers");
    // Per triangle: a slot of `tris` (growth slack included) and its row of mesh_.faces.
    constexpr uint64_t kTriangleBytes = 2 * sizeof(Eigen::Vector3i) + 3 * sizeof(int);
    std::vector<Eigen::Vector3i> tris;
    meter_.charge(static_cast<uint64_t>(e.count), sizeof(Eigen::Vector3i) + 3 * sizeof(int), "the face list");
    tris.reserve(static_cast<size_t>(e.count));
    std::vector<int64_t> poly;
    for (int64_t i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (static_cast<int>(k) != il) {
          read_property(p);
          continue;
        }
        const int64_t c = read_count(p.count_type);
        if (static_cast<size_t>(c) > poly.size()) meter_.charge(static_cast<uint64_t>(c) - poly.size(), 8, "a polygon");
        if (c > 3) meter_.charge(static_cast<uint64_t>(c - 3), kTriangleBytes, "a polygon's triangles");
        poly.resize(static_cast<size_t>(c));
        for (int64_t q = 0; q < c; ++q) {
          const double v = read_value(p.type);
          if (!(v >= 0 && v <= std::numeric_limits<int32_t>::max())) fail("face {}: bad vertex index {}", i, v);
          poly[q] = static_cast<int64_t>(v);
        }
        if (c < 3) fail("face {} has {} vertices (expected at least 3)", i, c);
        for (int64_t q = 1; q + 1 < c; ++q)
          tris.emplace_back(int(poly[0]), int(poly[q]), int(poly[q + 1]));
      }
    }
    mesh_.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t i = 0; i < tris.size(); ++i) mesh_.faces.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  }

  void finish() {
    if (!have_vertices_) fail("PLY file has no vertex element");
    const int64_t V = mesh_.vertices.rows();
    for (Eigen::Index f = 0; f < mesh_.faces.rows(); ++f)
      for (int c = 0; c < 3; ++c)
        if (mesh_.faces(f, c) >= V) fail("face {} references vertex {}, but there are only {} vertices", f, mesh_.faces(f, c), V);
    for (Eigen::Index i = 0; i < V; ++i)
      if (!mesh_.vertices.row(i).allFinite()) fail("vertex {} is not finite", i);
    validate_mesh(mesh_, name_);
  }

  const uint8_t* p_;
  size_t n_, pos_ = 0;
  int line_ = 0;
  std::string name_;
  Format format_ = Format::Ascii;
  std::vector<Element> elements_;
  Mesh mesh_;
  bool have_vertices_ = false;
  ReadMeter meter_;
};

template <class V>
void put(std::string& out, V v) {
  char b[sizeof(V)];
  std::memcpy(b, &v, sizeof(V));  // little-endian hosts (x86-64, aarch64)
  out.append(b, sizeof(V));
}

}  // namespace

Mesh parse_ply(const uint8_t* bytes, size_t size, const std::string& name) { return Reader(bytes, size, name).run(); }

Mesh read_ply(const fs::path& path) {
  const auto bytes = read_file_bytes(path);
  return parse_ply(bytes.data(), bytes.size(), path.string());
}

std::string serialize_ply(const Mesh& m, bool binary) {
  validate_mesh(m, "write_ply");
  const int64_t V = m.num_vertices(), F = m.num_faces();
  const bool normals = m.has_normals(), colors = m.has_colors(), labels = m.has_labels();
  const bool uvs = m.uvs.rows() == V && V > 0 && m.face_uvs.rows() == 0;
  std::vector<std::pair<std::string, const VecXf*>> props;
  for (const auto& [k, v] : m.vertex_properties) {
    SPA_CHECK(v.size() == V, "write_ply: vertex property '{}' has {} values, expected V = {}", k, v.size(), V);
    SPA_CHECK(!k.empty() && k.find_first_of(" \t\n\r") == std::string::npos,
              "write_ply: vertex property name '{}' must be one word", k);
    props.emplace_back(k, &v);
  }
  std::string out = "ply\nformat ";
  out += binary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  out += "comment written by spa\n";
  out += "element vertex " + std::to_string(V) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (uvs) out += "property float u\nproperty float v\n";
  if (labels) out += "property int label\n";
  for (const auto& pr : props) out += "property float " + pr.first + "\n";
  if (F > 0) out += "element face " + std::to_string(F) + "\nproperty list uchar int vertex_indices\n";
  out += "end_header\n";
  if (binary) {
    out.reserve(out.size() + static_cast<size_t>(V) * (12 + 12 * normals + 3 * colors + 8 * uvs + 4 * labels + 4 * props.size()) +
                static_cast<size_t>(F) * 13);
    for (int64_t i = 0; i < V; ++i) {
      for (int c = 0; c < 3; ++c) put(out, m.vertices(i, c));
      if (normals)
        for (int c = 0; c < 3; ++c) put(out, m.normals(i, c));
      if (colors)
        for (int c = 0; c < 3; ++c) put(out, m.colors(i, c));
      if (uvs)
        for (int c = 0; c < 2; ++c) put(out, m.uvs(i, c));
      if (labels) put(out, m.labels[i]);
      for (const auto& pr : props) put(out, (*pr.second)[i]);
    }
    for (int64_t f = 0; f < F; ++f) {
      put(out, uint8_t(3));
      for (int c = 0; c < 3; ++c) put(out, m.faces(f, c));
    }
  } else {
    auto num = [](float x) { return fmt::format("{}", x); };  // shortest round-trip representation
    for (int64_t i = 0; i < V; ++i) {
      std::string l = num(m.vertices(i, 0)) + " " + num(m.vertices(i, 1)) + " " + num(m.vertices(i, 2));
      if (normals) l += " " + num(m.normals(i, 0)) + " " + num(m.normals(i, 1)) + " " + num(m.normals(i, 2));
      if (colors) l += fmt::format(" {} {} {}", m.colors(i, 0), m.colors(i, 1), m.colors(i, 2));
      if (uvs) l += " " + num(m.uvs(i, 0)) + " " + num(m.uvs(i, 1));
      if (labels) l += " " + std::to_string(m.labels[i]);
      for (const auto& pr : props) l += " " + num((*pr.second)[i]);
      out += l + "\n";
    }
    for (int64_t f = 0; f < F; ++f) out += fmt::format("3 {} {} {}\n", m.faces(f, 0), m.faces(f, 1), m.faces(f, 2));
  }
  return out;
}

void write_ply(const fs::path& path, const Mesh& mesh, bool binary) {
  const std::string s = serialize_ply(mesh, binary);
  write_bytes_atomic(path, s.data(), s.size());
}

}  // namespace spa::io
