#include <cstdio>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/dist/process_group.h"
#include "spa/pipeline/evaluate.h"

namespace spa::cli {

int verb_eval(const Args& args) {
  CLI::App app{"Evaluate an avatar against a subject's scans: CD, CD-MAX, NC, volumetric IoU and bounding-box IoU for "
               "All / Hands / Face, with the posed SMPL-X body and the meshed scan points as reference rows.",
               "spa eval"};
  fs::path avatar_dir, subject_dir, out, model_path, mesh_dir;
  std::string split = "test", frames, mesher = "spectral";
  int samples = 10000, iou_grid = 128, depth = 9;
  uint64_t seed = 0;
  bool no_baselines = false, keep_strays = false, force = false;
  double trim = 0;
  CommonOptions common;
  DistOptions dist_options;
  app.add_option("--avatar", avatar_dir, "Avatar folder")->required();
  app.add_option("--subject", subject_dir, "X-Humans-layout subject folder")->required();
  app.add_option("--out", out, "Output folder (per_frame.csv, metrics.md, metrics.json): a new or empty folder")
      ->required();
  app.add_option("--model", model_path, "SMPL-X model file (default: the avatar's)");
  app.add_option("--split", split, "train or test")->capture_default_str();
  app.add_option("--frames", frames, "Frame range A:B within the split");
  app.add_option("--mesher", mesher, "spectral or open3d")->capture_default_str();
  app.add_option("--depth", depth, "open3d: octree depth")->capture_default_str();
  app.add_option("--trim", trim,
                 "spectral: drop faces farther than this many voxels from every point, for the avatar and the "
                 "scan points alike (0 = closed)")
      ->capture_default_str();
  app.add_flag("--keep-strays", keep_strays, "keep the small pieces apart from the surface that no hand point supports");
  app.add_option("--samples", samples, "Surface samples per mesh")->capture_default_str();
  app.add_option("--iou-grid", iou_grid, "Cells per axis of the volumetric IoU grid")->capture_default_str();
  app.add_option("--seed", seed, "Sampling seed")->capture_default_str();
  app.add_option("--meshes", mesh_dir,
                 "Also write each frame's avatar and scan-points meshes here (<take>_<frame>.<method>.ply): a new "
                 "or empty folder");
  app.add_flag("--force", force,
               "Replace OUT if it is an earlier spa eval output (a folder with metrics.json): the whole folder, once "
               "the inputs are read; any other non-empty OUT is still refused. A non-empty --meshes folder is "
               "written into (files of the same names overwritten, nothing removed)");
  app.add_flag("--no-baselines", no_baselines, "Skip the SMPL-X and scan-points reference rows");
  add_dist_options(app, dist_options);
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  // Every rank checks its outputs before the group forms, so none has written to them yet.
  const std::vector<std::string> own = {"metrics.json"};
  const bool replace = require_new_or_empty_output_dir(out, force, "spa eval", own);
  if (!mesh_dir.empty()) require_new_or_empty_output_dir(mesh_dir, force, "spa eval --meshes");
  // Several processes (issue #17): each evaluates a contiguous block of the frames; rank 0
  // gathers the rows in rank order (the rows of one process) and writes the outputs.
  const auto group = join_dist_group(dist_options, common);

  const auto avatar = pipeline::load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model(model_path);
  const auto subject = data::open_xhumans(subject_dir);
  if (replace && (!group || group->lead())) remove_output_dir(out, "spa eval", own);
  if (force && group && group->size() > 1) group->barrier("eval: the earlier output removed");  // same flag on every rank
  pipeline::EvalOptions opts;
  opts.split = split;
  opts.range = pipeline::FrameRange::parse(frames);
  opts.mesher.name = mesher;
  opts.mesher.depth = depth;
  opts.mesher.trim_voxels = trim;
  opts.drop_strays = !keep_strays;
  opts.metrics.samples = samples;
  opts.metrics.iou_grid = iou_grid;
  opts.metrics.seed = seed;
  opts.baselines = !no_baselines;
  opts.mesh_dir = mesh_dir;
  if (!mesh_dir.empty()) fs::create_directories(mesh_dir);
  if (group) opts.shard = group->rank(), opts.shards = group->size();
  auto report = pipeline::evaluate_avatar(avatar, model, subject, opts);
  if (group && group->size() > 1) {
    const std::string mine = pipeline::eval_report_json(report)["rows"].dump();
    std::vector<pipeline::EvalRow> rows;
    for (int r = 0; r < group->size(); ++r) {
      std::string bytes = group->rank() == r ? mine : std::string();
      group->broadcast_bytes(bytes, r, fmt::format("eval rows of rank {}", r));
      if (!group->lead()) continue;
      auto part = pipeline::eval_rows_from_json(Json::parse(bytes), fmt::format("eval rows of rank {}", r));
      rows.insert(rows.end(), part.begin(), part.end());
    }
    if (!group->lead()) return 0;
    report.rows = std::move(rows);
    report.markdown = pipeline::mean_table_markdown(report.rows, report.train_seconds);
  }
  pipeline::write_eval_report(report, out);
  if (!common.quiet) std::fputs(report.markdown.c_str(), stdout);
  return 0;
}

}  // namespace spa::cli
