// spa train --model MODEL.npz --subject DIR --out AVATAR [--preset tiny|demo|cpu|paper]
//           [--config FILE.json] [--resume | --force] [--seed N] [--threads N] [--stop-after N] [--eval-test]
//           [--dist] [--dist-timeout SECONDS]   (data parallel; see docs/guide/distributed.md)
// spa train --print-config [--preset P] [--config FILE.json] [--seed N]   (the resolved config; no training)
// spa train --list-presets   (the built-in presets, presets/*.json, each with its description)
#include <fmt/ranges.h>

#include <algorithm>
#include <cstdio>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/data/xhumans.h"
#include "spa/dist/process_group.h"
#include "spa/train/point_metrics.h"
#include "spa/train/presets.h"
#include "spa/train/trainer.h"

namespace spa::cli {

int verb_train(const Args& args) {
  CLI::App app{"Train an avatar from a subject's scans (docs/METHOD.md sections 2-7). Writes AVATAR/avatar.json + "
               "avatar.npz, train_config.json, train_log.csv, loss_curve.png.",
               "spa train"};
  std::string model_path, subject, out, preset, config_path;
  bool resume = false, force = false, eval_test = false;
  DistOptions dist_options;
  int64_t seed = -1, stop_after = -1;
  int eval_frames = 0;
  CommonOptions common;
  bool print_config = false;
  bool list_presets = false;
  auto* model_opt = app.add_option("--model", model_path, "SMPL-X model file (.npz / .pkl)")->required();
  auto* subject_opt = app.add_option("--subject", subject, "subject folder in the X-Humans layout")->required();
  auto* out_opt =
      app.add_option("--out", out, "output avatar folder: a new or empty folder (or an earlier run's, with --resume)")
          ->required();
  app.add_option("--preset", preset, fmt::format("training preset: {} (default cpu, or the config's)",
                                                 fmt::join(train::TrainOptions::preset_names(), " | ")));
  app.add_option("--config", config_path, "JSON config patched over the preset (keys of train_config.json)");
  app.add_flag("--resume", resume, "continue from AVATAR/checkpoint.pt (same preset and config)");
  app.add_flag("--force", force,
               "replace AVATAR if spa train wrote it (avatar.json, train_config.json or checkpoint.pt in it): the "
               "whole folder is removed once the inputs are read; any other non-empty folder is still refused");
  app.add_option("--seed", seed, "random seed (default 0, or the config's)");
  app.add_option("--stop-after", stop_after, "stop after this many steps in total, as if interrupted (testing)");
  app.add_flag("--eval-test", eval_test, "afterwards, report point CD / NC on the test split (and of the body alone)");
  app.add_option("--eval-frames", eval_frames, "with --eval-test: at most this many test frames (0 = all)");
  app.add_flag("--print-config", print_config,
               "print the resolved config (JSON) of --preset, --config, --seed and --stop-after, and exit without "
               "training (--model, --subject and --out are then not needed)");
  app.add_flag("--list-presets", list_presets,
               "list the presets (name and description; their files: presets/*.json, installed to share/spa/presets) "
               "and exit");
  add_dist_options(app, dist_options);
  add_common_options(app, common);
  // --print-config needs no inputs: CLI11 checks required options while parsing, so relax them first.
  if (std::find(args.begin(), args.end(), "--print-config") != args.end() ||
      std::find(args.begin(), args.end(), "--list-presets") != args.end())
    for (auto* opt : {model_opt, subject_opt, out_opt}) opt->required(false);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  if (list_presets) {
    for (const auto& p : train::builtin_presets())
      std::printf("%-6s %s\n", p.name.c_str(), train::preset_description(train::builtin_preset_json(p.name)).c_str());
    return 0;
  }

  // The group first: a bad RANK / WORLD_SIZE is reported before the model and scans are read.
  const auto group = join_dist_group(dist_options, common);
  const bool lead = !group || group->lead();

  const Json config = config_path.empty() ? Json::object() : read_json_file(config_path);
  auto options = train::TrainOptions::resolve(preset, config, config_path.empty() ? "config" : config_path);
  if (seed >= 0) options.seed = static_cast<uint64_t>(seed);
  if (stop_after >= 0) options.stop_after = stop_after;
  if (print_config) {
    std::printf("%s\n", options.to_json().dump(2).c_str());
    return 0;
  }

  const auto model = body::SmplxModel::load(model_path);
  train::TrainRequest req;
  req.subject = subject;
  req.out = out;
  req.model_path = model_path;
  req.resume = resume;
  req.force = force;
  req.group = group;
  log::info("training preset '{}' (seed {}) on {} -> {}", options.preset, options.seed, subject, out);
  auto result = train::train_avatar(model, req, options);
  if (!lead) return 0;
  if (!result.completed) {
    log::info("stopped after {} of {} steps; continue with the same command and --resume", result.steps_done,
              result.steps_total);
    return 0;
  }
  log::info("avatar written to {} ({} points, {} steps, {:.1f} s)", out, result.avatar.num_points(),
            result.steps_done, result.seconds);
  if (eval_test) {
    const auto sub = data::open_xhumans(subject, {options.mesh_format, /*check_atlas=*/false});
    train::SplitEvalOptions eo;
    eo.max_frames = eval_frames;
    const auto m = train::evaluate_split(result.avatar, model, sub.test, eo);
    Json j{{"frames", m.frames},
           {"avatar_points", {{"cd_mm", m.avatar.cd_mm}, {"nc", m.avatar.nc}}},
           {"body_model", {{"cd_mm", m.body.cd_mm}, {"nc", m.body.nc}}},
           {"train_seconds", result.seconds},
           {"preset", options.preset}};
    write_json_file(fs::path(out) / "eval_points.json", j);
    std::printf("test split (%d frames)   CD [mm]   NC\n", m.frames);
    std::printf("  avatar points          %7.3f   %.4f\n", m.avatar.cd_mm, m.avatar.nc);
    std::printf("  posed body model       %7.3f   %.4f\n", m.body.cd_mm, m.body.nc);
  }
  return 0;
}

}  // namespace spa::cli
