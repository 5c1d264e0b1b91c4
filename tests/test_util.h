// Shared test helpers: temporary folders, tolerant comparisons that print the worst error,
// and running Debian's python3 + numpy as a real producer/consumer of files.
#pragma once
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "spa/core/types.h"

namespace spa::test {

// A fresh folder under the build tree's temp dir, removed when the object goes away.
class TempDir {
 public:
  explicit TempDir(const std::string& name = "spa_test");
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& p) const { return path_ / p; }

 private:
  std::filesystem::path path_;
};

// Set while a test deliberately provokes a warning.
struct AllowWarnings {
  AllowWarnings();
  ~AllowWarnings();
};

// True if /usr/bin/python3 with numpy is available (tests that need it call GTEST_SKIP otherwise
// only when SPA_REQUIRE_PYTHON is unset; CI sets it so a missing numpy fails instead of skipping).
bool have_numpy();
// Runs `python3 -c script` (script may use sys.argv[1:] = args); returns the exit code, stdout in out.
int run_python(const std::string& script, const std::vector<std::string>& args = {}, std::string* out = nullptr);
#define SPA_REQUIRE_NUMPY()                                                                       \
  do {                                                                                            \
    if (!::spa::test::have_numpy()) {                                                             \
      if (std::getenv("SPA_REQUIRE_PYTHON")) FAIL() << "python3 with numpy is required (CI)";      \
      GTEST_SKIP() << "python3 with numpy not available";                                         \
    }                                                                                             \
  } while (0)

// Max absolute difference, with a message naming where it happens.
::testing::AssertionResult all_close(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double rtol, double atol);

}  // namespace spa::test
