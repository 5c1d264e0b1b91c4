// `spa bench animate`: frames per second of spa animate's per-frame work (pose, mesh, colour) at
// the default settings, with our mesher and with Open3D's screened Poisson (depth 9) on the same
// avatar and frames; the ratio is the speed-up of the whole animation step.
#include <cstdio>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/pipeline/animate.h"

namespace spa::bench {

int bench_animate(const Args& args) {
  CLI::App app{"Frames per second of animation (pose + mesh + colour), ours vs Open3D Poisson.", "spa bench animate"};
  fs::path avatar_dir = "demo_out/avatars/alice", motion = "demo_out/subjects/alice/test";
  int frames = 4;
  cli::CommonOptions common;
  app.add_option("--avatar", avatar_dir, "Avatar folder (default: the demo's)")->capture_default_str();
  app.add_option("--motion", motion, "Motion source (default: the demo subject's test split)")->capture_default_str();
  app.add_option("--frames", frames, "Frames to time")->capture_default_str();
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);
  SPA_CHECK(fs::exists(avatar_dir), "bench animate: avatar '{}' not found; run `spa demo` first or pass --avatar",
            avatar_dir.string());
  const auto avatar = pipeline::load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model();
  pipeline::FrameRange range;
  range.last = frames;
  const auto motion_frames = pipeline::load_motion(motion, model, range);

  Table t({"mesher", "frames/s", "pose (s/frame)", "mesh (s/frame)", "colour (s/frame)", "speed-up vs open3d d9"});
  std::vector<std::pair<std::string, double>> fps;
  std::vector<std::map<std::string, double>> stages;
  for (const std::string mesher : {"spectral", "open3d"}) {
    pipeline::AnimateOptions opts;
    opts.mesher.name = mesher;
    std::map<std::string, double> st;
    pipeline::animate_frame(avatar, model, motion_frames[0].params, opts);  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& f : motion_frames) pipeline::animate_frame(avatar, model, f.params, opts, &st);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fps.push_back({mesher, motion_frames.size() / s});
    stages.push_back(st);
  }
  for (size_t i = 0; i < fps.size(); ++i) {
    const double n = static_cast<double>(motion_frames.size());
    t.add({fps[i].first, fmt::format("{:.2f}", fps[i].second), fmt::format("{:.3f}", stages[i]["pose"] / n),
           fmt::format("{:.3f}", stages[i]["mesh"] / n), fmt::format("{:.3f}", stages[i]["colour"] / n),
           fmt::format("{:.1f}x", fps[i].second / fps.back().second)});
  }
  std::printf("avatar: %s (%lld points), %zu frames; %s\n\n", avatar_dir.c_str(),
              static_cast<long long>(avatar.num_points()), motion_frames.size(), machine_line().c_str());
  t.print();
  return 0;
}

}  // namespace spa::bench
