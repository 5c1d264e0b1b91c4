// A mesh's sub-mesh of chosen faces, with the vertices they use (and those vertices' per-vertex
// attributes) kept in their order. Shapes: V vertices, F faces.
#pragma once
#include <cstdint>
#include <vector>

#include "spa/core/mesh.h"

namespace spa::mesh {

// keep [F]: 1 keeps the face. Vertices no kept face uses are removed; normals, colours, labels,
// per-vertex uvs and vertex_properties follow the vertices. Returns the number of faces removed.
int64_t keep_faces(const std::vector<uint8_t>& keep, Mesh* m);

}  // namespace spa::mesh
