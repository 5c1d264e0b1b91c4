#include "spa/io/mesh_io.h"

#include <algorithm>

#include "spa/core/error.h"
#include "spa/io/obj.h"
#include "spa/io/ply.h"

namespace spa::io {
namespace {
std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}
}  // namespace

Mesh read_mesh(const fs::path& path) {
  const std::string e = lower_ext(path);
  if (e == ".ply") return read_ply(path);
  if (e == ".obj") return read_obj(path);
  SPA_THROW("{}: unsupported mesh format '{}' (expected .ply or .obj)", path.string(), e);
}

void write_mesh(const fs::path& path, const Mesh& mesh) {
  const std::string e = lower_ext(path);
  if (e == ".ply") return write_ply(path, mesh, true);
  if (e == ".obj") return write_obj(path, mesh);
  SPA_THROW("{}: unsupported mesh format '{}' (expected .ply or .obj)", path.string(), e);
}

}  // namespace spa::io
