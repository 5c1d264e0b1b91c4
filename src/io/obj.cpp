#include "spa/io/obj.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/io/image_io.h"
#include "spa/io/read_budget.h"

namespace spa::io {
namespace {

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

// map_Kd may carry options ("-s 1 1 1 tex.png"); the file name is the last token.
std::string map_file(const std::string& rest) {
  std::istringstream in(rest);
  std::string tok, last;
  while (in >> tok) last = tok;
  return last;
}

struct Mtl {
  std::string name, map_kd;
};

std::vector<Mtl> parse_mtl(const std::string& text) {
  std::vector<Mtl> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    std::string rest;
    std::getline(ls, rest);
    rest = trim(rest);
    if (kw == "newmtl") out.push_back({rest, ""});
    else if (kw == "map_Kd" && !out.empty()) out.back().map_kd = map_file(rest);
  }
  return out;
}

class Parser {
 public:
  Parser(const std::string& name, const fs::path& dir, size_t input_bytes)
      : name_(name), dir_(dir), meter_(kObjBudget, name, static_cast<int64_t>(input_bytes)) {}

  Mesh run(const std::string& text) {
    size_t pos = 0;
    while (pos < text.size()) {
      size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      ++line_;
      parse_line(text.substr(pos, end - pos));
      pos = end + 1;
    }
    return finish();
  }

 private:
  template <class... A>
  [[noreturn]] void fail(fmt::format_string<A...> f, A&&... a) const {
    SPA_THROW("{}: line {}: {}", name_, line_, fmt::format(f, std::forward<A>(a)...));
  }

  double number(const std::string& tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (tok.empty() || end != tok.c_str() + tok.size() || !std::isfinite(v)) fail("bad number '{}'", tok.substr(0, 40));
    return v;
  }

  // OBJ indices are 1-based; negative ones count back from the last element defined so far.
  int index(const std::string& tok, size_t count, const char* what) {
    if (tok.empty()) fail("empty {} index", what);
    char* end = nullptr;
    const long long v = std::strtoll(tok.c_str(), &end, 10);
    if (end != tok.c_str() + tok.size() || v == 0) fail("bad {} index '{}'", what, tok.substr(0, 40));
    const long long i = v > 0 ? v - 1 : static_cast<long long>(count) + v;
    if (i < 0 || i >= static_cast<long long>(count))
      fail("{} index {} out of range (only {} defined so far)", what, v, count);
    return static_cast<int>(i);
  }

