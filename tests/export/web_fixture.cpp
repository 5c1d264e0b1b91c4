#include "web_fixture.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace spa::test {
namespace {
std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::string web_dir() { return std::string(SPA_SOURCE_DIR) + "/web"; }

std::string missing_web(const std::vector<std::string>& paths) {
  std::string missing;
  for (const auto& p : paths) {
    const bool ok = p == "node" ? std::system("command -v node >/dev/null 2>&1") == 0
                                : std::filesystem::exists(p[0] == '/' ? p : web_dir() + "/" + p);
    if (!ok) missing += (missing.empty() ? "" : ", ") + (p == "node" || p[0] == '/' ? p : "web/" + p);
  }
  return missing;
}

int run_node(const std::string& script, const std::vector<std::string>& args, std::string* out) {
  std::string cmd = "cd " + quote(web_dir()) + " && node " + quote(script);
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  std::string text;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int status = ::pclose(p);
  if (out) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace spa::test
