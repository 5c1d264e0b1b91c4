#include <cstdio>
#include <optional>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/dist/process_group.h"
#include "spa/pipeline/animate.h"
#include "spa/pipeline/export_avatar.h"
#include "spa/pipeline/fixed_topology.h"

namespace spa::cli {

int verb_animate(const Args& args) {
  CLI::App app{"Pose an avatar (plain or composed) with a motion and write coloured meshes. SRC is an X-Humans take "
               "folder (or a split folder of takes), a GRAB/AMASS SMPL-X .npz sequence, or one SMPL-X params file "
               "(.pkl/.json/.npz).",
               "spa animate"};
  fs::path avatar_dir, motion, out, model_path;
  std::string mesher = "spectral", frames, format = "ply", export_format, topology = "remesh";
  int depth = 9, resolution = 0, keyframes = 1;
  bool points = false, render = false, keep_strays = false, force = false;
  double trim = 0;
  CommonOptions common;
  DistOptions dist_options;
  app.add_option("--avatar", avatar_dir, "Avatar folder (spa train or spa compose output)")->required();
  app.add_option("--motion", motion, "Motion source: take folder, AMASS .npz or params file");
  app.add_option("--out", out, "Output folder: a new or empty folder")->required();
  app.add_flag("--force", force,
               "Replace OUT if it is an earlier spa animate output (a folder with animate.json or DONE): the whole "
               "folder, once the avatar is read; any other non-empty folder is still refused");
  app.add_option("--model", model_path, "SMPL-X model file (default: the one the avatar was trained with)");
  app.add_option("--mesher", mesher, "Mesher: spectral (ours) or open3d (screened Poisson)")->capture_default_str();
  app.add_option("--depth", depth, "open3d: octree depth")->capture_default_str();
  app.add_option("--resolution", resolution, "spectral: grid cells along the longest side (0 = auto)");
  app.add_option("--trim", trim,
                 "spectral: drop faces farther than this many voxels from every point (opens the caps the "
                 "solve puts over the scans' holes; 0 = closed)")
      ->capture_default_str();
  app.add_flag("--keep-strays", keep_strays,
               "keep the small pieces apart from the surface that no hand point supports (dropped by default: mesh/stray_pieces.h)");
  app.add_option("--frames", frames, "Frame range A:B (B exclusive)");
  app.add_option("--format", format, "Mesh format: ply or obj")->capture_default_str();
  app.add_flag("--points", points, "Also write the posed points with labels (PLY)");
  app.add_flag("--render", render, "Render a PNG per frame and a contact sheet");
  app.add_option("--export", export_format,
                 "glb: also write avatar.glb, the rigged avatar (canonical mesh, skin) with the motion as a skeletal "
                 "clip (plain LBS: no pose-dependent offsets); glb-baked: also write avatar_baked.glb, the exact "
                 "posed meshes (offsets included, --topology fixed) as morph targets with a weights animation");
  app.add_option("--keyframes", keyframes, "glb-baked: a morph target every K frames (and the last)")->capture_default_str();
  app.add_option("--topology", topology,
                 "remesh: a new surface per frame; fixed: the rest mesh moved per frame (what glb-baked holds)")
      ->capture_default_str();
  add_dist_options(app, dist_options);
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  // Every rank checks --out before the group forms, so none has written to it yet.
  const std::vector<std::string> own = {"animate.json", "DONE"};
  const bool replace = require_new_or_empty_output_dir(out, force, "spa animate", own);
  // Several processes (issue #17): each writes a contiguous block of the frames; rank 0 writes
  // the exported files and, once every rank is done, the contact sheet, animate.json and DONE.
  const auto group = join_dist_group(dist_options, common);
  const bool lead = !group || group->lead(), sharded = group && group->size() > 1;

  SPA_CHECK(export_format.empty() || export_format == "glb" || export_format == "glb-baked",
            "--export: unknown format '{}'; valid: glb, glb-baked", export_format);
  SPA_CHECK(topology == "remesh" || topology == "fixed", "--topology: unknown value '{}'; valid: remesh, fixed", topology);
  SPA_CHECK(keyframes >= 1, "--keyframes {}: must be >= 1", keyframes);
  SPA_CHECK(!motion.empty() || export_format == "glb",
            "--motion is required (unless only --export glb, the rig without a clip, is asked for)");
  const auto avatar = pipeline::load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model(model_path);
  if (replace && lead) remove_output_dir(out, "spa animate", own);
  if (force && sharded) group->barrier("animate: the earlier output removed");  // same flag on every rank
  ensure_writable_dir(out);
  if (motion.empty()) {
    if (!lead) return 0;
    pipeline::export_avatar_glb(avatar, model, out / "avatar.glb", {});
    log::info("wrote {} (no motion: the rig without a clip)", (out / "avatar.glb").string());
    return 0;
  }
  const auto motion_frames = pipeline::load_motion(motion, model, pipeline::FrameRange::parse(frames));
  const double fps = pipeline::motion_frame_rate(motion);
  pipeline::ExportOptions eo;
  eo.mesher.name = mesher;
  eo.mesher.depth = depth;
  eo.mesher.resolution = resolution;
  if (export_format == "glb" && lead) {
    pipeline::export_avatar_glb(avatar, model, out / "avatar.glb", eo, motion_frames, fps);
    log::info("wrote {} ({} frames at {} fps)", (out / "avatar.glb").string(), motion_frames.size(), fps);
  }
  std::optional<pipeline::FixedTopology> fixed;
  if (export_format == "glb-baked" || topology == "fixed") fixed = pipeline::fixed_topology(avatar, model, eo);
  if (export_format == "glb-baked" && lead) {
    const auto r = pipeline::export_baked_glb(avatar, model, *fixed, motion_frames, fps, keyframes, out / "avatar_baked.glb");
    log::info("wrote {}: {} bytes, {} vertices, positions {}", (out / "avatar_baked.glb").string(), r.bytes,
              fixed->mesh.num_vertices(), r.quantised ? fmt::format("int16 (step {:.2g} m)", r.step) : "float");
  }

  pipeline::AnimateOptions opts;
  if (topology == "fixed") opts.fixed = &*fixed;
  opts.mesher.name = mesher;
  opts.mesher.depth = depth;
  opts.mesher.resolution = resolution;
  opts.mesher.trim_voxels = trim;
  opts.drop_strays = !keep_strays;
  opts.mesher.verbose = common.verbose;
  opts.format = format;
  opts.write_points = points;
  opts.render = render;
  opts.verbose = common.verbose;
  if (sharded) opts.shard = group->rank(), opts.shards = group->size();
  auto report = pipeline::animate(avatar, model, motion_frames, out, opts);
  if (sharded) {
    group->barrier("animate: every rank's frames written");
    if (!lead) return 0;
    report.frames = static_cast<int64_t>(motion_frames.size());
    pipeline::finish_animation(motion_frames, out, opts, report);
  }
  log::info("animate: {} frames in {:.1f}s ({:.2f} frames/s) -> {}", report.frames, report.seconds,
            report.frames / std::max(report.seconds, 1e-9), out.string());
  return 0;
}

}  // namespace spa::cli
