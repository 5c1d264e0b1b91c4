#include "spa/body/model_info.h"

#include <fmt/format.h>

namespace spa::body {

std::string format_model_info(const std::string& file, const ModelInfo& m) {
  std::string out;
  out += fmt::format("file:                 {}\n", file);
  out += fmt::format("layout:               {}\n", m.layout);
  out += fmt::format("vertices / faces:     {} / {}\n", m.vertices, m.faces);
  out += fmt::format("joints:               {} (+ {} extra vertex joints, {} landmarks)\n", m.joints,
                     m.extra_vertex_joints, m.landmarks);
  out += fmt::format("shape components:     {} in the file, {} used\n", m.shape_components, m.betas);
  out += fmt::format("expression components:{} in the file, {} used\n", m.expression_components, m.expression);
  out += fmt::format("hand PCA components:  {} per hand\n", m.hand_components);
  out += fmt::format("hand / face vertices: {} / {}\n", m.hand_vertices, m.face_vertices);
  return out;
}

}  // namespace spa::body
