// Logging facade over spdlog: one place to set verbosity (--quiet / --verbose) for the whole tool.
#pragma once
#include <spdlog/spdlog.h>

namespace spa::log {

enum class Level { Quiet, Normal, Verbose };
void set_level(Level level);
Level level();
inline bool quiet() { return level() == Level::Quiet; }
inline bool verbose() { return level() == Level::Verbose; }

template <class... Args>
void info(fmt::format_string<Args...> f, Args&&... args) { spdlog::info(f, std::forward<Args>(args)...); }
template <class... Args>
void warn(fmt::format_string<Args...> f, Args&&... args) { spdlog::warn(f, std::forward<Args>(args)...); }
template <class... Args>
void debug(fmt::format_string<Args...> f, Args&&... args) { spdlog::debug(f, std::forward<Args>(args)...); }

}  // namespace spa::log
