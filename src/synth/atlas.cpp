#include "atlas.h"

#include <ATen/Parallel.h>

#include <cmath>
#include <cstring>

#include "spa/core/error.h"

namespace spa::synth::detail {
namespace {

// Corners of the two triangles in a cell, in texel units from the cell's top-left corner (x
// right, y down). A's hypotenuse is at x + y = c - 2, B's at x + y = c + 2, texel centres with
// x + y <= c belong to A: a bilinear lookup reaches texel centres less than one texel away per
// axis, so lookups inside A never read B's texels and vice versa.
void corners(int c, int which, float out[3][2]) {
  const float m = 1.0f, lo = m, hi = static_cast<float>(c) - m;
  if (which == 0) {
    const float h = static_cast<float>(c) - 2 - m;
    const float p[3][2] = {{lo, lo}, {h, lo}, {lo, h}};
    std::memcpy(out, p, sizeof(p));
  } else {
    const float l = static_cast<float>(c) + 2 - hi;
    const float p[3][2] = {{hi, hi}, {hi, l}, {l, hi}};
    std::memcpy(out, p, sizeof(p));
  }
}

}  // namespace

AtlasLayout layout_atlas(int64_t F, int min_size) {
  SPA_CHECK(F > 0, "layout_atlas: no faces");
  AtlasLayout L;
  const int64_t cells = (F + 1) / 2;
  const int grid = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(cells))));
  L.cell = std::max(8, min_size / grid);
  L.size = grid * L.cell;
  SPA_CHECK(L.size <= 8192, "layout_atlas: {} faces need a {}-texel atlas (more than 8192)", F, L.size);
  L.uvs.resize(3 * F, 2);
  for (int64_t f = 0; f < F; ++f) {
    const int64_t cell = f / 2;
    const int cx = static_cast<int>(cell % grid), cy = static_cast<int>(cell / grid);
    float p[3][2];
    corners(L.cell, static_cast<int>(f % 2), p);
    for (int k = 0; k < 3; ++k) {
      const float x = static_cast<float>(cx * L.cell) + p[k][0], y = static_cast<float>(cy * L.cell) + p[k][1];
      L.uvs.row(3 * f + k) << x / L.size, 1.0f - y / L.size;
    }
  }
  return L;
}

Image bake_atlas(const ClothedTemplate& t, const AtlasLayout& L) {
  const int64_t F = t.faces.rows();
  SPA_CHECK(L.uvs.rows() == 3 * F, "bake_atlas: layout has {} corner uvs for {} faces", L.uvs.rows(), F);
  Image img(L.size, L.size, 3, 0);
  const int grid = L.size / L.cell, c = L.cell;
  at::parallel_for(0, (F + 1) / 2, 64, [&](int64_t b, int64_t e) {
    for (int64_t cell = b; cell < e; ++cell) {
      const int cx = static_cast<int>(cell % grid), cy = static_cast<int>(cell / grid);
      for (int ty = 0; ty < c; ++ty)
        for (int tx = 0; tx < c; ++tx) {
          // Texel centre; which triangle owns it (the midline x + y = c).
          const float px = tx + 0.5f, py = ty + 0.5f;
          const int which = px + py <= static_cast<float>(c) ? 0 : 1;
          const int64_t f = 2 * cell + which;
          if (f >= F) continue;
          float p[3][2];
          corners(c, which, p);
          // Barycentrics of the texel centre, clamped into the triangle (gutter texels
          // extrapolate the nearest colour).
          const float d = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
          float b1 = ((px - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (py - p[0][1])) / d;
          float b2 = ((p[1][0] - p[0][0]) * (py - p[0][1]) - (px - p[0][0]) * (p[1][1] - p[0][1])) / d;
          b1 = std::max(b1, 0.0f), b2 = std::max(b2, 0.0f);
          if (b1 + b2 > 1) {
            const float s = b1 + b2;
            b1 /= s, b2 /= s;
          }
          const float b0 = 1 - b1 - b2;
          const Eigen::Vector3f pos = b0 * t.rest.row(t.faces(f, 0)).transpose() + b1 * t.rest.row(t.faces(f, 1)).transpose() +
                                      b2 * t.rest.row(t.faces(f, 2)).transpose();
          const int corner = b0 >= b1 && b0 >= b2 ? 0 : (b1 >= b2 ? 1 : 2);
          const Eigen::Vector3f col = t.color_at(t.material[static_cast<size_t>(t.faces(f, corner))], pos);
          uint8_t* px8 = img.at(cx * c + tx, cy * c + ty);
          for (int k = 0; k < 3; ++k) px8[k] = static_cast<uint8_t>(std::clamp(std::lround(col[k] * 255.0f), 0L, 255L));
        }
    }
  });
  return img;
}

}  // namespace spa::synth::detail
