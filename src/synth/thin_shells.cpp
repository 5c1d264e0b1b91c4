#include "spa/synth/thin_shells.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "spa/core/error.h"

namespace spa::synth {
namespace {

// Appends quad a-b-c-d (counter-clockwise seen from outside) as two triangles.
void quad(std::vector<Eigen::Vector3i>& f, int a, int b, int c, int d) {
  f.emplace_back(a, b, c);
  f.emplace_back(a, c, d);
}

Mesh assemble(const std::vector<Eigen::Vector3f>& v, const std::vector<Eigen::Vector3i>& f) {
  Mesh m;
  m.vertices.resize(static_cast<int64_t>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.vertices.row(static_cast<int64_t>(i)) = v[i].transpose();
  m.faces.resize(static_cast<int64_t>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.faces.row(static_cast<int64_t>(i)) = f[i].transpose();
  m.normals = per_vertex_normals(m.vertices, m.faces);
  return m;
}

}  // namespace

Mesh make_thin_sheet(double width, double depth, double thickness, double cell) {
  SPA_CHECK(width > 0 && depth > 0 && thickness > 0 && cell > 0,
            "make_thin_sheet: width {}, depth {}, thickness {} and cell {} must be > 0", width, depth, thickness, cell);
  const Eigen::Vector3d half(width / 2, thickness / 2, depth / 2);
  std::vector<Eigen::Vector3f> v;
  std::vector<Eigen::Vector3i> f;
  // Each of the 6 faces as its own grid (vertices repeated along the box edges, welded below).
  for (int axis = 0; axis < 3; ++axis)
    for (int sign = -1; sign <= 1; sign += 2) {
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      const int nu = std::max(1, static_cast<int>(std::ceil(2 * half[u] / cell)));
      const int nw = std::max(1, static_cast<int>(std::ceil(2 * half[w] / cell)));
      const int base = static_cast<int>(v.size());
      for (int i = 0; i <= nu; ++i)
        for (int j = 0; j <= nw; ++j) {
          Eigen::Vector3d p;
          p[axis] = sign * half[axis];
          p[u] = -half[u] + 2 * half[u] * i / nu;
          p[w] = -half[w] + 2 * half[w] * j / nw;
          v.push_back(p.cast<float>());
        }
      for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nw; ++j) {
          const int a = base + i * (nw + 1) + j, b = a + nw + 1, c = b + 1, d = a + 1;
          // (u, w, axis) is right-handed: a-b-c-d runs counter-clockwise seen from +axis.
          if (sign > 0) quad(f, a, b, c, d);
          else quad(f, a, d, c, b);
        }
    }
  // Weld the repeated edge vertices so that the box is one closed, manifold surface.
  std::map<std::array<int64_t, 3>, int> index;
  std::vector<int> remap(v.size());
  std::vector<Eigen::Vector3f> welded;
  for (size_t i = 0; i < v.size(); ++i) {
    const std::array<int64_t, 3> key = {std::llround(v[i].x() * 1e6), std::llround(v[i].y() * 1e6),
                                        std::llround(v[i].z() * 1e6)};
    const auto [it, fresh] = index.emplace(key, static_cast<int>(welded.size()));
    if (fresh) welded.push_back(v[i]);
    remap[i] = it->second;
  }
  for (auto& t : f)
    for (int k = 0; k < 3; ++k) t[k] = remap[static_cast<size_t>(t[k])];
  return assemble(welded, f);
}

Mesh make_fluted_skirt(const SkirtShape& s) {
  SPA_CHECK(s.top_radius > 0 && s.hem_radius > 0 && s.length > 0 && s.thickness > 0 && s.rings >= 2 &&
                s.segments >= 8 && s.flutes >= 0 && s.flute_depth >= 0,
            "make_fluted_skirt: radii, length and thickness must be > 0, rings >= 2, segments >= 8");
  SPA_CHECK(s.flute_depth < s.top_radius, "make_fluted_skirt: flute depth {} must be below the top radius {}",
            s.flute_depth, s.top_radius);
  const int R = s.rings, S = s.segments;
  // Outer wall: radius grows linearly to the hem, flutes deepen as depth^2.
  auto outer = [&](double t, double a) {
    const double r = s.top_radius + (s.hem_radius - s.top_radius) * t + s.flute_depth * t * t * std::cos(s.flutes * a);
    return Eigen::Vector3d(r * std::sin(a), -s.length * t, r * std::cos(a));
  };
  std::vector<Eigen::Vector3f> v(static_cast<size_t>(2 * R * S));
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < S; ++j) {
      const double t = double(i) / (R - 1), a = 2 * M_PI * j / S;
      const double dt = 1e-5, da = 1e-5;
      const Eigen::Vector3d p = outer(t, a);
      // Outward normal: d/dt x d/da points away from the axis for this parametrisation.
      const Eigen::Vector3d n = ((outer(t + dt, a) - outer(t - dt, a)).cross(outer(t, a + da) - outer(t, a - da))).normalized();
      v[static_cast<size_t>(i * S + j)] = p.cast<float>();
      v[static_cast<size_t>(R * S + i * S + j)] = (p - s.thickness * n).cast<float>();
    }
  std::vector<Eigen::Vector3i> f;
  auto id = [&](int wall, int i, int j) { return wall * R * S + i * S + (j % S); };
  for (int i = 0; i + 1 < R; ++i)
    for (int j = 0; j < S; ++j) {
      quad(f, id(0, i, j), id(0, i + 1, j), id(0, i + 1, j + 1), id(0, i, j + 1));  // outer faces out
      quad(f, id(1, i, j), id(1, i, j + 1), id(1, i + 1, j + 1), id(1, i + 1, j));  // inner faces the axis
    }
  for (int j = 0; j < S; ++j) {
    quad(f, id(1, 0, j), id(0, 0, j), id(0, 0, j + 1), id(1, 0, j + 1));              // waist rim, facing up
    quad(f, id(0, R - 1, j), id(1, R - 1, j), id(1, R - 1, j + 1), id(0, R - 1, j + 1));  // hem rim, facing down
  }
  return assemble(v, f);
}

}  // namespace spa::synth
