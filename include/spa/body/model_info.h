// What `spa model-info` prints about a body model, as one text: spa-cli (from SmplxModel) and the
// `spa` front (from SmplxEigen) fill the same struct, so their outputs cannot drift apart.
#pragma once
#include <cstdint>
#include <string>

namespace spa::body {

struct ModelInfo {
  std::string layout;
  int64_t vertices = 0, faces = 0, joints = 0, extra_vertex_joints = 0, landmarks = 0;
  int64_t shape_components = 0, betas = 0, expression_components = 0, expression = 0, hand_components = 0;
  int64_t hand_vertices = 0, face_vertices = 0;
};

// The lines `spa model-info FILE` prints, each ending in '\n'.
std::string format_model_info(const std::string& file, const ModelInfo& info);

}  // namespace spa::body
