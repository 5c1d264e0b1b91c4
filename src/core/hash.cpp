#include "spa/core/hash.h"

#include <fmt/format.h>

#include <cstdint>

namespace spa {

std::string fnv1a_hex(const void* data, size_t size) {
  uint64_t h = 1469598103934665603ull;
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return fmt::format("{:016x}", h);
}

}  // namespace spa
