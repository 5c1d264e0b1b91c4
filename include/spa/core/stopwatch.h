// Wall-clock timing of a stage: `auto t = Clock::now(); ...; double s = since(t);`.
#pragma once
#include <chrono>

namespace spa {

using Clock = std::chrono::steady_clock;

inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace spa
