// `spa demo`: the whole pipeline on the embedded synthetic default, through the same verbs a
// user runs, so the demo exercises exactly the user-facing code. Reuses finished steps unless --fresh.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>

#include "spa/cli/cli.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"

namespace spa::cli {
namespace {

struct DemoStep {
  std::string title;
  fs::path done_marker;  // the step is skipped when this exists (unless --fresh)
  std::vector<std::string> args;
};

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

std::string read_or(const fs::path& p, const std::string& fallback) {
  std::error_code ec;
  return fs::exists(p, ec) ? read_file_text(p) : fallback;
}

}  // namespace

int verb_demo(const Args& args) {
  CLI::App app{"Run the whole pipeline on the synthetic default: body model -> two clothed subjects -> "
               "trained avatar -> animation, composition, renders, evaluation -> report.",
               "spa demo"};
  fs::path out = "demo_out";
  std::string preset = "demo";
  bool fresh = false;
  CommonOptions common;
  app.add_option("--out", out, "Output folder")->capture_default_str();
  app.add_option("--preset", preset, "Training preset for the avatars (tiny | demo | cpu | paper)")->capture_default_str();
  app.add_flag("--fresh", fresh, "Redo every step, even those whose outputs exist");
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  ensure_writable_dir(out);

  const std::string o = out.string();
  const std::string model = o + "/model/synthetic_smplx.npz";
  const std::string alice = o + "/subjects/alice", bob = o + "/subjects/bob";
  const std::string av_alice = o + "/avatars/alice", av_bob = o + "/avatars/bob";
  const std::string av_tryon = o + "/avatars/alice_wearing_bob";
  std::vector<std::string> threads;
  if (common.threads > 0) threads = {"--threads", std::to_string(common.threads)};
  auto with_threads = [&](std::vector<std::string> a) {
    a.insert(a.end(), threads.begin(), threads.end());
    if (common.quiet) a.push_back("--quiet");
    return a;
  };

  const std::vector<DemoStep> steps = {
      {"synthetic body model", model, {"make-body-model", "--out", model, "--seed", "0"}},
      {"clothed subject 'alice'", alice + "/gender.txt",
       {"make-subject", "--model", model, "--out", alice, "--preset", "clothed", "--seed", "1"}},
      {"clothed subject 'bob' (the try-on donor)", bob + "/gender.txt",
       {"make-subject", "--model", model, "--out", bob, "--preset", "clothed", "--seed", "2", "--train-takes", "1"}},
      {"train avatar 'alice'", av_alice + "/avatar.json",
       with_threads({"train", "--model", model, "--subject", alice, "--out", av_alice, "--preset", preset})},
      {"train avatar 'bob'", av_bob + "/avatar.json",
       with_threads({"train", "--model", model, "--subject", bob, "--out", av_bob, "--preset", preset})},
      {"animate 'alice' on her test take", o + "/animation/alice/DONE",
       with_threads({"animate", "--avatar", av_alice, "--motion", alice + "/test", "--out", o + "/animation/alice",
                     "--render"})},
      {"compose: alice wearing bob's upper body (points + texture)", av_tryon + "/avatar.json",
       {"compose", "--base", av_alice, "--donor", av_bob, "--parts", "body,left_arm,right_arm", "--mode", "points",
        "--out", av_tryon}},
      {"animate the composed avatar", o + "/animation/alice_wearing_bob/DONE",
       with_threads({"animate", "--avatar", av_tryon, "--motion", alice + "/test", "--out",
                     o + "/animation/alice_wearing_bob", "--frames", "0:4", "--render"})},
      {"render the subject and the avatars", o + "/renders/DONE",
       {"render", "--demo-sheet", o, "--out", o + "/renders"}},
      {"evaluate 'alice' on the test split", o + "/eval/alice/metrics.md",
       with_threads({"eval", "--avatar", av_alice, "--subject", alice, "--split", "test", "--out", o + "/eval/alice"})},
  };

  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < steps.size(); ++i) {
    const auto& s = steps[i];
    std::error_code ec;
    if (!fresh && fs::exists(s.done_marker, ec)) {
      log::info("[demo {}/{}] {}: reusing {}", i + 1, steps.size(), s.title, s.done_marker.string());
      continue;
    }
    log::info("[demo {}/{}] {}: spa {}", i + 1, steps.size(), s.title, join(s.args));
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = run_cli(s.args);
    SPA_CHECK(rc == 0, "demo step {} ('{}') failed with exit code {}; command: spa {}", i + 1, s.title, rc,
              join(s.args));
    log::info("[demo {}/{}] {} done in {}", i + 1, steps.size(), s.title,
              format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  }

  // One-page report: pictures and the metric table, with relative links so the folder can move.
  std::string report = "# spa demo report\n\n";
  report += "Synthetic body model -> clothed subjects -> trained avatars (preset `" + preset +
            "`) -> animation, virtual try-on, evaluation. Produced by `spa demo --out " + o + "`.\n\n";
  report += "## Subject and avatar\n\n![subject](renders/subject.png)\n\n![avatar parts](renders/avatar_labels.png)\n\n";
  report += "## Animation of a test take\n\n![animation](animation/alice/contact_sheet.png)\n\n";
  report += "## Virtual try-on (alice wearing bob's upper body)\n\n![try-on](animation/alice_wearing_bob/contact_sheet.png)\n\n";
  report += "## Training\n\n![loss](avatars/alice/loss.png)\n\n";
  report += "## Evaluation (test split)\n\n" + read_or(out / "eval/alice/metrics.md", "(no metrics)\n") + "\n";
  write_text_atomic(out / "report.md", report);
  log::info("demo finished in {}; report: {}",
            format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()),
            fs::absolute(out / "report.md").string());
  std::printf("%s\n", fs::absolute(out / "report.md").string().c_str());
  return 0;
}

}  // namespace spa::cli
