#include <cstdio>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/pipeline/evaluate.h"

namespace spa::cli {

int verb_eval(const Args& args) {
  CLI::App app{"Evaluate an avatar against a subject's scans: CD, CD-MAX, NC, volumetric IoU and bounding-box IoU for "
               "All / Hands / Face, with the posed SMPL-X body and the meshed scan points as reference rows.",
               "spa eval"};
  fs::path avatar_dir, subject_dir, out, model_path;
  std::string split = "test", frames, mesher = "spectral";
  int samples = 10000, iou_grid = 128, depth = 9;
  uint64_t seed = 0;
  bool no_baselines = false;
  CommonOptions common;
  app.add_option("--avatar", avatar_dir, "Avatar folder")->required();
  app.add_option("--subject", subject_dir, "X-Humans-layout subject folder")->required();
  app.add_option("--out", out, "Output folder (per_frame.csv, metrics.md, metrics.json)")->required();
  app.add_option("--model", model_path, "SMPL-X model file (default: the avatar's)");
  app.add_option("--split", split, "train or test")->capture_default_str();
  app.add_option("--frames", frames, "Frame range A:B within the split");
  app.add_option("--mesher", mesher, "spectral or open3d")->capture_default_str();
  app.add_option("--depth", depth, "open3d: octree depth")->capture_default_str();
  app.add_option("--samples", samples, "Surface samples per mesh")->capture_default_str();
  app.add_option("--iou-grid", iou_grid, "Cells per axis of the volumetric IoU grid")->capture_default_str();
  app.add_option("--seed", seed, "Sampling seed")->capture_default_str();
  app.add_flag("--no-baselines", no_baselines, "Skip the SMPL-X and scan-points reference rows");
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);

  const auto avatar = pipeline::load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model(model_path);
  const auto subject = data::open_xhumans(subject_dir);
  pipeline::EvalOptions opts;
  opts.split = split;
  opts.range = pipeline::FrameRange::parse(frames);
  opts.mesher.name = mesher;
  opts.mesher.depth = depth;
  opts.metrics.samples = samples;
  opts.metrics.iou_grid = iou_grid;
  opts.metrics.seed = seed;
  opts.baselines = !no_baselines;
  const auto report = pipeline::evaluate_avatar(avatar, model, subject, opts);
  pipeline::write_eval_report(report, out);
  if (!common.quiet) std::fputs(report.markdown.c_str(), stdout);
  return 0;
}

}  // namespace spa::cli
