#include <algorithm>

#include "spa/body/params_io.h"
#include "spa/body/parts.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/core/torch_eigen.h"
#include "spa/io/mesh_io.h"
#include "spa/io/ply.h"
#include "spa/pipeline/motion_source.h"

namespace spa::cli {
namespace {

// The posed mesh of batch row b: vertices, the model's faces, normals, part labels (and colours).
Mesh posed_mesh(const body::SmplxOutput& posed, int64_t b, const MatX3i& faces, const VecXi& labels,
                const MatX3u8& colors) {
  Mesh mesh;
  mesh.vertices = to_matx3f(posed.vertices[b]);
  mesh.faces = faces;
  mesh.normals = per_vertex_normals(mesh.vertices, mesh.faces);
  mesh.labels = labels;
  mesh.colors = colors;
  return mesh;
}

Mesh posed_joints(const body::SmplxOutput& posed, int64_t b) {
  Mesh joints;
  joints.vertices = to_matx3f(posed.joints[b]);
  return joints;
}

bool same_widths(const body::SmplxParams& a, const body::SmplxParams& b) {
  return a.betas.size(1) == b.betas.size(1) && a.expression.size(1) == b.expression.size(1) &&
         a.left_hand_pose.size(1) == b.left_hand_pose.size(1);
}

}  // namespace

int verb_pose(const Args& args) {
  CLI::App app{"Pose a body model with SMPL-X parameters (X-Humans keys and conventions: hand poses relative to "
               "the hand mean, transl in world coordinates) and write the mesh. With a sequence (an AMASS / GRAB "
               ".npz, or a folder of params files or X-Humans takes) --out is a folder and every frame is posed "
               "in this one process, in batches.",
               "spa pose"};
  fs::path model_path, params_path, out, joints_out;
  bool no_correctives = false, flat_hand_mean = false, color_parts = false, force = false;
  std::string frames;
  int64_t batch = 32;
  app.add_option("--model", model_path, "SMPL-X model file (.npz / .pkl)")->required();
  app.add_option("--params", params_path,
                 "SMPL-X params (.json / .pkl / .npz), or a sequence: AMASS / GRAB .npz, or a folder of params files")
      ->required();
  app.add_option("--out", out,
                 "Output mesh (.ply / .obj, replaced atomically); for a sequence a new or empty folder, one FRAME.ply "
                 "per frame")
      ->required();
  app.add_option("--joints", joints_out, "Also write the posed joints as a PLY point cloud (a folder for a sequence)");
  app.add_flag("--force", force,
               "sequence: write into non-empty --out / --joints folders (files of the same names are overwritten, "
               "nothing is removed)");
  app.add_flag("--no-correctives", no_correctives, "Skip the pose-corrective blend shapes");
  app.add_flag("--flat-hand-mean", flat_hand_mean, "Hand poses are absolute (do not add the hand mean)");
  app.add_flag("--color-parts", color_parts, "Colour vertices by their semantic part");
  app.add_option("--frames", frames, "sequence: frame range A:B (B exclusive)");
  app.add_option("--batch", batch, "sequence: frames per forward pass")->check(CLI::Range(1, 4096))->capture_default_str();
  CommonOptions common;
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);

  // A single params file is read (and a bad one rejected, within its parser budget) before the
  // body model, which costs seconds to load.
  const bool sequence = pipeline::is_motion_sequence(params_path);
  body::ParamArrays single;
  if (!sequence) single = body::read_param_arrays(params_path);
  if (sequence) {
    require_new_or_empty_output_dir(out, force, "spa pose");
    if (!joints_out.empty()) require_new_or_empty_output_dir(joints_out, force, "spa pose --joints");
  }
  const auto model = body::SmplxModel::load(model_path);
  body::SmplxForwardOptions fo;
  fo.pose_correctives = !no_correctives;
  fo.flat_hand_mean = flat_hand_mean;
  torch::NoGradGuard no_grad;
  const MatX3i faces = to_matx3i(model.faces());
  const auto& parts = model.vertex_parts();
  const VecXi labels = Eigen::Map<const VecXi>(parts.data(), static_cast<int64_t>(parts.size()));
  MatX3u8 colors;
  if (color_parts) {
    colors.resize(labels.rows(), 3);
    for (int64_t v = 0; v < labels.rows(); ++v) {
      const auto c = body::part_color(parts[v]);
      colors.row(v) << c[0], c[1], c[2];
    }
  }

  if (!sequence) {
    SPA_CHECK(frames.empty(), "--frames needs a sequence (an AMASS .npz or a folder), got the params file {}",
              params_path.string());
    const auto posed = model.forward(body::params_from_arrays(single, params_path.string(), model), fo);
    const Mesh mesh = posed_mesh(posed, 0, faces, labels, colors);
    io::write_mesh(out, mesh);
    if (!joints_out.empty()) io::write_ply(joints_out, posed_joints(posed, 0));
    log::info("wrote {} ({} vertices, {} faces)", out.string(), mesh.num_vertices(), mesh.num_faces());
    return 0;
  }

  const auto motion = pipeline::load_motion(params_path, model, pipeline::FrameRange::parse(frames));
  ensure_writable_dir(out);
  if (!joints_out.empty()) ensure_writable_dir(joints_out);
  Progress progress("pose", static_cast<int64_t>(motion.size()));
  for (size_t start = 0; start < motion.size();) {
    std::vector<body::SmplxParams> chunk = {motion[start].params};
    while (start + chunk.size() < motion.size() && static_cast<int64_t>(chunk.size()) < batch &&
           same_widths(motion[start + chunk.size()].params, chunk[0]))
      chunk.push_back(motion[start + chunk.size()].params);
    const auto posed = model.forward(body::SmplxParams::cat(chunk), fo);
    for (size_t b = 0; b < chunk.size(); ++b) {
      std::string name = motion[start + b].name;
      std::replace(name.begin(), name.end(), '/', '_');
      io::write_ply(out / (name + ".ply"), posed_mesh(posed, static_cast<int64_t>(b), faces, labels, colors));
      if (!joints_out.empty()) io::write_ply(joints_out / (name + ".ply"), posed_joints(posed, static_cast<int64_t>(b)));
      progress.tick();
    }
    start += chunk.size();
  }
  progress.finish();
  log::info("wrote {} frames to {} ({} vertices, {} faces each)", motion.size(), out.string(), model.num_vertices(),
            model.num_faces());
  return 0;
}

}  // namespace spa::cli