  void parse_line(const std::string& raw) {
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') return;
    std::istringstream in(line);
    std::string kw;
    in >> kw;
    std::vector<std::string> t;
    for (std::string s; in >> s;) t.push_back(s);
    meter_.charge(t.size(), sizeof(std::string), "a line's tokens");
    // Records are charged with std::vector's growth slack (2x) and their copy in the Mesh.
    if (kw == "v") {
      if (t.size() != 3 && t.size() != 4 && t.size() != 6 && t.size() != 7) fail("'v' needs 3 coordinates (or 6 with colour)");
      meter_.charge(4 * 12 + 3 * 3, "a vertex");  // v_, Mesh::vertices and normals, colours
      v_.push_back({float(number(t[0])), float(number(t[1])), float(number(t[2]))});
      if (t.size() >= 6) {
        const size_t o = t.size() == 7 ? 4 : 3;  // "x y z w r g b" is rare but exists
        std::array<uint8_t, 3> c{};
        for (int k = 0; k < 3; ++k) {
          const double x = number(t[o + k]);
          c[k] = static_cast<uint8_t>(std::lround(std::min(1.0, std::max(0.0, x)) * 255.0));
        }
        colors_.push_back(c);
      }
    } else if (kw == "vt") {
      if (t.size() < 2) fail("'vt' needs 2 coordinates");
      meter_.charge(3 * 8, "a texture coordinate");
      vt_.push_back({float(number(t[0])), float(number(t[1]))});
    } else if (kw == "vn") {
      if (t.size() != 3) fail("'vn' needs 3 coordinates");
      meter_.charge(2 * 12, "a normal");
      vn_.push_back({float(number(t[0])), float(number(t[1])), float(number(t[2]))});
    } else if (kw == "f") {
      if (t.size() < 3) fail("face with {} vertices (expected at least 3)", t.size());
      meter_.charge(t.size(), sizeof(std::array<int, 3>), "a face's corners");
      std::vector<std::array<int, 3>> corners;
      for (const std::string& c : t) {
        std::array<int, 3> idx = {-1, -1, -1};
        const size_t s1 = c.find('/');
        idx[0] = index(c.substr(0, s1), v_.size(), "vertex");
        if (s1 != std::string::npos) {
          const size_t s2 = c.find('/', s1 + 1);
          const std::string a = c.substr(s1 + 1, s2 == std::string::npos ? std::string::npos : s2 - s1 - 1);
          if (!a.empty()) idx[1] = index(a, vt_.size(), "texture");
          if (s2 != std::string::npos) idx[2] = index(c.substr(s2 + 1), vn_.size(), "normal");
        }
        corners.push_back(idx);
      }
      const bool has_vt = corners[0][1] >= 0;
      for (const auto& c : corners)
        if ((c[1] >= 0) != has_vt) fail("face mixes corners with and without texture coordinates");
      if (!faces_.empty() && has_vt != any_vt_) fail("some faces have texture coordinates and others do not");
      any_vt_ = has_vt;
      // Per triangle: faces_ (and its Mesh copy), face_uvs_ likewise, three corner normals.
      const bool has_vn = std::any_of(corners.begin(), corners.end(), [](const auto& c) { return c[2] >= 0; });
      meter_.charge(corners.size() - 2, 3 * 12 + (has_vt ? 3 * 12 : 0) + (has_vn ? 3 * 2 * 8 : 0),
                    "a face's triangles");
      for (size_t k = 1; k + 1 < corners.size(); ++k) {
        const std::array<int, 3>* tri[3] = {&corners[0], &corners[k], &corners[k + 1]};
        faces_.push_back({(*tri[0])[0], (*tri[1])[0], (*tri[2])[0]});
        if (has_vt) face_uvs_.push_back({(*tri[0])[1], (*tri[1])[1], (*tri[2])[1]});
        for (int q = 0; q < 3; ++q)
          if ((*tri[q])[2] >= 0) corner_normals_.push_back({(*tri[q])[0], (*tri[q])[2]});
      }
    } else if (kw == "mtllib") {
      std::string rest = trim(line.substr(6));
      if (!dir_.empty() && !rest.empty()) load_mtl(dir_ / rest);
    } else if (kw == "usemtl") {
      const std::string m = trim(line.substr(6));
      for (const Mtl& x : mtls_)
        if (x.name == m && !x.map_kd.empty()) {
          if (texture_file_.empty()) texture_file_ = x.map_kd;
          else if (texture_file_ != x.map_kd)
            log::info("{}: line {}: material '{}' uses a second texture '{}'; only '{}' is loaded", name_, line_, m,
                      x.map_kd, texture_file_);
        }
    }
    // o, g, s, l, p and other statements carry nothing a Mesh stores.
  }

  void load_mtl(const fs::path& p) {
    if (!fs::exists(p)) {
      log::info("{}: material library '{}' not found; reading without materials", name_, p.string());
      return;
    }
    mtl_dir_ = p.parent_path();
    const auto more = parse_mtl(read_file_text(p));
    mtls_.insert(mtls_.end(), more.begin(), more.end());
  }

  Mesh finish() {
    Mesh m;
    const auto V = static_cast<Eigen::Index>(v_.size());
    m.vertices.resize(V, 3);
    for (Eigen::Index i = 0; i < V; ++i) m.vertices.row(i) << v_[i][0], v_[i][1], v_[i][2];
    m.faces.resize(static_cast<Eigen::Index>(faces_.size()), 3);
    for (size_t f = 0; f < faces_.size(); ++f)
      m.faces.row(static_cast<Eigen::Index>(f)) << faces_[f][0], faces_[f][1], faces_[f][2];
    if (!colors_.empty()) {
      if (colors_.size() != v_.size()) fail("only {} of {} vertices have colours", colors_.size(), v_.size());
      m.colors.resize(V, 3);
      for (Eigen::Index i = 0; i < V; ++i) m.colors.row(i) << colors_[i][0], colors_[i][1], colors_[i][2];
    }
    if (any_vt_) {
      m.uvs.resize(static_cast<Eigen::Index>(vt_.size()), 2);
      for (size_t i = 0; i < vt_.size(); ++i) m.uvs.row(static_cast<Eigen::Index>(i)) << vt_[i][0], vt_[i][1];
      m.face_uvs.resize(static_cast<Eigen::Index>(face_uvs_.size()), 3);
      for (size_t f = 0; f < face_uvs_.size(); ++f)
        m.face_uvs.row(static_cast<Eigen::Index>(f)) << face_uvs_[f][0], face_uvs_[f][1], face_uvs_[f][2];
    }
    if (!corner_normals_.empty()) {
      // OBJ normals belong to face corners; a Mesh keeps one per vertex (the last one seen),
      // computed from the faces for vertices that got none.
      m.normals = per_vertex_normals(m.vertices, m.faces);
      for (const auto& [vi, ni] : corner_normals_) m.normals.row(vi) << vn_[ni][0], vn_[ni][1], vn_[ni][2];
    }
    if (!texture_file_.empty()) {
      const fs::path tp = (mtl_dir_.empty() ? dir_ : mtl_dir_) / texture_file_;
      if (fs::exists(tp)) m.texture = read_image(tp);
      else log::info("{}: texture '{}' not found; reading without texture", name_, tp.string());
    }
    validate_mesh(m, name_);
    return m;
  }

