// spa launch --nproc N -- VERB [options]: runs N ranks of one verb on this machine (issue #17),
// the local stand-in for torchrun: each rank gets RANK, WORLD_SIZE, LOCAL_RANK and
// SPA_RENDEZVOUS_FILE, its output is forwarded line by line with a "[rank r]" prefix, and when
// one rank fails the others are stopped and launch exits with that rank's code.
//
// The ranks meet in c10d's FileStore on a file in a folder of mode 0700 that launch makes
// (mkdtemp) and removes when the ranks have ended, not in a TCPStore: LibTorch 1.13's TCPStore
// listens on every interface without authentication, so any host that reaches this machine could
// join or disturb the group. Gloo's pairs then bind to 127.0.0.1.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>

#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"

extern char** environ;

namespace spa::cli {
namespace {

// The private folder of the rendezvous file: mode 0700 from mkdtemp, removed with what is in it
// (the file store) when launch returns, also after an error or an interrupt.
class RendezvousFolder {
 public:
  RendezvousFolder() {
    const char* tmp = std::getenv("TMPDIR");
    std::string tmpl = std::string(tmp && *tmp ? tmp : "/tmp") + "/spa-launch-XXXXXX";
    SPA_CHECK(mkdtemp(tmpl.data()) != nullptr, "launch: cannot make a private folder for the rendezvous from {} ({}): "
              "set TMPDIR to a writable folder", tmpl, std::strerror(errno));
    dir_ = tmpl;
  }
  ~RendezvousFolder() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  RendezvousFolder(const RendezvousFolder&) = delete;
  RendezvousFolder& operator=(const RendezvousFolder&) = delete;
  std::string file() const { return (dir_ / "rendezvous").string(); }

 private:
  std::filesystem::path dir_;
};

// SIGINT / SIGTERM / SIGHUP to launch: stop the ranks and clean up instead of dying at once.
volatile sig_atomic_t g_stop_signal = 0;
void on_stop_signal(int sig) { g_stop_signal = sig; }

std::string self_exe() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  SPA_CHECK(n > 0, "launch: cannot find this program (/proc/self/exe: {})", std::strerror(errno));
  return std::string(buf, static_cast<size_t>(n));
}

struct Rank {
  pid_t pid = -1;
  int fd = -1;          // read end of the rank's stdout + stderr
  std::string partial;  // output after the last newline
  bool running = true;
};

void forward(int r, const std::string& line) {
  std::fprintf(stdout, "[rank %d] %s\n", r, line.c_str());
  std::fflush(stdout);
}

}  // namespace

