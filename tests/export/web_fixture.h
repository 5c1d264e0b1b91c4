// Tests that need node (and web/'s npm packages, `npm ci` in web/, scripts/setup.sh --web) skip
// with the reason when those are missing, unless SPA_REQUIRE_WEB is set (CI), where they fail.
#pragma once
#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace spa::test {

// web/ of the source tree.
std::string web_dir();
// Empty when `node` is on PATH and every path (absolute, or relative to web/) exists, else what is missing.
std::string missing_web(const std::vector<std::string>& paths);
// Runs `node web/<script> args...` in web/; returns the exit code, stdout + stderr in out.
int run_node(const std::string& script, const std::vector<std::string>& args, std::string* out);

}  // namespace spa::test

#define SPA_REQUIRE_WEB(...)                                                                       \
  do {                                                                                             \
    const std::string missing_ = ::spa::test::missing_web({__VA_ARGS__});                          \
    if (!missing_.empty()) {                                                                       \
      if (std::getenv("SPA_REQUIRE_WEB")) FAIL() << "web test needs " << missing_ << " (CI)";       \
      GTEST_SKIP() << "web test skipped: " << missing_ << " missing (scripts/setup.sh --web)";      \
    }                                                                                              \
  } while (0)
