// Analytic test shapes (closed, outward-oriented triangle meshes) for the eval and render tests.
#pragma once
#include <cmath>

#include "spa/core/mesh.h"

namespace spa::test {

// UV sphere: `rings` latitude bands, `segments` longitude segments, poles shared.
inline Mesh make_sphere(float radius, const Eigen::Vector3f& center = Eigen::Vector3f::Zero(), int rings = 48,
                        int segments = 96) {
  Mesh m;
  const int V = 2 + (rings - 1) * segments;
  m.vertices.resize(V, 3);
  m.vertices.row(0) = (center + Eigen::Vector3f(0, radius, 0)).transpose();
  m.vertices.row(V - 1) = (center - Eigen::Vector3f(0, radius, 0)).transpose();
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double th = M_PI * r / rings, ph = 2 * M_PI * s / segments;
      m.vertices.row(1 + (r - 1) * segments + s) =
          (center + radius * Eigen::Vector3f(std::sin(th) * std::cos(ph), std::cos(th), -std::sin(th) * std::sin(ph)))
              .transpose();
    }
  std::vector<Eigen::Vector3i> f;
  auto id = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) f.emplace_back(0, id(1, s), id(1, s + 1));
  for (int r = 1; r < rings - 1; ++r)
    for (int s = 0; s < segments; ++s) {
      f.emplace_back(id(r, s), id(r + 1, s), id(r + 1, s + 1));
      f.emplace_back(id(r, s), id(r + 1, s + 1), id(r, s + 1));
    }
  for (int s = 0; s < segments; ++s) f.emplace_back(V - 1, id(rings - 1, s + 1), id(rings - 1, s));
  m.faces.resize(static_cast<int64_t>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.faces.row(static_cast<int64_t>(i)) = f[i].transpose();
  return m;
}

// Axis-aligned box [lo, hi], 12 triangles.
inline Mesh make_box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  m.faces.resize(12, 3);
  m.faces << 0, 2, 3, 0, 3, 1,  // z = lo
      4, 5, 7, 4, 7, 6,         // z = hi
      0, 1, 5, 0, 5, 4,         // y = lo
      2, 6, 7, 2, 7, 3,         // y = hi
      0, 4, 6, 0, 6, 2,         // x = lo
      1, 3, 7, 1, 7, 5;         // x = hi
  return m;
}

// Torus around the Y axis (major radius R, minor radius r): non-convex, with a hole.
inline Mesh make_torus(float R, float r, int nu = 64, int nv = 32) {
  Mesh m;
  m.vertices.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.vertices.row(i * nv + j) << float((R + r * std::cos(v)) * std::cos(u)), float(r * std::sin(v)),
          float((R + r * std::cos(v)) * std::sin(u));
    }
  m.faces.resize(2 * nu * nv, 3);
  int k = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      m.faces.row(k++) << a, c, b;
      m.faces.row(k++) << a, d, c;
    }
  return m;
}

// Concatenates meshes (geometry and labels only).
inline Mesh concat(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.vertices.resize(a.num_vertices() + b.num_vertices(), 3);
  m.vertices << a.vertices, b.vertices;
  m.faces.resize(a.num_faces() + b.num_faces(), 3);
  m.faces << a.faces, (b.faces.array() + static_cast<int>(a.num_vertices())).matrix();
  return m;
}

}  // namespace spa::test
