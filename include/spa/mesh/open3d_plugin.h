// The Open3D plugin (libspa_open3d.so, src/plugins/open3d_plugin.cpp): Open3D is linked only
// there, and loaded only by the "open3d" mesher and the benchmarks that compare against it, so
// every other command starts without mapping Open3D and its dependencies (issue #23).
// No exception crosses the plugin boundary: each call returns "" on success or the error text.
// Shapes: N points, V vertices, F faces.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/types.h"

namespace spa::mesh {

struct Open3dApi {
  static constexpr int kVersion = 1;
  int version = kVersion;
  // Screened Poisson (Open3D CreateFromPointCloudPoisson, scale 1.1, linear fit off) of points [N,3]
  // and normals [N,3] (normalised here) at `depth`, with `threads` threads; vertices whose
  // density is below the `trim_quantile` quantile are removed when it is > 0. Outputs vertices
  // [V,3], faces [F,3] and the per-vertex density [V].
  std::string (*poisson)(const MatX3f& points, const MatX3f& normals, int depth, int threads, double trim_quantile,
                         MatX3f* vertices, MatX3i* faces, std::vector<double>* density) = nullptr;
  // An Open3D TriangleMesh (welded) from vertices [V,3], colours [V,3] 0..255 (or empty), normals
  // [V,3] (or empty) and faces [F,3], for the sampling calls below; free it with mesh_free.
  void* (*mesh_create)(const MatX3f& vertices, const MatX3u8& colors, const MatX3f& normals,
                       const MatX3i& faces) = nullptr;
  void (*mesh_free)(void* mesh) = nullptr;
  // SamplePointsUniformly / SamplePointsPoissonDisk (init factor 5) of n points; returns the count made.
  int64_t (*sample_uniform)(void* mesh, int64_t n) = nullptr;
  int64_t (*sample_poisson_disk)(void* mesh, int64_t n) = nullptr;
};

// The plugin's API, loaded on first use. Where it is looked for: $SPA_OPEN3D_PLUGIN when set (that
// file only), else libspa_open3d.so next to the running executable, then in the build folder
// spa was built in. Throws spa::Error naming every place tried when it is absent or incompatible.
const Open3dApi& open3d_api();
// The same without throwing: nullptr when absent; `why` (optional) gets the reason.
const Open3dApi* try_open3d_api(std::string* why = nullptr);

}  // namespace spa::mesh

// The plugin's one exported symbol.
extern "C" const spa::mesh::Open3dApi* spa_open3d_plugin_api();
