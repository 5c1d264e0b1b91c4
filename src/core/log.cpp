#include "spa/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace spa::log {
namespace {
Level g_level = Level::Normal;

void install_stderr_logger() {
  static bool done = false;
  if (done) return;
  done = true;
  auto logger = spdlog::stderr_color_mt("spa");
  logger->set_pattern("[%H:%M:%S] %^%l%$ %v");
  spdlog::set_default_logger(logger);
}
}  // namespace

void set_level(Level level) {
  install_stderr_logger();
  g_level = level;
  spdlog::set_level(level == Level::Quiet     ? spdlog::level::warn
                    : level == Level::Verbose ? spdlog::level::debug
                                              : spdlog::level::info);
}

Level level() { return g_level; }

}  // namespace spa::log
