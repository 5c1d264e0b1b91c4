// Baked glTF 2.0 export: one mesh whose vertices move by morph targets (one per key frame)
// driven by a weights animation, so a player shows exactly the positions spa computed (offsets
// included) with no skinning. Positions are quantised to int16 (KHR_mesh_quantization) when the
// rounding error stays under kBakedTolerance, else kept as floats.
#pragma once
#include <string>
#include <vector>

#include "spa/core/fs.h"
#include "spa/core/mesh.h"

namespace spa::exporter {

constexpr double kBakedTolerance = 5e-5;  // metres: the largest rounding error quantisation may add

struct BakedMesh {
  Mesh mesh;                  // base positions (the rest pose), faces, colours (COLOR_0)
  VecXi part_labels;          // [V] part ids written as `_PART`; empty: none
  std::vector<MatX3f> keys;   // [K] vertex positions [V,3] of each key frame
  std::vector<double> times;  // [K] seconds, increasing
  std::string name = "motion";
};

struct BakedReport {
  bool quantised = false;
  double step = 0;            // metres per int16 unit when quantised
  int64_t bytes = 0;          // file size
};

// Writes atomically; throws spa::Error naming the file on inconsistent shapes.
BakedReport write_baked_glb(const fs::path& path, const BakedMesh& baked);

}  // namespace spa::exporter
