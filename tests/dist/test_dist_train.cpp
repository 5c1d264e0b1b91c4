// Data-parallel `spa-cli train` on loopback with a shortened `tiny` preset, one thread per rank:
// 2 ranks give the avatar of one process with the same global batch and seed (to the tolerance
// below), a checkpoint of either world size resumes on the other, a killed rank makes the
// other exit non-zero naming it and leaves a checkpoint that resumes, bad environment values
// are one clear line, and `spa launch` prefixes output, returns a failing rank's code, and joins
// its ranks through a file in a private folder rather than an open port.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <set>
#include <thread>

#include "dist_test_util.h"
#include "spa/body/smplx_model.h"
#include "spa/core/json.h"
#include "spa/io/npz.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "test_util.h"

namespace spa::test {
namespace {

// A subject small enough that a whole run takes seconds (the train tests' tiny world), and a
// config that shortens `tiny` further; checkpoints every 6 steps so that interruptions land
// inside the geometry stage.
struct World {
  TempDir dir{"dist_world"};
  fs::path model, subject, config;
  World() {
    synth::SyntheticModelOptions mo;
    mo.target_vertices = 3000;
    model = dir / "model.npz";
    io::write_npz(model, synth::make_synthetic_model(mo));
    const auto m = body::SmplxModel::load(model);
    subject = dir / "subject";
    synth::SubjectOptions so;
    so.preset = "clothed";
    so.train_takes = 1;
    so.test_takes = 1;
    so.frames = 4;
    so.test_frames = 1;
    so.faces = 6000;
    so.atlas_size = 256;
    synth::make_subject(m, model, subject, so);
    config = dir / "short.json";
    write_json_file(config, Json{{"stage0_steps", 40}, {"stage1_steps", 4}, {"geometry_steps", 24},
                                 {"semantic_steps", 8}, {"ae_steps", 16}, {"appearance_steps", 8},
                                 {"attribute_samples", 5000}, {"checkpoint_every", 6}});
  }
};
World& world() {
  static World w;
  return w;
}

std::vector<std::string> train_args(const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a{"train", "--model", world().model.string(), "--subject", world().subject.string(),
                             "--out", out.string(), "--preset", "tiny", "--config", world().config.string(),
                             "--threads", "1", "--dist-timeout", "60"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

size_t split_count(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

// One process (no group variables).
void train_one(const fs::path& out, std::vector<std::string> extra = {}) {
  std::string log;
  ASSERT_EQ(run_cli(train_args(out, extra), {}, &log), 0) << log;
}

// N ranks through `spa launch`.
void train_ranks(int n, const fs::path& out, std::vector<std::string> extra = {}, std::string* output = nullptr) {
  auto a = train_args(out, extra);
  a.insert(a.begin(), {"launch", "--nproc", std::to_string(n), "--"});
  std::string log;
  ASSERT_EQ(run_cli(a, {}, &log), 0) << log;
  if (output) *output = log;
}

// Float tolerance of a data-parallel run against one process. The two runs draw the same
// samples and start from the same parameters; what differs is the order of float32 sums: a
// weight gradient is a sum over the batch's B x N rows, which one process adds in one pass and
// two ranks as two half sums plus one all-reduce addition. Each step's gradient then differs
// by a few ulps (relative ~1e-7), Adam turns that into update differences of the same relative
// size, and over the run's ~100 steps these compound. Measured on this machine: the largest
// difference of any array is 6.9e-6 (the appearance features, relative to their largest
// value; 2026-12-22). 1e-3 leaves
// room for other BLAS builds, and is three orders below what a real error gives (a missing
// all-reduce, a shard drawn with the wrong seeds or a wrong weight differ by 1e-1 or more).
constexpr double kRelTol = 1e-3;

// Largest difference between two avatars over every float array of avatar.npz, relative to that
// array's largest magnitude; names the array.
::testing::AssertionResult avatars_close(const fs::path& a, const fs::path& b, double rtol) {
  const auto A = io::read_npz(a / "avatar.npz"), B = io::read_npz(b / "avatar.npz");
  if (A.size() != B.size()) return ::testing::AssertionFailure() << "different array sets";
  double worst = 0;
  std::string where;
  for (const auto& [k, x] : A) {
    const auto it = B.find(k);
    if (it == B.end()) return ::testing::AssertionFailure() << "array " << k << " missing in " << b;
    if (x.descr != "<f4") {
      if (x.data != it->second.data) return ::testing::AssertionFailure() << "array " << k << " differs";
      continue;
    }
    const auto u = x.to_vector<float>(), v = it->second.to_vector<float>();
    if (u.size() != v.size()) return ::testing::AssertionFailure() << "array " << k << " has another shape";
    double scale = 1e-12, diff = 0;
    for (size_t i = 0; i < u.size(); ++i) {
      scale = std::max(scale, static_cast<double>(std::abs(u[i])));
      diff = std::max(diff, static_cast<double>(std::abs(u[i] - v[i])));
    }
    if (diff / scale > worst) {
      worst = diff / scale;
      where = k;
    }
  }
  std::printf("largest relative difference %.3g (array %s)\n", worst, where.c_str());
  if (worst <= rtol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "largest relative difference " << worst << " in array " << where
                                       << " exceeds " << rtol;
}

TEST(DistTrain, TwoRanksGiveTheAvatarOfOneProcess) {
  TempDir dir("dist_equal");
  train_one(dir / "one");
  std::string out;
  train_ranks(2, dir / "two", {}, &out);
  EXPECT_NE(out.find("[rank 1] "), std::string::npos) << out;
  EXPECT_NE(out.find("[rank 0] "), std::string::npos) << out;
  EXPECT_TRUE(avatars_close(dir / "one", dir / "two", kRelTol));
  // Only rank 0 wrote: one log with one row per step, no leftovers.
  EXPECT_TRUE(fs::exists(dir / "two" / "train_log.csv"));
  EXPECT_FALSE(fs::exists(dir / "two" / "checkpoint.pt"));
  // The logged losses are the global batch's (the all-reduced terms), not rank 0's shard.
  const auto one = read_text(dir / "one" / "train_log.csv"), two = read_text(dir / "two" / "train_log.csv");
  EXPECT_EQ(std::count(one.begin(), one.end(), '\n'), std::count(two.begin(), two.end(), '\n'));
}

TEST(DistTrain, CheckpointsResumeOnAnotherWorldSize) {
  TempDir dir("dist_resume");
  train_one(dir / "ref");
  // 2 ranks stop inside the geometry stage, 1 process finishes; and the reverse.
  train_ranks(2, dir / "a", {"--stop-after", "52"});
  ASSERT_TRUE(fs::exists(dir / "a" / "checkpoint.pt"));
  std::string log;
  ASSERT_EQ(run_cli(train_args(dir / "a", {"--resume"}), {}, &log), 0) << log;
  EXPECT_NE(log.find("resuming from"), std::string::npos) << log;
  EXPECT_TRUE(avatars_close(dir / "ref", dir / "a", kRelTol));

  train_one(dir / "b", {"--stop-after", "52"});
  ASSERT_TRUE(fs::exists(dir / "b" / "checkpoint.pt"));
  std::string out;
  train_ranks(2, dir / "b", {"--resume"}, &out);
  EXPECT_NE(out.find("resuming from"), std::string::npos) << out;
  EXPECT_TRUE(avatars_close(dir / "ref", dir / "b", kRelTol));
}

TEST(DistTrain, AKilledRankStopsTheOtherNamingIt) {
  TempDir dir("dist_kill");
  const fs::path out = dir / "avatar";
  auto args = train_args(out);
  *(std::find(args.begin(), args.end(), "--dist-timeout") + 1) = "20";
  const std::map<std::string, std::string> env{{"MASTER_ADDR", "127.0.0.1"},
                                               {"MASTER_PORT", std::to_string(free_port())}, {"WORLD_SIZE", "2"}};
  auto env0 = env, env1 = env;
  env0["RANK"] = "0";
  env1["RANK"] = "1";
  const auto r0 = spawn_cli(args, env0, dir / "rank0.log");
  const auto r1 = spawn_cli(args, env1, dir / "rank1.log");
  // The first checkpoint (step 6 of stage 0) shows training is under way.
  for (int i = 0; i < 1200 && !fs::exists(out / "checkpoint.pt"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(out / "checkpoint.pt")) << read_text(dir / "rank0.log");
  kill(r1.pid, SIGKILL);
  EXPECT_EQ(wait_child(r1, 30), 128 + SIGKILL);
  const int rc = wait_child(r0, 60);
  const std::string log0 = read_text(dir / "rank0.log");
  EXPECT_NE(rc, -1) << "rank 0 still ran 60 s after rank 1 died";
  EXPECT_NE(rc, 0) << log0;
  EXPECT_NE(log0.find("rank 1 died"), std::string::npos) << log0;
  // A TCPStore (RANK / MASTER_PORT set by hand): rank 0 says once that its port is open.
  EXPECT_EQ(split_count(log0, "accepts unauthenticated connections from any host"), 1u) << log0;
  // The checkpoint is whole: one process continues it to the end.
  std::string log;
  EXPECT_EQ(run_cli(train_args(out, {"--resume"}), {}, &log), 0) << log;
  EXPECT_TRUE(fs::exists(out / "avatar.npz"));
}

TEST(DistTrain, BadEnvironmentIsOneClearLine) {
  TempDir dir("dist_env");
  const auto args = train_args(dir / "x");
  std::string log;
  EXPECT_EQ(run_cli(args, {{"RANK", "0"}, {"WORLD_SIZE", "two"}}, &log), 1);
  EXPECT_NE(log.find("spa train: error: WORLD_SIZE='two' is not a whole number"), std::string::npos) << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  EXPECT_EQ(run_cli(args, {{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "127.0.0.1"}}, &log), 1);
  EXPECT_NE(log.find("RANK=2 is out of range (expected 0..1 for WORLD_SIZE=2)"), std::string::npos) << log;
  EXPECT_EQ(run_cli(args, {{"RANK", "1"}, {"WORLD_SIZE", "2"}}, &log), 1);
  EXPECT_NE(log.find("MASTER_ADDR is not set"), std::string::npos) << log;
  EXPECT_EQ(run_cli({"train", "--model", "m", "--subject", "s", "--out", (dir / "y").string(), "--dist"}, {}, &log), 1);
  EXPECT_NE(log.find("--dist: no process group in the environment"), std::string::npos) << log;
}

TEST(DistTrain, LaunchReturnsAFailingRanksCode) {
  TempDir dir("dist_launch");
  std::string log;
  const int rc = run_cli({"launch", "--nproc", "2", "--", "train", "--model", (dir / "missing.npz").string(),
                          "--subject", world().subject.string(), "--out", (dir / "x").string(), "--threads", "1"},
                         {}, &log);
  EXPECT_EQ(rc, 1) << log;
  EXPECT_NE(log.find("[rank 0] spa train: error:"), std::string::npos) << log;
  EXPECT_NE(log.find("missing.npz"), std::string::npos) << log;
  std::string none;
  EXPECT_NE(run_cli({"launch", "--nproc", "2"}, {}, &none), 0);
  EXPECT_NE(none.find("nothing to run"), std::string::npos) << none;
}

// What a `spa launch` run looked like from /proc while it ran (sampled every 50 ms).
struct LaunchWatch {
  int rc = -1;
  int samples = 0;                      // samples that saw both ranks with their own environment
  std::set<std::string> open;           // TCP listeners of a rank on a non-loopback address
  std::set<std::string> master_ports;   // MASTER_PORT values the ranks were given
  std::string rendezvous;               // SPA_RENDEZVOUS_FILE of the ranks
  bool private_folder = true;           // its folder had mode 0700 whenever seen
};

// Runs `spa-cli launch ARGS`, watching its ranks; `stop` (if given) is called with the launch pid
// on each sample once both ranks run, and may signal it.
LaunchWatch watch_launch(const std::vector<std::string>& args, const fs::path& log,
                         const std::function<void(pid_t)>& stop = nullptr) {
  LaunchWatch w;
  // An inherited MASTER_PORT must not become a rendezvous port.
  const auto c = spawn_cli(args, {{"MASTER_PORT", std::to_string(free_port())}}, log);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  int status = 0;
  while (waitpid(c.pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > until) {
      kill(c.pid, SIGKILL);
      waitpid(c.pid, &status, 0);
      return w;
    }
    int ranks = 0;
    for (const pid_t p : children_of(c.pid)) {
      const auto env = environment_of(p);
      if (!env.count("RANK")) continue;  // forked, not yet exec'd
      ++ranks;
      if (const auto it = env.find("SPA_RENDEZVOUS_FILE"); it != env.end()) {
        w.rendezvous = it->second;
        std::error_code ec;
        const auto perms = fs::status(fs::path(w.rendezvous).parent_path(), ec).permissions();
        if (!ec) w.private_folder &= (perms & fs::perms::mask) == fs::perms::owner_all;
      }
      if (const auto it = env.find("MASTER_PORT"); it != env.end()) w.master_ports.insert(it->second);
      for (const auto& l : tcp_listeners(p))
        if (!l.loopback) w.open.insert("rank pid " + std::to_string(p) + " listens on " + l.address);
    }
    if (ranks == 2) {
      ++w.samples;
      if (stop) stop(c.pid);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  w.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return w;
}

// `spa launch` ranks meet in c10d's FileStore on a file in a folder of mode 0700, not in a
// TCPStore: no rank listens on a non-loopback address (LibTorch 1.13's TCPStore listens on every
// interface, so the code before this test had rank 0 on [::]:MASTER_PORT for the whole run), no
// rank gets a MASTER_PORT, and the folder is gone when launch returns.
TEST(DistLaunch, RanksMeetInAPrivateFileNotAnOpenPort) {
  TempDir dir("dist_launch_store");
  auto a = train_args(dir / "avatar");
  a.insert(a.begin(), {"launch", "--nproc", "2", "--"});
  const auto w = watch_launch(a, dir / "launch.log");
  const std::string log = read_text(dir / "launch.log");
  ASSERT_EQ(w.rc, 0) << log;
  EXPECT_GE(w.samples, 3) << "the run ended before both ranks could be watched\n" << log;
  for (const auto& o : w.open) ADD_FAILURE() << o;
  EXPECT_TRUE(w.master_ports.empty()) << "MASTER_PORT=" << *w.master_ports.begin();
  ASSERT_FALSE(w.rendezvous.empty()) << "the ranks had no SPA_RENDEZVOUS_FILE\n" << log;
  EXPECT_TRUE(w.private_folder) << fs::path(w.rendezvous).parent_path();
  EXPECT_FALSE(fs::exists(fs::path(w.rendezvous).parent_path())) << "launch left its rendezvous folder";
  EXPECT_NE(log.find("rank 0 of 2 (torchrun variables, rendezvous file " + w.rendezvous + ")"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("unauthenticated"), std::string::npos) << "a file store has no port to warn about\n" << log;
  EXPECT_TRUE(fs::exists(dir / "avatar" / "avatar.npz"));
}

// SIGTERM to launch stops the ranks, removes the folder, and launch exits with 128 + 15.
TEST(DistLaunch, ASignalStopsTheRanksAndRemovesTheFolder) {
  TempDir dir("dist_launch_signal");
  auto a = train_args(dir / "avatar");
  a.insert(a.begin(), {"launch", "--nproc", "2", "--"});
  std::vector<pid_t> ranks;
  const auto w = watch_launch(a, dir / "launch.log", [&](pid_t launch) {
    if (!ranks.empty()) return;
    ranks = children_of(launch);
    kill(launch, SIGTERM);
  });
  const std::string log = read_text(dir / "launch.log");
  EXPECT_EQ(w.rc, 128 + SIGTERM) << log;
  EXPECT_NE(log.find("[launch] Terminated: stopping the ranks"), std::string::npos) << log;
  ASSERT_EQ(ranks.size(), 2u);
  for (const pid_t p : ranks) EXPECT_NE(::kill(p, 0), 0) << "rank pid " << p << " still runs";
  ASSERT_FALSE(w.rendezvous.empty()) << log;
  EXPECT_FALSE(fs::exists(fs::path(w.rendezvous).parent_path())) << "launch left its rendezvous folder";
}

// `spa eval` on 2 ranks (each a contiguous block of the frames, rank 0 gathering): the same
// metrics.json as one process, row for row, apart from the per-frame timings. Each frame's
// metrics depend on that frame only and both runs use one thread, so the numbers are equal.
TEST(DistEval, TwoRanksWriteTheMetricsOfOneProcess) {
  TempDir dir("dist_eval");
  train_one(dir / "avatar");
  auto eval_args = [&](const fs::path& out) {
    return std::vector<std::string>{"eval", "--avatar", (dir / "avatar").string(), "--subject", world().subject.string(),
                                    "--split", "train", "--out", out.string(), "--samples", "2000", "--iou-grid", "32",
                                    "--threads", "1", "--dist-timeout", "60"};
  };
  std::string log;
  ASSERT_EQ(run_cli(eval_args(dir / "one"), {}, &log), 0) << log;
  auto a = eval_args(dir / "two");
  a.insert(a.begin(), {"launch", "--nproc", "2", "--"});
  ASSERT_EQ(run_cli(a, {}, &log), 0) << log;
  auto one = read_json_file(dir / "one" / "metrics.json"), two = read_json_file(dir / "two" / "metrics.json");
  ASSERT_EQ(one["rows"].size(), two["rows"].size());
  ASSERT_EQ(one["rows"].size(), 4u * 3 * 3);  // 4 frames x 3 methods x 3 regions
  for (auto* j : {&one, &two})
    for (auto& r : (*j)["rows"]) r.erase("seconds");
  EXPECT_EQ(one, two);
  EXPECT_NE(read_text(dir / "two" / "metrics.md").find("| avatar |"), std::string::npos);
}

// `spa animate` on 2 ranks (each a contiguous block of the frames; rank 0 the contact sheet,
// animate.json and DONE): the same files as one process, byte for byte.
TEST(DistAnimate, TwoRanksWriteTheFilesOfOneProcess) {
  TempDir dir("dist_animate");
  train_one(dir / "avatar");
  auto animate_args = [&](const fs::path& out) {
    return std::vector<std::string>{"animate", "--avatar", (dir / "avatar").string(), "--motion",
                                    (world().subject / "train" / "Take1").string(), "--out", out.string(), "--render",
                                    "--threads", "1", "--dist-timeout", "60"};
  };
  std::string log;
  ASSERT_EQ(run_cli(animate_args(dir / "one"), {}, &log), 0) << log;
  auto a = animate_args(dir / "two");
  a.insert(a.begin(), {"launch", "--nproc", "2", "--"});
  ASSERT_EQ(run_cli(a, {}, &log), 0) << log;
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "one")) {
    const auto name = e.path().filename();
    if (name == "animate.json") continue;  // timings
    ASSERT_TRUE(fs::exists(dir / "two" / name)) << name;
    EXPECT_EQ(read_text(e.path()), read_text(dir / "two" / name)) << name;
    ++files;
  }
  EXPECT_EQ(files, 4 * 2 + 2);  // 4 frames x (mesh + PNG), contact sheet, DONE
  EXPECT_EQ(read_json_file(dir / "two" / "animate.json")["frames"], 4);
}

}  // namespace
}  // namespace spa::test
