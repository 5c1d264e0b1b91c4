// Wavefront OBJ meshes with an MTL material and one diffuse texture (map_Kd, via stb).
//  read:  v (optionally "v x y z r g b" colours in 0..1), vt, vn, f with v, v/vt, v//vn, v/vt/vn
//         (negative indices too; polygons fan-triangulated), mtllib + usemtl + map_Kd.
//         vt indices go to Mesh::face_uvs; vn become per-vertex normals.
//  write: "<stem>.obj" plus, when the mesh has a texture, "<stem>.mtl" and "<stem>.png".
// Budget (read_budget.h, kObjBudget): 64 x input + 16 MiB for the records, triangles and each
// line's tokens, charged before they are stored; time linear in the input. A texture is read
// with the image budget of its own file.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>

#include "spa/core/mesh.h"

namespace spa::io {

namespace fs = std::filesystem;

// Throws spa::Error naming the file and line for malformed input or out-of-range indices.
Mesh read_obj(const fs::path& path);
// Parses OBJ text; MTL files and textures are looked up relative to `dir` (empty: not loaded).
Mesh parse_obj(const std::string& text, const std::string& name, const fs::path& dir = {});

void write_obj(const fs::path& path, const Mesh& mesh);  // atomic (each file)

}  // namespace spa::io
