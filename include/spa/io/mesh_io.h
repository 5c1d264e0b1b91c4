// Mesh files by extension: .ply (spa/io/ply.h) and .obj (spa/io/obj.h), case-insensitive.
#pragma once
#include <filesystem>

#include "spa/core/mesh.h"

namespace spa::io {

namespace fs = std::filesystem;

Mesh read_mesh(const fs::path& path);
void write_mesh(const fs::path& path, const Mesh& mesh);  // atomic; .ply is binary

}  // namespace spa::io
