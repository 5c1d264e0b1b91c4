// GoogleTest main for every test executable: the same runtime settings as the CLI, and every
// logged warning turned into a failure (a test that warns has found something).
#include <gtest/gtest.h>
#include <spdlog/sinks/base_sink.h>

#include <mutex>

#include "spa/core/log.h"
#include "spa/core/runtime.h"

namespace {
class FailOnWarningSink : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    if (msg.level >= spdlog::level::warn && !spa_test_allow_warnings())
      ADD_FAILURE() << "logged warning: " << std::string(msg.payload.begin(), msg.payload.end());
  }
  void flush_() override {}
  static bool spa_test_allow_warnings();
};
}  // namespace

bool g_spa_allow_warnings = false;
bool FailOnWarningSink::spa_test_allow_warnings() { return g_spa_allow_warnings; }

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  spa::configure_runtime({2});
  spa::log::set_level(spa::log::Level::Normal);
  spdlog::default_logger()->sinks().push_back(std::make_shared<FailOnWarningSink>());
  return RUN_ALL_TESTS();
}
