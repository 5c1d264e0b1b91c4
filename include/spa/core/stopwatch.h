// Wall-clock timing of a stage: `auto t = Clock::now(); ...; double s = since(t);`.
#pragma once
#include <chrono>

namespace spa {

using Clock = std::chrono::steady_clock;

inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
// Seconds on the same clock from an arbitrary origin, for stage times taken as differences.
inline double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

}  // namespace spa
