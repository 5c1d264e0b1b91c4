#include <cstdio>

#include "spa/body/model_info.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_model_info(const Args& args) {
  CLI::App app{"Print the layout of an SMPL-X model file (.npz or .pkl).", "spa model-info"};
  fs::path path;
  app.add_option("FILE", path, "SMPL-X model file")->required();
  if (auto rc = parse_args(app, args)) return *rc;
  const auto m = body::SmplxModel::load(path);
  body::ModelInfo info;
  info.layout = m.layout();
  info.vertices = m.num_vertices(), info.faces = m.num_faces();
  info.joints = m.num_joints(), info.extra_vertex_joints = m.num_extra_vertex_joints();
  info.landmarks = m.num_landmarks();
  info.shape_components = m.num_shape_components(), info.betas = m.num_betas();
  info.expression_components = m.num_expression_components(), info.expression = m.num_expression();
  info.hand_components = m.num_hand_components();
  info.hand_vertices = static_cast<int64_t>(m.hand_vertex_ids().size());
  info.face_vertices = static_cast<int64_t>(m.face_vertex_ids().size());
  std::fputs(body::format_model_info(path.string(), info).c_str(), stdout);
  return 0;
}

}  // namespace spa::cli