  std::string name_;
  fs::path dir_, mtl_dir_;
  int line_ = 0;
  std::vector<std::array<float, 3>> v_, vn_;
  std::vector<std::array<float, 2>> vt_;
  std::vector<std::array<uint8_t, 3>> colors_;
  std::vector<std::array<int, 3>> faces_, face_uvs_;
  std::vector<std::pair<int, int>> corner_normals_;
  std::vector<Mtl> mtls_;
  std::string texture_file_;
  bool any_vt_ = false;
  ReadMeter meter_;
};

}  // namespace

Mesh parse_obj(const std::string& text, const std::string& name, const fs::path& dir) {
  return Parser(name, dir, text.size()).run(text);
}

Mesh read_obj(const fs::path& path) {
  return parse_obj(read_file_text(path), path.string(), path.has_parent_path() ? path.parent_path() : fs::path("."));
}

void write_obj(const fs::path& path, const Mesh& m) {
  validate_mesh(m, "write_obj");
  const int64_t V = m.num_vertices(), F = m.num_faces();
  const bool colors = m.has_colors(), normals = m.has_normals();
  const bool uvs = m.has_uvs() && (m.face_uvs.rows() == F || m.uvs.rows() == V);
  if (m.face_uvs.rows() > 0) {
    SPA_CHECK(m.face_uvs.rows() == F, "write_obj: face_uvs has {} rows, expected F = {}", m.face_uvs.rows(), F);
    SPA_CHECK(m.face_uvs.minCoeff() >= 0 && m.face_uvs.maxCoeff() < m.uvs.rows(),
              "write_obj: face_uvs index out of range (uvs has {} rows)", m.uvs.rows());
  }
  const std::string stem = path.stem().string();
  std::string out = "# written by spa\n";
  const bool texture = !m.texture.empty();
  if (texture) out += "mtllib " + stem + ".mtl\nusemtl material0\n";
  for (int64_t i = 0; i < V; ++i) {
    out += fmt::format("v {} {} {}", m.vertices(i, 0), m.vertices(i, 1), m.vertices(i, 2));
    if (colors) out += fmt::format(" {} {} {}", m.colors(i, 0) / 255.0, m.colors(i, 1) / 255.0, m.colors(i, 2) / 255.0);
    out += "\n";
  }
  if (uvs)
    for (int64_t i = 0; i < m.uvs.rows(); ++i) out += fmt::format("vt {} {}\n", m.uvs(i, 0), m.uvs(i, 1));
  if (normals)
    for (int64_t i = 0; i < V; ++i) out += fmt::format("vn {} {} {}\n", m.normals(i, 0), m.normals(i, 1), m.normals(i, 2));
  for (int64_t f = 0; f < F; ++f) {
    out += "f";
    for (int c = 0; c < 3; ++c) {
      const int v = m.faces(f, c) + 1;
      const int t = uvs ? (m.face_uvs.rows() ? m.face_uvs(f, c) : m.faces(f, c)) + 1 : 0;
      if (uvs && normals) out += fmt::format(" {}/{}/{}", v, t, v);
      else if (uvs) out += fmt::format(" {}/{}", v, t);
      else if (normals) out += fmt::format(" {}//{}", v, v);
      else out += fmt::format(" {}", v);
    }
    out += "\n";
  }
  if (texture) {
    const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
    write_png(dir / (stem + ".png"), m.texture);
    write_text_atomic(dir / (stem + ".mtl"),
                      "# written by spa\nnewmtl material0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd " + stem + ".png\n");
  }
  write_text_atomic(path, out);
}

}  // namespace spa::io
