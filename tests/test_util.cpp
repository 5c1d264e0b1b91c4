#include "test_util.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <random>
#include <sstream>

extern bool g_spa_allow_warnings;

namespace spa::test {

TempDir::TempDir(const std::string& name) {
  static std::mt19937_64 rng(std::random_device{}());
  path_ = std::filesystem::temp_directory_path() /
          (name + "_" + std::to_string(getpid()) + "_" + std::to_string(rng() % 1000000000));
  std::filesystem::create_directories(path_);
}
TempDir::~TempDir() {
  std::error_code ec;
  if (!std::getenv("SPA_KEEP_TEST_FILES")) std::filesystem::remove_all(path_, ec);
}

AllowWarnings::AllowWarnings() { g_spa_allow_warnings = true; }
AllowWarnings::~AllowWarnings() { g_spa_allow_warnings = false; }

static std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int run_python(const std::string& script, const std::vector<std::string>& args, std::string* out) {
  std::string cmd = std::string(SPA_PYTHON) + " -c " + shell_quote(script);
  for (const auto& a : args) cmd += " " + shell_quote(a);
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf{};
  std::string s;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) s.append(buf.data(), n);
  const int rc = pclose(p);
  if (out) *out = s;
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

bool have_numpy() {
  static const bool ok = std::string(SPA_PYTHON).size() > 0 && run_python("import numpy") == 0;
  return ok;
}

::testing::AssertionResult all_close(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double rtol, double atol) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << "shape " << a.rows() << "x" << a.cols() << " vs " << b.rows() << "x"
                                         << b.cols();
  double worst = 0;
  Eigen::Index wr = 0, wc = 0;
  bool ok = true;
  for (Eigen::Index r = 0; r < a.rows(); ++r)
    for (Eigen::Index c = 0; c < a.cols(); ++c) {
      const double d = std::abs(a(r, c) - b(r, c));
      if (!(d <= atol + rtol * std::abs(b(r, c)))) ok = false;
      if (!(d <= worst)) {
        worst = d;
        wr = r;
        wc = c;
      }
    }
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "worst |a-b| = " << worst << " at (" << wr << "," << wc << "): " << a(wr, wc)
                                       << " vs " << b(wr, wc) << " (rtol " << rtol << ", atol " << atol << ")";
}

}  // namespace spa::test
