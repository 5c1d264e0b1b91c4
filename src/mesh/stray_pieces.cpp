#include "spa/mesh/stray_pieces.h"

#include <algorithm>

#include "spa/core/error.h"
#include "spa/geometry/knn.h"
#include "spa/mesh/face_subset.h"
#include "spa/mesh/mesh_checks.h"

namespace spa::mesh {

int drop_stray_pieces(const MatX3f& points, const std::vector<uint8_t>& kind, const StrayPieceOptions& o, Mesh* m) {
  SPA_CHECK(static_cast<int64_t>(kind.size()) == points.rows(), "drop_stray_pieces: {} kind flags for {} points",
            kind.size(), points.rows());
  SPA_CHECK(o.radius > 0, "drop_stray_pieces: radius {} must be > 0", o.radius);
  const int64_t F = m->num_faces(), V = m->num_vertices();
  if (F == 0 || points.rows() == 0) return 0;
  const std::vector<int> face_piece = face_components(m->faces, V);
  const int pieces = *std::max_element(face_piece.begin(), face_piece.end()) + 1;
  if (pieces < 2) return 0;
  // Each vertex's piece, and each piece's vertex count (the mesher's measure of size).
  std::vector<int> vertex_piece(static_cast<size_t>(V), -1);
  for (int64_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) vertex_piece[static_cast<size_t>(m->faces(f, k))] = face_piece[static_cast<size_t>(f)];
  std::vector<int64_t> size(static_cast<size_t>(pieces), 0);
  for (int p : vertex_piece)
    if (p >= 0) ++size[static_cast<size_t>(p)];
  const int64_t largest = *std::max_element(size.begin(), size.end());
  const auto small = [&](int p) { return size[static_cast<size_t>(p)] < o.max_fraction * static_cast<double>(largest); };
  // Support: for each point, the small pieces with a vertex within the radius.
  std::vector<int> small_vertices;
  for (int64_t v = 0; v < V; ++v)
    if (vertex_piece[static_cast<size_t>(v)] >= 0 && small(vertex_piece[static_cast<size_t>(v)]))
      small_vertices.push_back(static_cast<int>(v));
  if (small_vertices.empty()) return 0;
  MatX3f sv(static_cast<int64_t>(small_vertices.size()), 3);
  for (size_t i = 0; i < small_vertices.size(); ++i) sv.row(static_cast<int64_t>(i)) = m->vertices.row(small_vertices[i]);
  const geometry::KdTree tree(sv);
  const float r2 = static_cast<float>(o.radius * o.radius);
  std::vector<int64_t> of_kind(static_cast<size_t>(pieces), 0), other(static_cast<size_t>(pieces), 0);
  std::vector<int> seen(static_cast<size_t>(pieces), -1);
  for (int64_t i = 0; i < points.rows(); ++i)
    for (const auto& [j, d2] : tree.radius(points.row(i).data(), r2, false)) {
      const int p = vertex_piece[static_cast<size_t>(small_vertices[static_cast<size_t>(j)])];
      if (seen[static_cast<size_t>(p)] == i) continue;  // count each point once per piece
      seen[static_cast<size_t>(p)] = static_cast<int>(i);
      ++(kind[static_cast<size_t>(i)] ? of_kind : other)[static_cast<size_t>(p)];
    }
  std::vector<uint8_t> drop_piece(static_cast<size_t>(pieces), 0);
  int dropped = 0;
  for (int p = 0; p < pieces; ++p)
    if (small(p) && of_kind[static_cast<size_t>(p)] > 0 && other[static_cast<size_t>(p)] == 0) {
      drop_piece[static_cast<size_t>(p)] = 1;
      ++dropped;
    }
  if (dropped == 0) return 0;
  std::vector<uint8_t> keep(static_cast<size_t>(F));
  for (int64_t f = 0; f < F; ++f) keep[static_cast<size_t>(f)] = !drop_piece[static_cast<size_t>(face_piece[static_cast<size_t>(f)])];
  keep_faces(keep, m);
  return dropped;
}

}  // namespace spa::mesh
