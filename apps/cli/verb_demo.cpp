// `spa demo`: the main job on the embedded synthetic default, through the same verbs a user runs,
// so that it exercises exactly the user-facing code. Reuses finished steps unless --fresh.
// What it covers grows with the pipeline: today the synthetic body model, posed meshes and their
// renders; training, animation, try-on and evaluation join as those verbs are built (#3, #5, #6, #8).
#include <array>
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

// SMPL-X params in the X-Humans keys (body_pose: joints 1..21, 3 axis-angle values each).
Json pose_params(const std::vector<std::pair<int, std::array<double, 3>>>& joints) {
  std::vector<double> body(63, 0.0);
  for (const auto& [j, r] : joints)
    for (int k = 0; k < 3; ++k) body[3 * (j - 1) + k] = r[k];
  return Json{{"global_orient", {0.0, 0.0, 0.0}}, {"body_pose", body}, {"transl", {0.0, 0.0, 0.0}}};
}

}  // namespace

int verb_demo(const Args& args) {
  CLI::App app{"The main job on the synthetic default: body model -> posed meshes -> renders -> report.", "spa demo"};
  fs::path out = "demo_out";
  bool fresh = false;
  CommonOptions common;
  app.add_option("--out", out, "Output folder")->capture_default_str();
  app.add_flag("--fresh", fresh, "Redo every step, even those whose outputs exist");
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  ensure_writable_dir(out);

  const std::string o = out.string(), model = o + "/model/synthetic_smplx.npz";
  // Joint ids (docs/SMPLX.md): 1/2 hips, 4/5 knees, 16/17 shoulders, 18/19 elbows, 22 jaw.
  const std::vector<std::pair<std::string, Json>> poses = {
      {"a_pose", pose_params({{16, {0, 0, -1.1}}, {17, {0, 0, 1.1}}})},
      {"walk", pose_params({{1, {-0.5, 0, 0}}, {2, {0.3, 0, 0}}, {4, {0.6, 0, 0}}, {5, {0.2, 0, 0}},
                            {16, {0, 0, -1.2}}, {17, {0, 0, 1.2}}, {18, {0, -0.8, 0}}, {19, {0, 0.8, 0}}})},
      {"squat", pose_params({{1, {-1.3, 0, 0.15}}, {2, {-1.3, 0, -0.15}}, {4, {1.5, 0, 0}}, {5, {1.5, 0, 0}},
                             {16, {0, -0.9, -0.2}}, {17, {0, 0.9, 0.2}}})},
  };
  std::vector<DemoStep> steps = {{"synthetic SMPL-X-format body model", model,
                                  {"make-body-model", "--out", model, "--seed", "0"}}};
  for (const auto& [name, params] : poses) {
    const std::string p = o + "/poses/" + name + ".json", mesh = o + "/meshes/" + name + ".ply";
    if (fresh || !fs::exists(p)) write_json_file(p, params);
    steps.push_back({"pose '" + name + "'", mesh, {"pose", "--model", model, "--params", p, "--out", mesh}});
    steps.push_back({"render '" + name + "'", o + "/renders/" + name + ".png",
                     {"render", "--mesh", mesh, "--out", o + "/renders/" + name + ".png", "--turntable", "4",
                      "--size", "320x480"}});
  }

  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < steps.size(); ++i) {
    const auto& s = steps[i];
    if (!fresh && fs::exists(s.output)) {
      log::info("[demo {}/{}] {}: reusing {}", i + 1, steps.size(), s.title, s.output.string());
      continue;
    }
    log::info("[demo {}/{}] {}: spa {}", i + 1, steps.size(), s.title, join(s.args));
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = run_cli(s.args);
    SPA_CHECK(rc == 0, "demo step {} ('{}') failed with exit code {}; command: spa {}", i + 1, s.title, rc, join(s.args));
    log::info("[demo {}/{}] done in {}", i + 1, steps.size(),
              format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  }

  std::string report = "# spa demo report\n\nProduced by `spa demo --out " + o +
                       "`: the synthetic SMPL-X-format body model (`model/synthetic_smplx.npz`), posed by `spa pose` "
                       "and rendered by `spa render` (turntables, 4 views).\n\n";
  for (const auto& [name, params] : poses)
    report += "## " + name + "\n\n![" + name + "](renders/" + name + ".png)\n\nMesh: `meshes/" + name + ".ply`\n\n";
  report += "Training, animation, virtual try-on and evaluation join this report as `spa train`, `spa animate`, "
            "`spa compose` and `spa eval` are built (issues #5, #6, #8).\n";
  write_text_atomic(out / "report.md", report);
  log::info("demo finished in {}",
            format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  std::printf("%s\n", fs::absolute(out / "report.md").string().c_str());
  return 0;
}

}  // namespace spa::cli
