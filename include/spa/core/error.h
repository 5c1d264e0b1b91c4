// Errors: library code throws spa::Error with file, line and an actionable message; it never exits.
#pragma once
#include <fmt/format.h>
#include <stdexcept>
#include <string>

namespace spa {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] void throw_error(const char* file, int line, const std::string& message);

}  // namespace spa

// SPA_THROW("{}: key '{}' has shape {}, expected {}", path, key, got, want);
#define SPA_THROW(...) ::spa::throw_error(__FILE__, __LINE__, ::fmt::format(__VA_ARGS__))
// SPA_CHECK(cond, "message {}", args...): throws spa::Error when cond is false.
#define SPA_CHECK(cond, ...)                  \
  do {                                        \
    if (!(cond)) SPA_THROW(__VA_ARGS__);      \
  } while (0)
