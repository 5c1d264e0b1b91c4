// Inside/outside classification of the cell centres of a regular grid against a closed triangle
// mesh, by ray parity along the grid lines with Embree (one ray per grid line and axis, so a
// 128^3 grid costs 3 * 128^2 rays, not 2 million). Each axis gives a parity vote; the majority
// wins, which absorbs the rare ray that grazes an edge or slips through a small hole.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "spa/core/types.h"

namespace spa::geometry {

struct GridSpec {
  Eigen::AlignedBox3f box;  // the grid covers this box
  int n[3] = {128, 128, 128};  // cells per axis; cell (i, j, k) has its centre at box.min + (i+0.5, j+0.5, k+0.5) * h
  int64_t count() const { return int64_t(n[0]) * n[1] * n[2]; }
  int64_t index(int i, int j, int k) const { return (int64_t(k) * n[1] + j) * n[0] + i; }  // x fastest
  Eigen::Vector3f center(int i, int j, int k) const;
};

// [count()] 1 = inside, 0 = outside. vertices [V,3], faces [F,3] (F >= 1); open meshes give
// best-effort answers (the majority vote over the three axes).
std::vector<uint8_t> grid_inside(const MatX3f& vertices, const MatX3i& faces, const GridSpec& grid);

}  // namespace spa::geometry
