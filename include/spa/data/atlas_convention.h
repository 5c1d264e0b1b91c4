// Which texture convention makes a scan's atlas agree with its vertex colours. Users' data (and
// spa's own writer, once) get the atlas orientation wrong in ways that train silently: skin-coloured
// trousers, a grey face. When a take ships both a textured mesh and a vertex-coloured one of the
// same frame, the two colourings must agree; this measures how well each candidate reading does.
#pragma once
#include <string>
#include <vector>

#include "spa/core/mesh.h"

namespace spa::data {

// The readings compared, each applied to the texture as read (OBJ convention in memory):
// "as read" (the X-Humans rule for pkl atlases, the OBJ rule for image files), "flipped top-bottom",
// "mirrored left-right", "BGR" (red and blue swapped).
struct AtlasReading {
  std::string name;
  double mean_error = 0;  // mean |RGB difference| in 0..1 over the compared vertices
};

struct AtlasConventionReport {
  int compared = 0;                   // vertices matched by position and compared
  std::vector<AtlasReading> readings;  // "as read" first
  const AtlasReading& as_read() const { return readings.front(); }
  const AtlasReading& best() const;
  // True when another reading explains the vertex colours clearly better than the one used.
  bool disagrees() const;
};

// Nearest-texel colour (RGB in 0..1) at (u, v) by the OpenGL-convention rule trimesh uses for
// texture-to-vertex colours: column round(u (W-1)), row round((1-v) (H-1)) of an image whose row 0
// is the top (v = 1); u and v are clamped to [0, 1].
Eigen::Vector3f nearest_texel(const Image& texture, float u, float v);

// Compares `textured` (uvs + texture) with `colored` (vertex colours of the same surface) on up to
// `max_vertices` textured vertices, each matched to the coloured vertex at the same position
// (within 1e-4 of the bounding-box diagonal; unmatched ones are skipped). Throws when either mesh
// lacks what it needs.
AtlasConventionReport compare_atlas_with_vertex_colors(const Mesh& textured, const Mesh& colored, int max_vertices = 400);

}  // namespace spa::data
