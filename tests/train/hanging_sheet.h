// A garment test case shared by the garment fits' tests: a 20 x 20 cm sheet hanging 30-50 cm below
// a hip at the origin, on a 1 cm grid (kSheetN x kSheetN vertices, two triangles a cell, facing
// +z), and the hip's flexion about the x axis through the origin as a 4x4 bone.
#pragma once
#include <torch/torch.h>

#include <cmath>

#include "spa/core/types.h"

namespace spa::train::test {

constexpr int kSheetN = 21;

inline MatX3f hanging_sheet() {
  MatX3f grid(kSheetN * kSheetN, 3);
  for (int i = 0; i < kSheetN; ++i)
    for (int j = 0; j < kSheetN; ++j) grid.row(i * kSheetN + j) << -0.1f + 0.01f * j, -0.3f - 0.01f * i, 0.0f;
  return grid;
}

inline MatX3i hanging_sheet_faces() {
  MatX3i faces(2 * (kSheetN - 1) * (kSheetN - 1), 3);
  int f = 0;
  for (int i = 0; i + 1 < kSheetN; ++i)
    for (int j = 0; j + 1 < kSheetN; ++j) {
      const int a = i * kSheetN + j, b = a + 1, c = a + kSheetN, d = c + 1;
      faces.row(f++) << a, c, b;  // facing +z
      faces.row(f++) << b, c, d;
    }
  return faces;
}

// Rotation by `angle` (radians) about the x axis through the origin: a hip flexing.
inline torch::Tensor hip_flex(double angle) {
  auto b = torch::eye(4);
  b[1][1] = std::cos(angle), b[1][2] = -std::sin(angle);
  b[2][1] = std::sin(angle), b[2][2] = std::cos(angle);
  return b;
}

}  // namespace spa::train::test
