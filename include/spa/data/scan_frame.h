// One training or test frame: a posed scan and its SMPL-X fit (docs/METHOD.md sections 2, 11).
#pragma once
#include <string>

#include "spa/body/smplx_model.h"
#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::data {

struct ScanFrame {
  std::string take, frame_id;
  Mesh scan;                  // world coordinates (subtract params.transl for the template space)
  body::SmplxParams params;   // B = 1
  VecXi regions;              // [V] per scan vertex (data/regions.h), empty unless requested
};

}  // namespace spa::data