int verb_launch(const Args& args) {
  const auto dash = std::find(args.begin(), args.end(), "--");
  const Args own(args.begin(), dash), command(dash == args.end() ? dash : dash + 1, args.end());
  CLI::App app{"Run N ranks of a verb on this machine, as torchrun would: spa launch --nproc 2 -- "
               "train --model M --subject S --out A --threads 1. The ranks meet through a file in a private "
               "folder (SPA_RENDEZVOUS_FILE), so no port is opened to other machines. Output lines carry a [rank r] "
               "prefix; if a rank fails the others are stopped and launch exits with its code.",
               "spa launch"};
  int nproc = 0;
  app.add_option("--nproc", nproc, "number of ranks")->required()->check(CLI::Range(1, 256));
  if (auto rc = parse_args(app, own)) return *rc;
  SPA_CHECK(!command.empty(), "launch: nothing to run: put the verb and its options after --, e.g. "
            "spa launch --nproc 2 -- train --model M --subject S --out A");
  const std::string exe = self_exe();
  const RendezvousFolder folder;

  // Everything the children need is built before fork: after it only exec-safe calls.
  std::vector<std::string> argv_s{exe};
  argv_s.insert(argv_s.end(), command.begin(), command.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::map<std::string, std::string> base;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    const size_t eq = kv.find('=');
    if (eq != std::string::npos) base[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  base.emplace("GLOG_minloglevel", "3");  // as the `spa` front does; a value already set wins
  base.emplace("OMP_WAIT_POLICY", "passive");
  // No master: an inherited MASTER_ADDR / MASTER_PORT would only suggest a port that nobody opens.
  base.erase("MASTER_ADDR");
  base.erase("MASTER_PORT");
  base["SPA_RENDEZVOUS_FILE"] = folder.file();
  base["WORLD_SIZE"] = std::to_string(nproc);
  base["LOCAL_WORLD_SIZE"] = std::to_string(nproc);

  struct sigaction sa{};
  sa.sa_handler = on_stop_signal;  // a handler, not SIG_IGN: exec resets it to the default in the ranks
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
  std::vector<Rank> ranks(static_cast<size_t>(nproc));
  for (int r = 0; r < nproc; ++r) {
    auto env_map = base;
    env_map["RANK"] = env_map["LOCAL_RANK"] = std::to_string(r);
    std::vector<std::string> env_s;
    for (const auto& [k, v] : env_map) env_s.push_back(k + "=" + v);
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    int fds[2];
    SPA_CHECK(pipe(fds) == 0, "launch: pipe failed ({})", std::strerror(errno));
    std::fflush(stdout);
    std::fflush(stderr);
    const pid_t pid = fork();
    SPA_CHECK(pid >= 0, "launch: cannot start rank {} ({})", r, std::strerror(errno));
    if (pid == 0) {
      dup2(fds[1], 1);
      dup2(fds[1], 2);
      close(fds[0]);
      close(fds[1]);
      execve(exe.c_str(), argv.data(), envp.data());
      _exit(127);
    }
    close(fds[1]);
    ranks[static_cast<size_t>(r)].pid = pid;
    ranks[static_cast<size_t>(r)].fd = fds[0];
  }
  std::printf("[launch] %d ranks on this machine (rendezvous file %s): %s\n", nproc, folder.file().c_str(),
              exe.c_str());

  int exit_code = 0, failed_rank = -1;
  std::chrono::steady_clock::time_point kill_at{};
  for (;;) {
    std::vector<pollfd> pfds;
    std::vector<int> who;
    for (int r = 0; r < nproc; ++r)
      if (ranks[static_cast<size_t>(r)].fd >= 0) {
        pfds.push_back({ranks[static_cast<size_t>(r)].fd, POLLIN, 0});
        who.push_back(r);
      }
    if (!pfds.empty()) poll(pfds.data(), pfds.size(), 200);
    for (size_t i = 0; i < pfds.size(); ++i) {
      if (!(pfds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      auto& rk = ranks[static_cast<size_t>(who[i])];
      char buf[8192];
      const ssize_t n = read(rk.fd, buf, sizeof(buf));
      if (n <= 0) {
        if (!rk.partial.empty()) forward(who[i], rk.partial);
        close(rk.fd);
        rk.fd = -1;
        continue;
      }
      rk.partial.append(buf, static_cast<size_t>(n));
      for (size_t nl; (nl = rk.partial.find_first_of("\n\r")) != std::string::npos;) {
        if (nl > 0) forward(who[i], rk.partial.substr(0, nl));
        rk.partial.erase(0, nl + 1);
      }
    }
    int status = 0;
    for (pid_t pid; (pid = waitpid(-1, &status, WNOHANG)) > 0;) {
      for (int r = 0; r < nproc; ++r) {
        auto& rk = ranks[static_cast<size_t>(r)];
        if (rk.pid != pid) continue;
        rk.running = false;
        const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        if (code != 0 && failed_rank < 0) {
          failed_rank = r;
          exit_code = code;
          std::fprintf(stderr, "[launch] rank %d %s %d: stopping the other ranks\n", r,
                       WIFEXITED(status) ? "exited with code" : "was killed by signal",
                       WIFEXITED(status) ? code : WTERMSIG(status));
          for (auto& o : ranks)
            if (o.running) kill(o.pid, SIGTERM);
          kill_at = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        }
      }
    }
    if (g_stop_signal && failed_rank < 0) {
      failed_rank = nproc;  // none of the ranks: launch itself was stopped
      exit_code = 128 + g_stop_signal;
      std::fprintf(stderr, "[launch] %s: stopping the ranks\n", strsignal(g_stop_signal));
      for (auto& o : ranks)
        if (o.running) kill(o.pid, SIGTERM);
      kill_at = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    }
    bool any_running = false, any_open = false;
    for (const auto& rk : ranks) {
      any_running |= rk.running;
      any_open |= rk.fd >= 0;
    }
    if (!any_running && !any_open) break;
    if (failed_rank >= 0 && std::chrono::steady_clock::now() > kill_at)
      for (auto& o : ranks)
        if (o.running) kill(o.pid, SIGKILL);
    if (pfds.empty()) usleep(100000);
  }
  std::fflush(stdout);
  return exit_code;
}

}  // namespace spa::cli
