// A triangle mesh or point cloud (no faces) with optional per-vertex attributes and texture.
// Shapes: V vertices, F faces. Every optional matrix is either empty or has V (or F) rows.
#pragma once
#include <map>
#include <string>

#include "spa/core/image.h"
#include "spa/core/types.h"

namespace spa {

struct Mesh {
  MatX3f vertices;   // [V,3] metres
  MatX3i faces;      // [F,3] vertex indices, counter-clockwise seen from outside
  MatX3f normals;    // [V,3] per-vertex unit normals (optional)
  MatX3u8 colors;    // [V,3] per-vertex RGB (optional)
  MatX2f uvs;        // [T,2] texture coordinates (optional; T == V when face_uvs is empty)
  MatX3i face_uvs;   // [F,3] indices into uvs (optional; empty means faces index uvs directly)
  Image texture;     // texture atlas for uvs (optional)
  VecXi labels;      // [V] per-vertex integer labels, e.g. semantic part (optional)
  std::map<std::string, VecXf> vertex_properties;  // extra per-vertex scalars, e.g. "density"

  int64_t num_vertices() const { return vertices.rows(); }
  int64_t num_faces() const { return faces.rows(); }
  bool has_normals() const { return normals.rows() == vertices.rows() && normals.rows() > 0; }
  bool has_colors() const { return colors.rows() == vertices.rows() && colors.rows() > 0; }
  bool has_uvs() const { return uvs.rows() > 0; }
  bool has_labels() const { return labels.rows() == vertices.rows() && labels.rows() > 0; }
};

// Throws spa::Error naming `what` if indices are out of range, attribute row counts disagree
// with V, or any vertex is not finite.
void validate_mesh(const Mesh& mesh, const std::string& what);

// Area-weighted per-vertex normals from the faces (unit length; zero for isolated vertices).
MatX3f per_vertex_normals(const MatX3f& vertices, const MatX3i& faces);
// Unit face normals [F,3] and face areas [F].
MatX3f per_face_normals(const MatX3f& vertices, const MatX3i& faces);
VecXf face_areas(const MatX3f& vertices, const MatX3i& faces);

}  // namespace spa
