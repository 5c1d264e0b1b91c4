#include "spa/body/params_io.h"
#include "spa/body/parts.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/log.h"
#include "spa/core/torch_eigen.h"
#include "spa/io/mesh_io.h"
#include "spa/io/ply.h"

namespace spa::cli {

int verb_pose(const Args& args) {
  CLI::App app{"Pose a body model with SMPL-X parameters (X-Humans keys and conventions: hand poses relative to "
               "the hand mean, transl in world coordinates) and write the mesh.",
               "spa pose"};
  fs::path model_path, params_path, out, joints_out;
  bool no_correctives = false, flat_hand_mean = false, color_parts = false;
  app.add_option("--model", model_path, "SMPL-X model file (.npz / .pkl)")->required();
  app.add_option("--params", params_path, "SMPL-X params (.json / .pkl / .npz)")->required();
  app.add_option("--out", out, "Output mesh (.ply / .obj)")->required();
  app.add_option("--joints", joints_out, "Also write the posed joints as a PLY point cloud");
  app.add_flag("--no-correctives", no_correctives, "Skip the pose-corrective blend shapes");
  app.add_flag("--flat-hand-mean", flat_hand_mean, "Hand poses are absolute (do not add the hand mean)");
  app.add_flag("--color-parts", color_parts, "Colour vertices by their semantic part");
  if (auto rc = parse_args(app, args)) return *rc;

  const auto model = body::SmplxModel::load(model_path);
  const auto params = body::load_params(params_path, model);
  body::SmplxForwardOptions fo;
  fo.pose_correctives = !no_correctives;
  fo.flat_hand_mean = flat_hand_mean;
  torch::NoGradGuard no_grad;
  const auto posed = model.forward(params, fo);
  Mesh mesh;
  mesh.vertices = to_matx3f(posed.vertices[0]);
  mesh.faces = to_matx3i(model.faces());
  mesh.normals = per_vertex_normals(mesh.vertices, mesh.faces);
  const auto& parts = model.vertex_parts();
  mesh.labels = Eigen::Map<const VecXi>(parts.data(), static_cast<int64_t>(parts.size()));
  if (color_parts) {
    mesh.colors.resize(mesh.num_vertices(), 3);
    for (int64_t v = 0; v < mesh.num_vertices(); ++v) {
      const auto c = body::part_color(parts[v]);
      mesh.colors.row(v) << c[0], c[1], c[2];
    }
  }
  io::write_mesh(out, mesh);
  if (!joints_out.empty()) {
    Mesh joints;
    joints.vertices = to_matx3f(posed.joints[0]);
    io::write_ply(joints_out, joints);
  }
  log::info("wrote {} ({} vertices, {} faces)", out.string(), mesh.num_vertices(), mesh.num_faces());
  return 0;
}

}  // namespace spa::cli
