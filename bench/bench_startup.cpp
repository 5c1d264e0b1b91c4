// `spa bench startup`: whole processes as a user meets them (issue #23), each run --reps times
// (fork + exec, wall time from outside, peak RSS and CPU time from wait4's rusage), medians:
// `spa --version`, `spa VERB --help`, the full program's bare start (LibTorch's own baseline),
// `spa model-info` and `spa pose` of one frame on a v1.0 (13.5k vertices) and the default v1.1
// synthetic model, `spa pose` over a 1,000-frame AMASS sequence in one process against 1,000
// single-frame calls (extrapolated from the single-frame median), and with --python the same
// model files opened by numpy.load and by smplx.SMPLX (when torch and smplx import there).
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/ranges.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/params_io.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/data/amass.h"
#include "spa/io/npz.h"

namespace spa::bench {
namespace {

struct ProcessRun {
  int rc = 0;
  double wall_s = 0, cpu_s = 0, peak_mb = 0;
  std::string err;  // stderr when rc != 0
};

// GNU time, which starts the measured program from its own small process. A child forked from
// this one (LibTorch and a model loaded) would inherit this process's resident set in its peak
// RSS (Linux keeps the high-water mark across fork and exec).
const char* kGnuTime = "/usr/bin/time";

// Runs argv[0] with argv (stdout to /dev/null, stderr kept for a failure message). Wall time is
// measured here; CPU time and peak RSS come from GNU time when it is installed, else from wait4
// (peak RSS then includes this process's own).
ProcessRun run_process(const std::vector<std::string>& in_argv, bool* via_time = nullptr) {
  char err_path[] = "/tmp/spa_bench_startup_XXXXXX";
  const int err_fd = mkstemp(err_path);
  SPA_CHECK(err_fd >= 0, "bench startup: cannot create a temporary file");
  char res_path[] = "/tmp/spa_bench_startup_rXXXXXX";
  const int res_fd = mkstemp(res_path);
  SPA_CHECK(res_fd >= 0, "bench startup: cannot create a temporary file");
  const bool gnu_time = access(kGnuTime, X_OK) == 0;
  if (via_time) *via_time = gnu_time;
  std::vector<std::string> argv = in_argv;
  if (gnu_time) argv.insert(argv.begin(), {kGnuTime, "-q", "-f", "%U %S %M", "-o", res_path});
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  std::fflush(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  SPA_CHECK(pid >= 0, "bench startup: fork failed");
  if (pid == 0) {
    const int null_fd = open("/dev/null", O_WRONLY);
    dup2(null_fd, 1);
    dup2(err_fd, 2);
    execv(cargv[0], cargv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage ru {};
  wait4(pid, &status, 0, &ru);
  ProcessRun r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_s = ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  r.peak_mb = ru.ru_maxrss / 1024.0;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (gnu_time && r.rc == 0) {
    char buf[256] = {0};
    const ssize_t n = pread(res_fd, buf, sizeof(buf) - 1, 0);
    double user = 0, sys = 0, kb = 0;
    if (n > 0 && std::sscanf(buf, "%lf %lf %lf", &user, &sys, &kb) == 3) {
      r.cpu_s = user + sys;
      r.peak_mb = kb / 1024.0;
    }
  }
  close(res_fd);
  unlink(res_path);
  if (r.rc != 0) {
    std::string text;
    char buf[4096];
    lseek(err_fd, 0, SEEK_SET);
    for (ssize_t n; (n = read(err_fd, buf, sizeof(buf))) > 0;) text.append(buf, static_cast<size_t>(n));
    r.err = text.substr(0, 400);
  }
  close(err_fd);
  unlink(err_path);
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Row {
  std::string label;
  double wall_s = 0, cpu_s = 0, peak_mb = 0;
  bool ok = false;
};

// `reps` runs of argv; medians of wall, CPU and peak RSS. A failing run ends the row.
Row measure(const std::string& label, const std::vector<std::string>& argv, int reps) {
  std::vector<double> wall, cpu, peak;
  Row row{label};
  for (int i = 0; i < reps; ++i) {
    const ProcessRun r = run_process(argv);
    if (r.rc != 0) {
      log::warn("bench startup: '{}' failed (exit {}): {}", label, r.rc, r.err);
      return row;
    }
    wall.push_back(r.wall_s);
    cpu.push_back(r.cpu_s);
    peak.push_back(r.peak_mb);
  }
  row = {label, median(wall), median(cpu), median(peak), true};
  log::info("{}: {:.3f} s, {:.0f} MB", label, row.wall_s, row.peak_mb);
  return row;
}

// A smooth 1,000-frame walk-like motion (elbows, knees, hips and the spine swinging), B = T.
body::SmplxParams sequence_params(int64_t frames, const body::SmplxModel& model) {
  auto p = body::SmplxParams::zeros(frames, model.num_betas(), model.num_expression());
  auto t = torch::arange(frames, torch::kFloat32) / 30.0;  // [T] seconds at 30 fps
  auto body_pose = p.body_pose.view({frames, 21, 3});
  const std::vector<std::pair<int, float>> joints = {{0, 0.5f}, {1, -0.5f}, {3, 0.6f}, {4, 0.6f}, {2, 0.1f},
                                                     {15, 0.4f}, {16, -0.4f}, {17, -0.8f}, {18, 0.8f}};
  for (const auto& [j, amp] : joints) body_pose.select(1, j).select(1, j >= 15 ? 1 : 0).copy_(amp * torch::sin(6.0 * t));
  p.transl.select(1, 2).copy_(t * 1.2);
  return p;
}

}  // namespace

int bench_startup(const Args& args) {
  CLI::App app{"Whole-process start-up: spa --version / --help, model-info and pose (one frame, a 1,000-frame "
               "sequence) on a v1.0 and a v1.1 model, against Python (numpy, smplx) on the same files",
               "spa bench startup"};
  std::string spa, work, python;  // work: resolved after parsing (--help is the same everywhere)
  int reps = 5, seq_reps = 3;
  int64_t frames = 1000, vertices = 13500;
  std::string model_v10, model_v11;
  app.add_option("--spa", spa, "the spa program to time (default: spa next to this program)");
  app.add_option("--work", work, "scratch folder for the models, params and outputs (default: spa_bench_startup in the temp folder)");
  app.add_option("--reps", reps, "runs per command (medians)")->capture_default_str();
  app.add_option("--seq-reps", seq_reps, "runs of the sequence commands")->capture_default_str();
  app.add_option("--frames", frames, "frames of the sequence")->capture_default_str();
  app.add_option("--vertices", vertices, "vertices of the v1.0 model made when --model-v10 is not given")
      ->capture_default_str();
  app.add_option("--model-v10", model_v10, "a v1.0 model file (default: spa make-body-model --layout v1.0)");
  app.add_option("--model-v11", model_v11, "a v1.1 model file (default: spa make-body-model, the default model)");
  app.add_option("--python", python, "a Python for the numpy.load and smplx.SMPLX rows (e.g. /usr/bin/python3)");
  cli::CommonOptions common;
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);
  if (work.empty()) work = (fs::temp_directory_path() / "spa_bench_startup").string();
  SPA_CHECK(reps >= 1 && seq_reps >= 1 && frames >= 1, "bench startup: --reps, --seq-reps and --frames must be >= 1");

  if (spa.empty()) {
    std::error_code ec;
    spa = (fs::read_symlink("/proc/self/exe", ec).parent_path() / "spa").string();
  }
  SPA_CHECK(fs::exists(spa), "bench startup: no spa program at {} (--spa)", spa);
  const fs::path dir(work);
  ensure_writable_dir(dir);
  auto make_model = [&](std::string& path, const std::string& name, const std::vector<std::string>& extra) {
    if (!path.empty()) return;
    path = (dir / name).string();
    if (fs::exists(path)) return;
    std::vector<std::string> argv = {spa, "make-body-model", "--out", path, "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const ProcessRun r = run_process(argv);
    SPA_CHECK(r.rc == 0, "bench startup: {} failed: {}", fmt::join(argv, " "), r.err);
  };
  make_model(model_v10, fmt::format("v10_{}.npz", vertices), {"--layout", "v1.0", "--vertices", std::to_string(vertices)});
  make_model(model_v11, "v11_default.npz", {});

  // One frame (an elbow bent, lifted by 1 m) and the sequence, written with this process's loaders.
  const body::SmplxModel m10 = body::SmplxModel::load(model_v10);
  const fs::path frame_json = dir / "frame.json", seq_npz = dir / fmt::format("walk_{}_stageii.npz", frames);
  {
    auto p = body::SmplxParams::zeros(1, m10.num_betas(), m10.num_expression());
    p.body_pose[0][3 * 17 + 1] = -0.8;
    p.transl[0][1] = 1.0;
    body::save_params_json(frame_json, p);
    if (!fs::exists(seq_npz)) data::write_amass_npz(seq_npz, sequence_params(frames, m10), m10);
  }

  Table t({"command", "wall (s)", "CPU (s)", "peak RSS (MB)", "note"});
  auto add = [&](const Row& r, const std::string& note) {
    if (!r.ok) {
      t.add({r.label, "failed", "", "", note});
      return;
    }
    t.add({r.label, fmt::format("{:.3f}", r.wall_s), fmt::format("{:.2f}", r.cpu_s), fmt::format("{:.0f}", r.peak_mb),
           note});
  };
  const fs::path full = fs::path(spa).parent_path() / "spa-cli";
  const Row version = measure("spa --version", {spa, "--version"}, reps);
  add(version, "");
  add(measure("spa pose --help", {spa, "pose", "--help"}, reps), "");
  Row bare;
  if (fs::exists(full)) {
    bare = measure("spa-cli --version (LibTorch's baseline)", {full.string(), "--version"}, reps);
    add(bare, "the full program, nothing loaded");
  }

  struct ModelCase {
    std::string name, path;
  };
  const std::vector<ModelCase> models = {{"v1.0 " + std::to_string(m10.num_vertices()) + " V", model_v10},
                                         {"v1.1 default", model_v11}};
  bool have_numpy = false, have_smplx = false;
  if (!python.empty()) {
    have_numpy = run_process({python, "-c", "import numpy"}).rc == 0;
    have_smplx = run_process({python, "-c", "import torch, smplx"}).rc == 0;
  }
  std::vector<std::string> notes;
  for (const auto& mc : models) {
    const double arrays_mb = [&] {
      // The arrays' size in memory as the file holds them (what numpy.load gives).
      double bytes = 0;
      for (const auto& [k, a] : io::read_npz(mc.path)) bytes += static_cast<double>(a.data.size());
      return bytes / 1048576.0;
    }();
    Row py;
    if (have_smplx) {
      py = measure("python: import torch, smplx; smplx.SMPLX(" + mc.name + ")",
                   {python, "-c", "import sys, torch, smplx; smplx.SMPLX(sys.argv[1])", mc.path}, reps);
      add(py, "");
    }
    if (have_numpy)
      add(measure("python: numpy.load every array (" + mc.name + ")",
                  {python, "-c", "import sys, numpy as np; d = np.load(sys.argv[1]); [d[k] for k in d.files]", mc.path},
                  reps),
          "");
    const Row info = measure("spa model-info (" + mc.name + ")", {spa, "model-info", mc.path}, reps);
    std::string note = fmt::format("arrays {:.0f} MB", arrays_mb);
    if (bare.ok && info.ok) note += fmt::format("; {:.0f} MB over LibTorch's baseline", info.peak_mb - bare.peak_mb);
    if (py.ok && info.ok) note += fmt::format("; {:.2f}x the Python + smplx time", info.wall_s / py.wall_s);
    add(info, note);
    const Row pose = measure("spa pose, 1 frame (" + mc.name + ")",
                             {spa, "pose", "--model", mc.path, "--params", frame_json.string(), "--out",
                              (dir / "frame.ply").string(), "--quiet"},
                             reps);
    add(pose, "");
    const Row seq = measure(fmt::format("spa pose, {} frames in one process ({})", frames, mc.name),
                            {spa, "pose", "--model", mc.path, "--params", seq_npz.string(), "--out",
                             (dir / "sequence").string(), "--quiet"},
                            seq_reps);
    add(seq, pose.ok && seq.ok ? fmt::format("{:.0f}x faster than {} single-frame calls ({:.0f} s)",
                                             frames * pose.wall_s / seq.wall_s, frames, frames * pose.wall_s)
                               : "");
  }
  if (!python.empty() && !have_smplx)
    notes.push_back(fmt::format("Python + smplx rows skipped: `{} -c 'import torch, smplx'` failed", python));
  if (python.empty()) notes.push_back("Python rows skipped: no --python given");

  std::printf("%s\n", machine_line().c_str());
  bool via_time = false;
  run_process({"/bin/true"}, &via_time);
  std::printf("%d runs per command (sequence: %d), medians; wall time from outside the process, peak RSS and CPU "
              "time %s\n",
              reps, seq_reps, via_time ? "from GNU time (/usr/bin/time)" : "from wait4 (includes this process's resident set: install GNU time)");
  for (const auto& n : notes) std::printf("%s\n", n.c_str());
  t.print();
  return 0;
}

}  // namespace spa::bench
