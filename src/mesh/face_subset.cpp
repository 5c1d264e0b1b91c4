#include "spa/mesh/face_subset.h"

#include "spa/core/error.h"

namespace spa::mesh {
namespace {

template <typename Matrix>
void select_rows(const std::vector<int>& remap, int64_t kept, Matrix* a) {
  if (a->rows() != static_cast<int64_t>(remap.size())) return;  // absent attribute
  Matrix out(kept, a->cols());
  for (size_t v = 0; v < remap.size(); ++v)
    if (remap[v] >= 0) out.row(remap[v]) = a->row(static_cast<int64_t>(v));
  *a = std::move(out);
}

}  // namespace

int64_t keep_faces(const std::vector<uint8_t>& keep, Mesh* m) {
  const int64_t F = m->num_faces(), V = m->num_vertices();
  SPA_CHECK(static_cast<int64_t>(keep.size()) == F, "keep_faces: {} flags for {} faces", keep.size(), F);
  std::vector<int> remap(static_cast<size_t>(V), -1);
  int64_t nf = 0;
  for (int64_t f = 0; f < F; ++f)
    if (keep[static_cast<size_t>(f)]) {
      ++nf;
      for (int k = 0; k < 3; ++k) remap[static_cast<size_t>(m->faces(f, k))] = 0;
    }
  if (nf == F) return 0;
  int nv = 0;
  for (auto& r : remap)
    if (r == 0) r = nv++;
  const bool vertex_uvs = m->face_uvs.rows() == 0;
  MatX3i faces(nf, 3), face_uvs(vertex_uvs ? 0 : nf, 3);
  nf = 0;
  for (int64_t f = 0; f < F; ++f)
    if (keep[static_cast<size_t>(f)]) {
      for (int k = 0; k < 3; ++k) faces(nf, k) = remap[static_cast<size_t>(m->faces(f, k))];
      if (!vertex_uvs) face_uvs.row(nf) = m->face_uvs.row(f);  // the uvs themselves stay
      ++nf;
    }
  select_rows(remap, nv, &m->vertices);
  select_rows(remap, nv, &m->normals);
  select_rows(remap, nv, &m->colors);
  select_rows(remap, nv, &m->labels);
  if (vertex_uvs) select_rows(remap, nv, &m->uvs);
  for (auto& [name, values] : m->vertex_properties) select_rows(remap, nv, &values);
  m->faces = std::move(faces);
  if (!vertex_uvs) m->face_uvs = std::move(face_uvs);
  return F - nf;
}

}  // namespace spa::mesh
