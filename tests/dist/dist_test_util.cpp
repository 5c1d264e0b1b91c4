#include "dist_test_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace spa::test {

int free_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  close(s);
  return ntohs(a.sin_port);
}

Child spawn_cli(const std::vector<std::string>& args, const std::map<std::string, std::string>& env,
                const std::filesystem::path& log) {
  std::vector<std::string> argv_s{std::string(SPA_BUILD_DIR) + "/spa-cli"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::map<std::string, std::string> all{{"GLOG_minloglevel", "3"}, {"OMP_WAIT_POLICY", "passive"},
                                         {"OMP_NUM_THREADS", "1"}};
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    const auto eq = kv.find('=');
    if (eq != std::string::npos) all.emplace(kv.substr(0, eq), kv.substr(eq + 1));
  }
  for (const auto& [k, v] : env) all[k] = v;
  std::vector<std::string> env_s;
  for (const auto& [k, v] : all) env_s.push_back(k + "=" + v);
  std::vector<char*> argv, envp;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& e : env_s) envp.push_back(e.data());
  envp.push_back(nullptr);
  const std::string log_s = log.string();
  Child c;
  c.log = log;
  c.pid = fork();
  if (c.pid == 0) {
    const int fd = open(log_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  return c;
}

int wait_child(const Child& c, double limit_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  int status = 0;
  while (waitpid(c.pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > until) {
      kill(c.pid, SIGKILL);
      waitpid(c.pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run_cli(const std::vector<std::string>& args, const std::map<std::string, std::string>& env, std::string* out,
            double limit_s) {
  const auto log = std::filesystem::temp_directory_path() / ("spa_dist_" + std::to_string(getpid()) + "_" +
                                                            std::to_string(free_port()) + ".log");
  const int rc = wait_child(spawn_cli(args, env, log), limit_s);
  if (out) *out = read_text(log);
  std::filesystem::remove(log);
  return rc;
}

}  // namespace spa::test
