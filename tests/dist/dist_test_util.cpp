#include "dist_test_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <set>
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

std::vector<pid_t> children_of(pid_t pid) {
  std::vector<pid_t> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    // /proc/PID/stat: "PID (comm) state PPID ...", comm may hold spaces: read after the last ')'.
    const std::string stat = read_text(e.path() / "stat");
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 1));
    std::string state;
    pid_t ppid = -1;
    if (rest >> state >> ppid && ppid == pid) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

std::map<std::string, std::string> environment_of(pid_t pid) {
  std::map<std::string, std::string> out;
  std::ifstream in("/proc/" + std::to_string(pid) + "/environ", std::ios::binary);
  for (std::string kv; std::getline(in, kv, '\0');) {
    const auto eq = kv.find('=');
    if (eq != std::string::npos) out.emplace(kv.substr(0, eq), kv.substr(eq + 1));
  }
  return out;
}

namespace {

// /proc/net/tcp{,6} write an address as 32-bit words in host (little-endian) byte order, in hex.
std::string ipv4_of(const std::string& hex) {
  const uint32_t v = static_cast<uint32_t>(std::stoul(hex, nullptr, 16));
  return std::to_string(v & 255) + "." + std::to_string((v >> 8) & 255) + "." + std::to_string((v >> 16) & 255) + "." +
         std::to_string(v >> 24);
}

}  // namespace

std::vector<Listener> tcp_listeners(pid_t pid) {
  const std::string proc = "/proc/" + std::to_string(pid);
  std::set<std::string> inodes;  // of this process's sockets
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(proc + "/fd", ec)) {
    const auto target = std::filesystem::read_symlink(e.path(), ec).string();
    if (!ec && target.rfind("socket:[", 0) == 0) inodes.insert(target.substr(8, target.size() - 9));
  }
  std::vector<Listener> out;
  for (const char* table : {"/net/tcp", "/net/tcp6"}) {
    std::ifstream in(proc + table);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream f(line);
      std::string sl, local, remote, st, queues, timer, retr, uid, timeout, inode;
      if (!(f >> sl >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> inode)) continue;
      if (st != "0A" || !inodes.count(inode)) continue;  // 0A: LISTEN
      const auto colon = local.find(':');
      const std::string addr = local.substr(0, colon);
      const int port = std::stoi(local.substr(colon + 1), nullptr, 16);
      Listener l;
      if (addr.size() == 8) {
        l.address = ipv4_of(addr) + ":" + std::to_string(port);
        l.loopback = l.address.rfind("127.", 0) == 0;
      } else {
        // ::1, or ::ffff:127.x.y.z; anything else (:: included) reaches other hosts.
        const bool v4_mapped = addr.substr(0, 24) == "0000000000000000FFFF0000";
        l.loopback = addr == "00000000000000000000000001000000" ||
                     (v4_mapped && ipv4_of(addr.substr(24)).rfind("127.", 0) == 0);
        l.address = "[" + addr + "]:" + std::to_string(port);
        if (addr == std::string(32, '0')) l.address = "[::]:" + std::to_string(port);
      }
      out.push_back(l);
    }
  }
  return out;
}

}  // namespace spa::test
