// Helpers of the dist tests: free loopback ports, child processes of build/spa-cli, and what
// /proc says about them.
#pragma once
#include <sys/types.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace spa::test {

// A TCP port free on 127.0.0.1 right now.
int free_port();

struct Child {
  pid_t pid = -1;
  std::filesystem::path log;  // stdout + stderr
};
// Starts build/spa-cli ARGS with `env` added to this process's environment (one thread per
// rank: the machine may have 2 cores for everyone), output into `log`.
Child spawn_cli(const std::vector<std::string>& args, const std::map<std::string, std::string>& env,
                const std::filesystem::path& log);
// The exit code (128 + signal if killed), or -1 if still running after `limit_s` seconds, in
// which case the child is killed.
int wait_child(const Child& c, double limit_s);
// Runs to completion (at most limit_s); output in *out.
int run_cli(const std::vector<std::string>& args, const std::map<std::string, std::string>& env, std::string* out,
            double limit_s = 300);
std::string read_text(const std::filesystem::path& p);

// What /proc says about a running process (empty once it is gone): its children, its
// environment, and the TCP sockets it listens on ("127.0.0.1:29500", "[::]:29500"), each with
// whether the address is loopback.
std::vector<pid_t> children_of(pid_t pid);
std::map<std::string, std::string> environment_of(pid_t pid);
struct Listener {
  std::string address;
  bool loopback = false;
};
std::vector<Listener> tcp_listeners(pid_t pid);

}  // namespace spa::test
