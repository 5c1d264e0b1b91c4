// Marching cubes on a dense scalar grid, built to be topologically consistent: every ambiguous
// cube face is resolved from the corner signs alone (the inside corners are cut off separately),
// so both cubes sharing a face agree, and the output is closed and edge-manifold wherever the
// level set stays inside the grid. Vertices are welded (one per crossed grid edge).
#pragma once
#include <array>
#include <cstdint>

#include "spa/core/types.h"

namespace spa::mesh {

// A scalar field on nodes origin + h * (i, j, k), stored at data[i * stride_i + j * stride_j + k].
struct GridView {
  const float* data = nullptr;
  std::array<int, 3> dims{0, 0, 0};  // nodes along x, y, z
  int64_t stride_i = 0, stride_j = 0;
  std::array<double, 3> origin{0, 0, 0};
  double h = 1;
  float at(int i, int j, int k) const { return data[i * stride_i + j * stride_j + k]; }
};

// Level set {f = iso}; "inside" is f < iso and faces are counter-clockwise seen from the
// outside (f > iso) side. vertices [V,3] world coordinates, faces [F,3]. Multi-threaded over x slabs.
void marching_cubes(const GridView& grid, float iso, MatX3f* vertices, MatX3i* faces);

}  // namespace spa::mesh
