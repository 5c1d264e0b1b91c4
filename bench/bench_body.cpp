// `spa bench body`: SMPL-X forward passes per second (batch 1 and 64, with and without pose
// correctives) against the numpy reference (tests/body/smplx_reference.py) timed in the same run.
#include <torch/torch.h>

#include <unistd.h>

#include <cstdio>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/synth/synthetic_model.h"

namespace spa::bench {

namespace {
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string run_command(const std::string& cmd, int* rc) {
  FILE* p = popen(cmd.c_str(), "r");
  SPA_CHECK(p, "cannot run '{}'", cmd);
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  *rc = pclose(p);
  return out;
}
}  // namespace

int bench_body(const Args& args) {
  CLI::App app("SMPL-X forward passes per second at batch 1 and 64, with and without pose correctives, "
               "against the numpy reference (tests/body/smplx_reference.py) in the same run.",
               "spa bench body");
  std::string model_path, python = "/usr/bin/python3";
  int reps = 20;
  cli::CommonOptions common;
  app.add_option("--model", model_path, "SMPL-X model (.npz; default: the synthetic model, spa make-body-model)");
  app.add_option("--reps", reps, "timed repetitions per case (median reported)");
  app.add_option("--python", python, "python3 with numpy for the reference");
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);

  const fs::path tmp = fs::temp_directory_path() / fmt::format("spa_bench_body_{}", ::getpid());
  fs::create_directories(tmp);
  std::string model_desc = model_path;
  if (model_path.empty()) {
    model_path = (tmp / "synthetic_model.npz").string();
    io::write_npz(model_path, synth::make_synthetic_model({}));
    model_desc = "synthetic (spa make-body-model, seed 0, v1.1)";
  }
  const auto model = body::SmplxModel::load(model_path);

  // The numpy reference first, on the same file.
  const std::string script = std::string(SPA_SOURCE_DIR) + "/tests/body/smplx_reference.py";
  int rc = 0;
  const std::string out = run_command(
      fmt::format("{} {} bench {} {}", shell_quote(python), shell_quote(script), shell_quote(model_path), reps), &rc);
  fs::remove_all(tmp);
  SPA_CHECK(rc == 0, "the numpy reference failed (exit {}): {}", rc, out);
  const Json ref = Json::parse(out);

  torch::NoGradGuard no_grad;
  Table table({"batch", "correctives", "spa fwd/s", "numpy fwd/s", "spa / numpy", "spa ms/fwd"});
  for (int64_t B : {1, 64}) {
    torch::manual_seed(0);
    auto p = body::SmplxParams::zeros(B, model.num_betas(), model.num_expression());
    for (auto& [name, t] : p.fields()) *t = torch::randn_like(*t) * 0.3;
    for (bool corr : {true, false}) {
      body::SmplxForwardOptions opt;
      opt.pose_correctives = corr;
      const Timing t = time_it([&] { model.forward(p, opt); }, reps);
      const double ref_s = ref.at(fmt::format("{}_{}", B, corr ? 1 : 0)).get<double>();
      table.add({std::to_string(B), corr ? "yes" : "no", fmt::format("{:.1f}", 1.0 / t.median_s),
                 fmt::format("{:.1f}", 1.0 / ref_s), fmt::format("{:.2f}x", ref_s / t.median_s),
                 fmt::format("{:.2f}", 1e3 * t.median_s)});
    }
  }
  std::printf("SMPL-X forward pass: %s (V = %lld, F = %lld), median of %d reps\n%s\n", model_desc.c_str(),
              static_cast<long long>(model.num_vertices()), static_cast<long long>(model.num_faces()), reps,
              machine_line().c_str());
  table.print();
  return 0;
}

}  // namespace spa::bench
