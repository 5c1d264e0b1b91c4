#include "spa/mesh/mesh_checks.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <numeric>
#include <vector>

namespace spa::mesh {

std::string TopologyReport::summary() const {
  return fmt::format(
      "{} edges, {} boundary, {} non-manifold, {} misoriented, {} degenerate faces, {} components, volume {:.6g}",
      edges, boundary_edges, nonmanifold_edges, misoriented_edges, degenerate_faces, components, signed_volume);
}

double signed_volume(const MatX3f& v, const MatX3i& f) {
  double vol = 0;
  for (int64_t i = 0; i < f.rows(); ++i) {
    const Eigen::Vector3d a = v.row(f(i, 0)).cast<double>(), b = v.row(f(i, 1)).cast<double>(),
                          c = v.row(f(i, 2)).cast<double>();
    vol += a.dot(b.cross(c));
  }
  return vol / 6.0;
}

namespace {
int find(std::vector<int>& p, int x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}
}  // namespace

std::vector<int> face_components(const MatX3i& faces, int64_t num_vertices) {
  std::vector<int> parent(static_cast<size_t>(num_vertices));
  std::iota(parent.begin(), parent.end(), 0);
  for (int64_t i = 0; i < faces.rows(); ++i) {
    const int a = find(parent, faces(i, 0));
    parent[find(parent, faces(i, 1))] = a;
    parent[find(parent, faces(i, 2))] = a;
  }
  std::vector<int> id(static_cast<size_t>(num_vertices), -1), out(static_cast<size_t>(faces.rows()));
  int next = 0;
  for (int64_t i = 0; i < faces.rows(); ++i) {
    int& c = id[static_cast<size_t>(find(parent, faces(i, 0)))];
    if (c < 0) c = next++;
    out[static_cast<size_t>(i)] = c;
  }
  return out;
}

TopologyReport check_topology(const MatX3f& vertices, const MatX3i& faces) {
  TopologyReport r;
  const int64_t F = faces.rows();
  // Directed edges keyed by the sorted pair; the low bit says which way the face walks it.
  std::vector<uint64_t> keys;
  keys.reserve(3 * F);
  for (int64_t i = 0; i < F; ++i) {
    const int a = faces(i, 0), b = faces(i, 1), c = faces(i, 2);
    if (a == b || b == c || a == c) {
      ++r.degenerate_faces;
      continue;
    }
    const int e[3][2] = {{a, b}, {b, c}, {c, a}};
    for (const auto& d : e) {
      const uint64_t lo = std::min(d[0], d[1]), hi = std::max(d[0], d[1]);
      keys.push_back(((lo << 32 | hi) << 1) | (d[0] < d[1] ? 0 : 1));
    }
  }
  std::sort(keys.begin(), keys.end());
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    while (j < keys.size() && (keys[j] >> 1) == (keys[i] >> 1)) ++j;
    const size_t n = j - i;
    ++r.edges;
    if (n == 1) ++r.boundary_edges;
    if (n >= 3) ++r.nonmanifold_edges;
    if (n == 2 && (keys[i] & 1) == (keys[i + 1] & 1)) ++r.misoriented_edges;
    i = j;
  }
  const std::vector<int> comp = face_components(faces, vertices.rows());
  r.components = comp.empty() ? 0 : *std::max_element(comp.begin(), comp.end()) + 1;
  r.signed_volume = signed_volume(vertices, faces);
  return r;
}

int64_t detached_pieces(const Mesh& m, const std::function<bool(const Eigen::Vector3f&)>& region) {
  const std::vector<int> comp = face_components(m.faces, m.vertices.rows());
  if (comp.empty()) return 0;
  const int C = *std::max_element(comp.begin(), comp.end()) + 1;
  std::vector<double> area(static_cast<size_t>(C), 0.0), inside(static_cast<size_t>(C), 0.0);
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const Eigen::Vector3f a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    const double A = 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    const size_t k = static_cast<size_t>(comp[static_cast<size_t>(f)]);
    area[k] += A;
    if (!region || region(Eigen::Vector3f((a + b + c) / 3.0f))) inside[k] += A;
  }
  const size_t largest = static_cast<size_t>(std::max_element(area.begin(), area.end()) - area.begin());
  int64_t n = 0;
  for (size_t k = 0; k < area.size(); ++k) n += k != largest && inside[k] > 0.5 * area[k];
  return n;
}

}  // namespace spa::mesh
