// `spa bench dist`: data-parallel training (issue #17). Geometry steps per second of `spa train`
// on 1 and 2 (--ranks) single-thread ranks of this machine, launched by `spa launch`, at the cpu
// and paper presets; the all-reduce time and bytes per step from the trainer's own count; speed-up
// and scaling efficiency against 1 rank in the same run; and a projection of the paper preset's
// geometry stage on 8 and 32 machines from those measured figures.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <sstream>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/io/npz.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "spa/train/loss_log.h"
#include "spa/train/train_options.h"

namespace spa::bench {
namespace {

struct DistRun {
  double step_s = 0;         // seconds per geometry step (after the warm-up steps)
  double allreduce_ms = 0;   // per step (one all-reduce per step), transfer + wait
  double mb = 0;             // per step, per rank
};

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// One `spa-cli launch --nproc ranks -- train ...` run; geometry step time from its train_log.csv,
// all-reduce cost from rank 0's "geometry: N all-reduces" line.
DistRun run_ranks(const fs::path& exe, int ranks, const fs::path& model, const fs::path& subject, const fs::path& out,
                  const std::string& preset, const fs::path& config, int warmup) {
  // An earlier run's avatar is the benchmark's own (spa train's files in it); nothing else is removed.
  const std::vector<std::string> own = {"avatar.json", "train_config.json", "checkpoint.pt"};
  if (require_new_or_empty_output_dir(out, true, "spa bench dist", own)) remove_output_dir(out, "spa bench dist", own);
  const fs::path log_path = out.string() + ".log";
  std::string cmd = shell_quote(exe.string()) + " launch --nproc " + std::to_string(ranks) + " -- train --model " +
                    shell_quote(model.string()) + " --subject " + shell_quote(subject.string()) + " --out " +
                    shell_quote(out.string()) + " --preset " + preset + " --config " + shell_quote(config.string()) +
                    " --threads 1 > " + shell_quote(log_path.string()) + " 2>&1";
  log::info("bench dist: {} preset, {} rank(s)", preset, ranks);
  const int rc = std::system(cmd.c_str());
  const std::string log_text = fs::exists(log_path) ? read_file_text(log_path) : "";
  SPA_CHECK(rc == 0, "bench dist: `{}` failed (status {}); its output ends:\n{}", cmd, rc,
            log_text.substr(log_text.size() > 2000 ? log_text.size() - 2000 : 0));
  const auto log = train::LossLog::from_csv(read_file_text(out / "train_log.csv"));
  std::vector<double> t;
  for (const auto& e : log.entries())
    if (e.stage == "geometry") t.push_back(e.seconds);
  SPA_CHECK(static_cast<int>(t.size()) > warmup + 1, "bench dist: {} geometry steps logged, need more than {}",
            t.size(), warmup + 1);
  DistRun r;
  r.step_s = (t.back() - t[warmup]) / static_cast<double>(t.size() - 1 - warmup);
  std::smatch m;
  static const std::regex line(R"(geometry: (\d+) all-reduces, ([0-9.]+) s \(([0-9.]+) ms and ([0-9.]+) MB per)");
  if (std::regex_search(log_text, m, line)) {
    r.allreduce_ms = std::stod(m[3]);
    r.mb = std::stod(m[4]);
  }
  return r;
}

}  // namespace

int bench_dist(const Args& args) {
  CLI::App app{"Data-parallel spa train: geometry steps per second on 1..N single-thread ranks (spa launch), "
               "all-reduce time and bytes per step, scaling efficiency, and a projection to more machines",
               "spa bench dist"};
  std::string presets = "cpu,paper", ranks_list = "1,2", work;
  int steps = 12, paper_steps = 3, frames = 8, paper_frames = 600;
  double network_gbps = 10;
  app.add_option("--presets", presets, "training presets to time")->capture_default_str();
  app.add_option("--ranks", ranks_list, "world sizes to time (each rank one thread)")->capture_default_str();
  app.add_option("--steps", steps, "geometry steps per run (the first 2 are warm-up)")->capture_default_str();
  app.add_option("--paper-steps", paper_steps, "geometry steps per run at the paper preset (the first is warm-up)")
      ->capture_default_str();
  app.add_option("--frames", frames, "training frames of the bench subject")->capture_default_str();
  app.add_option("--paper-frames", paper_frames, "training frames assumed for the paper-preset projection")
      ->capture_default_str();
  app.add_option("--network-gbps", network_gbps, "network bandwidth assumed between machines in the projection")
      ->capture_default_str();
  app.add_option("--work", work, "scratch folder (default: spa_bench_dist in the temp folder)");
  cli::CommonOptions common;
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);
  if (work.empty()) work = (fs::temp_directory_path() / "spa_bench_dist").string();
  fs::create_directories(work);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  SPA_CHECK(!ec, "bench dist: cannot find this program (/proc/self/exe: {})", ec.message());

