#include <cstdio>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/pipeline/animate.h"
#include "spa/pipeline/export_avatar.h"

namespace spa::cli {

int verb_animate(const Args& args) {
  CLI::App app{"Pose an avatar (plain or composed) with a motion and write coloured meshes. SRC is an X-Humans take "
               "folder (or a split folder of takes), a GRAB/AMASS SMPL-X .npz sequence, or one SMPL-X params file "
               "(.pkl/.json/.npz).",
               "spa animate"};
  fs::path avatar_dir, motion, out, model_path;
  std::string mesher = "spectral", frames, format = "ply", export_format;
  int depth = 9, resolution = 0;
  bool points = false, render = false;
  CommonOptions common;
  app.add_option("--avatar", avatar_dir, "Avatar folder (spa train or spa compose output)")->required();
  app.add_option("--motion", motion, "Motion source: take folder, AMASS .npz or params file");
  app.add_option("--out", out, "Output folder")->required();
  app.add_option("--model", model_path, "SMPL-X model file (default: the one the avatar was trained with)");
  app.add_option("--mesher", mesher, "Mesher: spectral (ours) or open3d (screened Poisson)")->capture_default_str();
  app.add_option("--depth", depth, "open3d: octree depth")->capture_default_str();
  app.add_option("--resolution", resolution, "spectral: grid cells along the longest side (0 = auto)");
  app.add_option("--frames", frames, "Frame range A:B (B exclusive)");
  app.add_option("--format", format, "Mesh format: ply or obj")->capture_default_str();
  app.add_flag("--points", points, "Also write the posed points with labels (PLY)");
  app.add_flag("--render", render, "Render a PNG per frame and a contact sheet");
  app.add_option("--export", export_format,
                 "glb: also export a rigged glTF of the avatar in the canonical pose (loses pose-dependent offsets)");
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);

  const auto avatar = pipeline::load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model(model_path);
  if (!export_format.empty()) {
    SPA_CHECK(export_format == "glb", "--export: unknown format '{}'; valid: glb", export_format);
    pipeline::export_avatar_glb(avatar, model, out / "avatar.glb", {});
    log::info("wrote {}", (out / "avatar.glb").string());
    if (motion.empty()) return 0;
  }
  SPA_CHECK(!motion.empty(), "--motion is required (unless only --export is asked for)");
  const auto motion_frames = pipeline::load_motion(motion, model, pipeline::FrameRange::parse(frames));

  pipeline::AnimateOptions opts;
  opts.mesher.name = mesher;
  opts.mesher.depth = depth;
  opts.mesher.resolution = resolution;
  opts.mesher.verbose = common.verbose;
  opts.format = format;
  opts.write_points = points;
  opts.render = render;
  opts.verbose = common.verbose;
  const auto report = pipeline::animate(avatar, model, motion_frames, out, opts);
  log::info("animate: {} frames in {:.1f}s ({:.2f} frames/s) -> {}", report.frames, report.seconds,
            report.frames / std::max(report.seconds, 1e-9), out.string());
  return 0;
}

}  // namespace spa::cli
