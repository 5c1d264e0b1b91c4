// PLY meshes and point clouds: ascii and binary (little- and big-endian) read; binary
// little-endian (default) or ascii write.
//  vertex: x y z; nx ny nz -> normals; red green blue (uchar, or float 0..1) -> colors;
//          int "label" -> labels; u v (or s t, texture_u texture_v) -> uvs;
//          any other scalar property -> vertex_properties (as float).
//  face:   list property "vertex_indices" (or "vertex_index"); polygons are fan-triangulated.
// Other elements are skipped.
// Budget (read_budget.h, kPlyBudget): 48 x input + 16 MiB; element counts are checked against
// the bytes present and the vertex attributes and triangles charged before they are allocated;
// time linear in the input.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>

#include "spa/core/mesh.h"

namespace spa::io {

namespace fs = std::filesystem;

// Throws spa::Error naming the file (and line or element) for malformed, truncated or
// out-of-range data; the result passes validate_mesh.
Mesh read_ply(const fs::path& path);
Mesh parse_ply(const uint8_t* bytes, size_t size, const std::string& name);

// Writes points (F = 0) or a triangle mesh (atomic). Labels as int property "label",
// vertex_properties as float properties, per-vertex uvs as "u" "v".
void write_ply(const fs::path& path, const Mesh& mesh, bool binary = true);
std::string serialize_ply(const Mesh& mesh, bool binary = true);

}  // namespace spa::io
