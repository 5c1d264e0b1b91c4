// `spa demo`: the main job on the embedded synthetic default, through the same verbs a user runs,
// so that it exercises exactly the user-facing code: body model -> two clothed subjects -> trained
// avatars -> animation of a test take, virtual try-on, renders, evaluation -> one-page report
// (report.md, and report.html with the web viewer embedded: demo_report.h).
// Every step is skipped when its output exists (a rerun resumes), unless --fresh. The demo works
// only in a new or empty folder or one it made before (demo.json): it removes its own step
// folders there, and nothing else.
#include <chrono>
#include <cstdio>

#include "spa/cli/cli.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "demo_report.h"
#include "static_server.h"

namespace spa::cli {
namespace {

struct DemoStep {
  std::string title;
  fs::path output;  // the step is skipped when this exists (unless --fresh)
  std::vector<std::string> args;
};

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int verb_demo(const Args& args) {
  CLI::App app{"The main job on the synthetic default: body model -> two clothed subjects -> trained avatars -> "
               "animation, virtual try-on, renders, evaluation -> report.md, report.html (spa view it)",
               "spa demo"};
  fs::path out = "demo_out";
  std::string preset = "demo";
  bool fresh = false;
  CommonOptions common;
  app.add_option("--out", out,
                 "Output folder: a new or empty folder, or one an earlier spa demo made (with demo.json), whose "
                 "finished steps are reused; any other non-empty folder is refused (there is no --force)")
      ->capture_default_str();
  app.add_option("--preset", preset, "Training preset of both avatars: tiny | demo | cpu | paper")->capture_default_str();
  app.add_flag("--fresh", fresh,
               "Redo every step, even those whose outputs exist (removes the demo's own step folders: subjects/, "
               "avatars/, animation/, eval/ as each step comes)");
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  {
    // model/synthetic_smplx.npz: a folder of a spa demo from before demo.json.
    std::error_code ec;
    const bool fresh_dir = !fs::exists(out, ec) || (fs::is_directory(out, ec) && fs::is_empty(out, ec));
    SPA_CHECK(fresh_dir || fs::exists(out / "demo.json", ec) || fs::exists(out / "model/synthetic_smplx.npz", ec),
              "spa demo: output folder '{}' is not empty and is not a spa demo folder (no demo.json); choose a new or "
              "empty folder (spa demo reuses only its own folders and has no --force)",
              out.string());
  }
  ensure_writable_dir(out);
  write_json_file(out / "demo.json", Json{{"format", "spa-demo"}, {"preset", preset}});

  const std::string o = out.string();
  const std::string model = o + "/model/synthetic_smplx.npz";
  const std::string alice = o + "/subjects/alice", bob = o + "/subjects/bob";
  const std::string av_alice = o + "/avatars/alice", av_bob = o + "/avatars/bob";
  const std::string av_tryon = o + "/avatars/alice_wearing_bob";
  const std::string anim = o + "/animation/alice", anim_tryon = o + "/animation/alice_wearing_bob";
  const std::string r = o + "/renders";
  auto with_common = [&](std::vector<std::string> a) {
    if (common.threads > 0) a.insert(a.end(), {"--threads", std::to_string(common.threads)});
    if (common.quiet) a.push_back("--quiet");
    return a;
  };

  // bob (the try-on donor) is another seed of the clothed preset: other colours, patterns and
  // shape. (The loose preset's skirt is a shell away from the legs that the body-model samples of
  // the semantic stage cover poorly at the demo's sizes; see the README.)
  const std::vector<DemoStep> steps = {
      {"synthetic SMPL-X-format body model", model, {"make-body-model", "--out", model, "--seed", "0"}},
      {"clothed subject 'alice' (shirt, trousers)", alice + "/subject.json",
       with_common({"make-subject", "--model", model, "--out", alice, "--preset", "clothed", "--seed", "1"})},
      {"clothed subject 'bob'", bob + "/subject.json",
       with_common({"make-subject", "--model", model, "--out", bob, "--preset", "clothed", "--seed", "2"})},
      {"render alice's first training scan", r + "/subject.png",
       {"render", "--mesh", alice + "/train/Take1/meshes_ply/mesh-f00001.ply", "--out", r + "/subject.png",
        "--turntable", "4", "--size", "320x480"}},
      {"train avatar 'alice'", av_alice + "/avatar.json",
       with_common({"train", "--model", model, "--subject", alice, "--out", av_alice, "--preset", preset})},
      {"train avatar 'bob'", av_bob + "/avatar.json",
       with_common({"train", "--model", model, "--subject", bob, "--out", av_bob, "--preset", preset})},
      {"animate alice on her test take (unseen poses)", anim + "/DONE",
       with_common({"animate", "--avatar", av_alice, "--motion", alice + "/test/Take1", "--out", anim, "--render",
                    "--points", "--export", "glb"})},
      {"render alice's posed points by semantic part", r + "/avatar_labels.png",
       {"render", "--points", anim + "/00001.points.ply", "--out", r + "/avatar_labels.png", "--color", "labels",
        "--turntable", "4", "--size", "320x480"}},
      {"render alice's mesh beside her test scan", r + "/compare.png",
       {"render", "--mesh", anim + "/00001.ply", "--compare", alice + "/test/Take1/meshes_ply/mesh-f00001.ply",
        "--out", r + "/compare.png", "--size", "400x600"}},
      {"compose: alice wearing bob's upper body and legs (points + appearance)", av_tryon + "/composition.json",
       {"compose", "--base", av_alice, "--donor", av_bob, "--parts", "body,left_arm,right_arm,left_leg,right_leg",
        "--mode", "points", "--out", av_tryon}},
      {"animate the composed avatar", anim_tryon + "/DONE",
       with_common({"animate", "--avatar", av_tryon, "--motion", alice + "/test/Take1", "--out", anim_tryon,
                    "--frames", "0:6", "--render", "--export", "glb"})},
      {"evaluate alice on the test split", o + "/eval/alice/metrics.md",
       with_common({"eval", "--avatar", av_alice, "--subject", alice, "--split", "test", "--out", o + "/eval/alice"})},
  };

  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < steps.size(); ++i) {
    const auto& s = steps[i];
    std::error_code ec;
    if (!fresh && fs::exists(s.output, ec)) {
      log::info("[demo {}/{}] {}: reusing {}", i + 1, steps.size(), s.title, s.output.string());
      continue;
    }
    std::vector<std::string> step_args = s.args;
    // The verbs write only into new or empty folders. A step folder here is the demo's own: one a
    // step left half-way (training resumes from its checkpoint), or with --fresh a finished one.
    for (const std::string& dir : {alice, bob, av_alice, av_bob, av_tryon, anim, anim_tryon, o + "/eval/alice"}) {
      if (s.output.string().rfind(dir + "/", 0) != 0 || !fs::exists(dir, ec)) continue;
      if (!fresh && step_args[0] == "train" && fs::exists(fs::path(dir) / "checkpoint.pt", ec))
        step_args.push_back("--resume");
      else
        fs::remove_all(dir, ec);
    }
    log::info("[demo {}/{}] {}: spa {}", i + 1, steps.size(), s.title, join(step_args));
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = run_cli(step_args);
    SPA_CHECK(rc == 0, "demo step {} ('{}') failed with exit code {}; command: spa {}", i + 1, s.title, rc,
              join(step_args));
    log::info("[demo {}/{}] done in {}", i + 1, steps.size(), format_duration(seconds_since(t0)));
  }

  // One page, relative links, so the folder can be moved or attached as is.
  const int viewers = write_demo_report(out, "spa demo --out " + o + " --preset " + preset, default_web_dir());
  log::info("demo finished in {}; report: {} and {} ({} embedded viewers: spa view {})",
            format_duration(seconds_since(start)), fs::absolute(out / "report.md").string(),
            fs::absolute(out / "report.html").string(), viewers, (out / "report.html").string());
  std::printf("%s\n", fs::absolute(out / "report.md").string().c_str());
  return 0;
}

}  // namespace spa::cli