  const fs::path model_path = fs::path(work) / "model.npz", subject = fs::path(work) / "subject";
  io::write_npz(model_path, synth::make_synthetic_model({}));
  const auto model = body::SmplxModel::load(model_path);
  if (require_new_or_empty_output_dir(subject, true, "spa bench dist", {"subject.json"}))
    remove_output_dir(subject, "spa bench dist", {"subject.json"});
  synth::SubjectOptions so;
  so.preset = "clothed";
  so.train_takes = 1, so.test_takes = 1, so.frames = frames, so.test_frames = 1;
  synth::make_subject(model, model_path, subject, so);

  std::vector<int> ranks;
  for (std::stringstream ss(ranks_list); ss.good();) {
    std::string r;
    std::getline(ss, r, ',');
    if (!r.empty()) ranks.push_back(std::stoi(r));
  }
  SPA_CHECK(!ranks.empty() && ranks.front() == 1, "--ranks must start with 1 (the reference), got '{}'", ranks_list);

  Table t({"preset", "ranks", "geometry step (s)", "steps/s", "speed-up over 1 rank", "efficiency",
           "all-reduce per step (ms)", "MB per step per rank"});
  std::string projection;
  for (std::stringstream ps(presets); ps.good();) {
    std::string preset;
    std::getline(ps, preset, ',');
    if (preset.empty()) continue;
    const auto o = train::TrainOptions::preset_options(preset);
    const bool paper = preset == "paper";
    const int n = paper ? paper_steps : steps, warmup = paper ? 1 : 2;
    // Geometry steps only, at their steady state (no staged start); the other stages one step each.
    const fs::path config = fs::path(work) / (preset + "_config.json");
    write_json_file(config, Json{{"stage0_steps", 1}, {"stage1_steps", 0}, {"geometry_steps", n},
                                 {"geometry_epochs", 0}, {"semantic_steps", 1}, {"ae_steps", 1},
                                 {"appearance_steps", 1}, {"appearance_epochs", 0}, {"checkpoint_every", 0}});
    DistRun one;
    for (int k : ranks) {
      if (k > o.batch || k > frames) {
        t.add({preset, std::to_string(k), "-", "-", "-", "-", "-",
               fmt::format("skipped: {} ranks > batch {}", k, o.batch)});
        continue;
      }
      const DistRun r = run_ranks(exe, k, model_path, subject, fs::path(work) / fmt::format("{}_{}", preset, k), preset,
                                  config, warmup);
      if (k == 1) one = r;
      const double speedup = one.step_s / r.step_s;
      t.add({preset, std::to_string(k), fmt::format("{:.3f}", r.step_s), fmt::format("{:.3f}", 1 / r.step_s),
             fmt::format("{:.2f}x", speedup), fmt::format("{:.0f} %", 100 * speedup / k),
             k == 1 ? "-" : fmt::format("{:.1f}", r.allreduce_ms), k == 1 ? "-" : fmt::format("{:.2f}", r.mb)});
      if (paper && k == ranks.back() && k > 1) {
        // Projection: one rank per core, 2 per machine; the global batch grows to the world size
        // when it must (a rank needs at least one frame); per-frame compute from the 1-rank step;
        // the ring all-reduce moves 2 (R-1)/R of the buffer per rank over the assumed network.
        const double frame_s = one.step_s / o.batch;
        const auto steps_at = [&](int64_t batch) { return static_cast<int64_t>(std::ceil(100.0 * paper_frames / batch)); };
        projection += fmt::format(
            "\nProjection of the paper preset's geometry stage (100 epochs of {} frames, batch {} -> {} steps on one "
            "machine), from a measured {:.2f} s per frame per core and {:.2f} MB per all-reduce, {} Gb/s between "
            "machines:\n\n| machines | ranks | global batch | steps | step (s) | geometry stage |\n|---|---|---|---|---|---|\n",
            paper_frames, o.batch, steps_at(o.batch), frame_s, r.mb, network_gbps);
        for (int machines : {1, 8, 32}) {
          const int R = 2 * machines;
          const int64_t B = std::max<int64_t>(o.batch, R);
          const int64_t S = steps_at(B);
          const double comm = machines == 1 ? r.allreduce_ms / 1e3
                                            : 2.0 * (R - 1) / R * r.mb * 8e6 / (network_gbps * 1e9);
          const double step = std::ceil(static_cast<double>(B) / R) * frame_s + comm;
          projection += fmt::format("| {} | {} | {} | {} | {:.2f} | {} |\n", machines, R, B, S, step,
                                    format_duration(S * step));
        }
      }
    }
  }
  std::printf("%s\n", machine_line().c_str());
  t.print();
  if (!projection.empty()) std::printf("%s", projection.c_str());
  return 0;
}

}  // namespace spa::bench
