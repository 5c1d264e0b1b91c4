// Private to src/data: a per-face texture atlas. Every face of the canonical surface gets its own
// right triangle, two per square cell, with a texel gutter so bilinear lookups never read a
// neighbouring face; the texture is baked from the procedural garment colours at the canonical
// positions. Scans that store a texture (meshes_pkl, meshes_obj) split vertices per face corner.
#pragma once
#include "clothing.h"
#include "spa/core/image.h"

namespace spa::synth::detail {

struct AtlasLayout {
  int size = 0;   // atlas width = height, texels
  int cell = 0;   // texels per cell side
  MatX2f uvs;     // [3F,2] per face corner (face f corner k at row 3f + k), v up
};

// Cells of at least 8 texels; the atlas grows past min_size when F needs it (up to 8192).
AtlasLayout layout_atlas(int64_t num_faces, int min_size);
Image bake_atlas(const ClothedTemplate& t, const AtlasLayout& layout);

}  // namespace spa::synth::detail
