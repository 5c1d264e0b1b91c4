#include <cstdio>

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
  int64_t hand = 0, face = 0;
  hand = static_cast<int64_t>(m.hand_vertex_ids().size());
  face = static_cast<int64_t>(m.face_vertex_ids().size());
  std::printf("file:                 %s\n", path.c_str());
  std::printf("layout:               %s\n", m.layout().c_str());
  std::printf("vertices / faces:     %lld / %lld\n", static_cast<long long>(m.num_vertices()),
              static_cast<long long>(m.num_faces()));
  std::printf("joints:               %lld (+ %lld extra vertex joints, %lld landmarks)\n",
              static_cast<long long>(m.num_joints()), static_cast<long long>(m.num_extra_vertex_joints()),
              static_cast<long long>(m.num_landmarks()));
  std::printf("shape components:     %lld in the file, %lld used\n", static_cast<long long>(m.num_shape_components()),
              static_cast<long long>(m.num_betas()));
  std::printf("expression components:%lld in the file, %lld used\n",
              static_cast<long long>(m.num_expression_components()), static_cast<long long>(m.num_expression()));
  std::printf("hand PCA components:  %lld per hand\n", static_cast<long long>(m.num_hand_components()));
  std::printf("hand / face vertices: %lld / %lld\n", static_cast<long long>(hand), static_cast<long long>(face));
  return 0;
}

}  // namespace spa::cli
