// spa make-body-model --out FILE.npz [--seed N] [--layout v1.1|v1.0] [--vertices N]
// Writes the synthetic SMPL-X-format body model (spa/synth/synthetic_model.h, docs/METHOD.md section 12).
#include <chrono>
#include <cstdio>

#include "spa/synth/synthetic_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/io/npz.h"

namespace spa::cli {

int verb_make_body_model(const Args& args) {
  CLI::App app{"Write a synthetic body model in the SMPL-X .npz format (a smooth closed human surface with "
               "separate fingers, jaw and eyeballs; weights, regressor, shape/expression directions, pose "
               "correctives, hand PCA, landmarks)",
               "spa make-body-model"};
  std::string out;
  synth::SyntheticModelOptions options;
  bool stored = false;
  app.add_option("--out", out, "output .npz file")->required();
  app.add_option("--seed", options.seed, "seed of the random shape/expression fields and hand PCA")
      ->capture_default_str();
  app.add_option("--layout", options.layout, "v1.1 (300 shape + 100 expression) or v1.0 (10 + 10)")
      ->check(CLI::IsMember({"v1.1", "v1.0"}))
      ->capture_default_str();
  app.add_option("--vertices", options.target_vertices, "approximate number of vertices")
      ->check(CLI::Range(int64_t(1500), int64_t(200000)))
      ->capture_default_str();
  app.add_flag("--stored", stored, "write members uncompressed (numpy.savez) instead of DEFLATE");
  CommonOptions common;
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  ensure_writable_dir(fs::absolute(fs::path(out)).parent_path());
  auto t0 = std::chrono::steady_clock::now();
  synth::SyntheticBody b = synth::build_synthetic_body(options);
  io::write_npz(out, synth::to_npz(b), !stored);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!log::quiet())
    std::printf("%s: synthetic SMPL-X model %s, V=%lld F=%lld, %d shape + %d expression components, seed %llu (%.1f s)\n",
                out.c_str(), options.layout.c_str(), (long long)b.v_template.rows(), (long long)b.faces.rows(),
                b.num_betas, b.num_expression, (unsigned long long)options.seed, secs);
  return 0;
}

}  // namespace spa::cli
